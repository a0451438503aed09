//! Row-parallel loops over an image buffer: rayon natively, a plain loop in the
//! browser (wasm32 has no threads here). Work is a pure function of the row, so
//! the result is the same either way.

/// Calls `f(y, row)` for every row of a row-major buffer `width` wide.
pub fn for_each_row<T, F>(buffer: &mut [T], width: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Send + Sync,
{
    if width == 0 {
        return;
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        buffer.par_chunks_mut(width).enumerate().for_each(|(y, row)| f(y, row));
    }
    #[cfg(target_arch = "wasm32")]
    {
        buffer.chunks_mut(width).enumerate().for_each(|(y, row)| f(y, row));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn visits_every_row_once() {
        let mut buf = vec![0usize; 12];
        for_each_row(&mut buf, 3, |y, row| row.iter_mut().for_each(|v| *v += y + 1));
        assert_eq!(buf, vec![1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4]);
    }
}

//! Data parallelism that degrades to a plain loop: rayon's thread pool in
//! native builds, one thread in the browser (wasm32 has no threads here).

/// `items.iter().filter_map(f)`, in parallel where threads exist; the
/// results keep the items' order.
pub(crate) fn filter_map<T: Sync, U: Send>(items: &[T], f: impl Fn(&T) -> Option<U> + Sync + Send) -> Vec<U> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        items.par_iter().filter_map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        items.iter().filter_map(f).collect()
    }
}

/// `items.iter().flat_map(f)`, in parallel where threads exist; the results
/// keep the items' order.
pub(crate) fn flat_map<T: Sync, U: Send>(items: &[T], f: impl Fn(&T) -> Vec<U> + Sync + Send) -> Vec<U> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        items.par_iter().flat_map_iter(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        items.iter().flat_map(f).collect()
    }
}

/// How many threads the helpers here spread work over.
#[cfg(feature = "net")] // the network's kernels use it; the page has none
pub(crate) fn threads() -> usize {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rayon::current_num_threads()
    }
    #[cfg(target_arch = "wasm32")]
    {
        1
    }
}

/// `(0..count).map(f)`, in parallel where threads exist; the results keep
/// their order.
#[cfg(feature = "net")] // the network's kernels use it; the page has none
pub(crate) fn map_range<U: Send>(count: usize, f: impl Fn(usize) -> U + Sync + Send) -> Vec<U> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..count).into_par_iter().map(f).collect()
    }
    #[cfg(target_arch = "wasm32")]
    {
        (0..count).map(f).collect()
    }
}

/// `data.chunks_mut(chunk).enumerate().for_each(f)`, in parallel where
/// threads exist.
#[cfg(feature = "net")] // the network's kernels use it; the page has none
pub(crate) fn for_each_chunk<T: Send>(data: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(chunk).enumerate().for_each(|(i, c)| f(i, c));
    }
    #[cfg(target_arch = "wasm32")]
    {
        data.chunks_mut(chunk).enumerate().for_each(|(i, c)| f(i, c));
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_keep_the_items_order() {
        let items: Vec<u32> = (0..1000).collect();
        let odd_squares = super::filter_map(&items, |&i| (i % 2 == 1).then_some(i * i));
        assert_eq!(odd_squares, items.iter().filter(|&&i| i % 2 == 1).map(|i| i * i).collect::<Vec<_>>());
        let pairs = super::flat_map(&items[..3], |&i| vec![i, i]);
        assert_eq!(pairs, [0, 0, 1, 1, 2, 2]);
    }
}

//! A uniform spatial grid over world millimetres: each cell lists the features
//! whose bounding circle touches it, in insertion (drawing) order, stored
//! compactly as one index array with per-cell offsets.

/// Axis-aligned rectangle in world millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub min_x: f64,
    pub min_y: f64,
    pub max_x: f64,
    pub max_y: f64,
}

impl Rect {
    pub fn grown(&self, by: f64) -> Rect {
        Rect { min_x: self.min_x - by, min_y: self.min_y - by, max_x: self.max_x + by, max_y: self.max_y + by }
    }

    pub fn width(&self) -> f64 {
        self.max_x - self.min_x
    }

    pub fn height(&self) -> f64 {
        self.max_y - self.min_y
    }
}

/// Feature lists per grid cell.
#[derive(Debug, Clone)]
pub struct Grid {
    origin_x: f64,
    origin_y: f64,
    cell_mm: f64,
    columns: usize,
    rows: usize,
    /// `offsets[i]..offsets[i + 1]` indexes `entries` for cell `i`.
    offsets: Vec<u32>,
    entries: Vec<u32>,
}

impl Grid {
    /// Builds the grid over `area` from features given as (centre x, centre y,
    /// bounding radius); a feature's index is its position in `circles`.
    pub fn build(area: Rect, cell_mm: f64, circles: &[(f64, f64, f64)]) -> Grid {
        let columns = ((area.width() / cell_mm).ceil() as usize).max(1);
        let rows = ((area.height() / cell_mm).ceil() as usize).max(1);
        let mut grid = Grid {
            origin_x: area.min_x,
            origin_y: area.min_y,
            cell_mm,
            columns,
            rows,
            offsets: vec![],
            entries: vec![],
        };
        let mut counts = vec![0u32; columns * rows + 1];
        for &c in circles {
            grid.for_cells_touching(c, |cell| counts[cell] += 1);
        }
        let mut total = 0u32;
        for count in counts.iter_mut() {
            let n = *count;
            *count = total;
            total += n;
        }
        let mut cursor = counts.clone();
        let mut entries = vec![0u32; total as usize];
        for (index, &c) in circles.iter().enumerate() {
            grid.for_cells_touching(c, |cell| {
                entries[cursor[cell] as usize] = index as u32;
                cursor[cell] += 1;
            });
        }
        grid.offsets = counts;
        grid.entries = entries;
        grid
    }

    fn for_cells_touching(&self, (x, y, r): (f64, f64, f64), mut visit: impl FnMut(usize)) {
        let span = |lo: f64, hi: f64, origin: f64, n: usize| {
            let a = ((lo - origin) / self.cell_mm).floor().max(0.0) as usize;
            let b = ((hi - origin) / self.cell_mm).floor().min(n as f64 - 1.0);
            (a, if b < 0.0 { None } else { Some(b as usize) })
        };
        let (x0, x1) = span(x - r, x + r, self.origin_x, self.columns);
        let (y0, y1) = span(y - r, y + r, self.origin_y, self.rows);
        let (Some(x1), Some(y1)) = (x1, y1) else { return };
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                visit(cy * self.columns + cx);
            }
        }
    }

    /// The features whose bounding circle may contain `(x, y)`, in drawing order.
    #[inline]
    pub fn candidates(&self, x: f64, y: f64) -> &[u32] {
        let cx = ((x - self.origin_x) / self.cell_mm).floor();
        let cy = ((y - self.origin_y) / self.cell_mm).floor();
        if cx < 0.0 || cy < 0.0 || cx >= self.columns as f64 || cy >= self.rows as f64 {
            return &[];
        }
        let cell = cy as usize * self.columns + cx as usize;
        &self.entries[self.offsets[cell] as usize..self.offsets[cell + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_touching_features_in_order() {
        let area = Rect { min_x: 0.0, min_y: 0.0, max_x: 100.0, max_y: 100.0 };
        let circles = [(10.0, 10.0, 5.0), (50.0, 50.0, 30.0), (12.0, 12.0, 1.0)];
        let grid = Grid::build(area, 4.0, &circles);
        assert_eq!(grid.candidates(11.0, 11.0), &[0, 2]);
        assert_eq!(grid.candidates(60.0, 60.0), &[1]);
        assert!(grid.candidates(95.0, 3.0).is_empty());
        assert!(grid.candidates(-5.0, 3.0).is_empty());
    }
}

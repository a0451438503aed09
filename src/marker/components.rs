//! Dark regions of an image: adaptive thresholding and connected components.
//!
//! These two steps touch every pixel of every pyramid level, so they are
//! written for speed: the threshold keeps running column sums instead of an
//! integral image, and components are labelled run by run (a run is a
//! horizontal stretch of dark pixels) with a union-find over runs, so a
//! component's outline is traced only when its bounding box makes it a
//! possible marker. `imageproc` traces those few outlines.

use image::GrayImage;

/// Marks pixels darker than the mean of their `(2·radius + 1)²`
/// neighbourhood (clipped at the image edge) by more than `delta` grey levels.
/// Returns one byte per pixel, row-major: 1 for dark, 0 otherwise.
pub(crate) fn threshold_dark(img: &GrayImage, radius: u32, delta: i32) -> Vec<u8> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut out = vec![0u8; w * h];
    if w == 0 || h == 0 {
        return out;
    }
    // Bands of rows are independent (each starts its own window sums), so
    // native builds threshold them in parallel.
    let band_rows = 64;
    let band = |(index, band_out): (usize, &mut [u8])| {
        let y0 = index * band_rows;
        threshold_rows(img, radius as usize, delta, y0..y0 + band_out.len() / w, band_out);
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        out.par_chunks_mut(band_rows * w).enumerate().for_each(band);
    }
    #[cfg(target_arch = "wasm32")]
    out.chunks_mut(band_rows * w).enumerate().for_each(band);
    out
}

/// [`threshold_dark`] for the rows `rows` of `img`, into `out` (those rows only).
fn threshold_rows(img: &GrayImage, r: usize, delta: i32, rows: std::ops::Range<usize>, out: &mut [u8]) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    // column[x] = sum of column x over the rows of the current window. Each
    // step adds row y + r and drops row y - r - 1 (when there is one), so
    // before the first row y0 it holds rows y0 - r - 1 (or 0) to y0 + r - 1.
    let mut column = vec![0u32; w];
    let first = if rows.start > r { rows.start - r - 1 } else { 0 };
    for row in src.chunks_exact(w).take((rows.start + r).min(h)).skip(first) {
        add_row(&mut column, row);
    }
    let mut prefix = vec![0u32; w + 1];
    for y in rows.clone() {
        if y + r < h {
            add_row(&mut column, &src[(y + r) * w..(y + r + 1) * w]);
        }
        if y > r {
            sub_row(&mut column, &src[(y - r - 1) * w..(y - r) * w]);
        }
        let window_rows = ((y + r).min(h - 1) + 1 - y.saturating_sub(r)) as i32;
        let mut running = 0u32;
        for (p, &c) in prefix[1..].iter_mut().zip(&column) {
            running = running.wrapping_add(c);
            *p = running;
        }
        let row = &src[y * w..(y + 1) * w];
        let out_row = &mut out[(y - rows.start) * w..(y - rows.start + 1) * w];
        let dark = |x: usize, x0: usize, x1: usize| {
            let count = window_rows * (x1 - x0) as i32;
            let sum = prefix[x1].wrapping_sub(prefix[x0]) as i32;
            // p < sum / count - delta, without the division.
            u8::from((i32::from(row[x]) + delta) * count < sum)
        };
        let interior = r.min(w)..w.saturating_sub(r).max(r.min(w));
        for x in (0..interior.start).chain(interior.end..w) {
            out_row[x] = dark(x, x.saturating_sub(r), (x + r).min(w - 1) + 1);
        }
        // Away from the left and right edges the window is whole: no clipping.
        let n = interior.len();
        if n == 0 {
            continue;
        }
        let count = window_rows * (2 * r + 1) as i32;
        let (outs, pixels) = (&mut out_row[interior.clone()], &row[interior]);
        let (highs, lows) = (&prefix[2 * r + 1..2 * r + 1 + n], &prefix[..n]);
        for i in 0..n {
            outs[i] = u8::from((i32::from(pixels[i]) + delta) * count < highs[i].wrapping_sub(lows[i]) as i32);
        }
    }
}

fn add_row(column: &mut [u32], row: &[u8]) {
    column.iter_mut().zip(row).for_each(|(c, &p)| *c += u32::from(p));
}

fn sub_row(column: &mut [u32], row: &[u8]) {
    column.iter_mut().zip(row).for_each(|(c, &p)| *c -= u32::from(p));
}
// Column sums stay below (2r + 1) · 255. Prefix sums along a row may pass
// 2³² on rows over about 1.1 M px: they wrap on purpose, and differences
// of two of them (a window's sum, far below 2³²) are still exact.

/// A horizontal stretch `x0..x1` of dark pixels in row `y`.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
}

/// A 4-connected dark region, by its bounding box (`x0..x1`, `y0..y1`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Component {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
    pub area: u32,
    /// Indices of the component's runs, for [`Components::mask`].
    runs: Vec<u32>,
}

impl Component {
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
}

/// The dark regions of a thresholded image.
pub(crate) struct Components {
    runs: Vec<Run>,
    width: u32,
    height: u32,
}

impl Components {
    /// Labels the dark pixels of `binary` (`width × height`, 1 = dark).
    pub fn label(binary: &[u8], width: u32, height: u32) -> (Components, Vec<u32>) {
        let w = width as usize;
        // Bands of rows are labelled in parallel, then joined where the last
        // row of one band touches the first row of the next.
        let bands: Vec<(usize, &[u8])> =
            if w == 0 { Vec::new() } else { binary.chunks(LABEL_BAND_ROWS * w).enumerate().collect() };
        let labelled = crate::parallel::filter_map(&bands, |&(k, rows)| Some(label_band(rows, w, k * LABEL_BAND_ROWS)));
        let total = labelled.iter().map(|b| b.runs.len()).sum();
        let (mut runs, mut parent) = (Vec::with_capacity(total), Vec::with_capacity(total));
        let mut last_row_above = 0..0;
        for band in labelled {
            let offset = runs.len();
            runs.extend_from_slice(&band.runs);
            parent.extend(band.parent.iter().map(|&p| p + offset as u32));
            let first_row = band.first_row.start + offset..band.first_row.end + offset;
            join_overlapping(&runs, &mut parent, last_row_above, first_row);
            last_row_above = band.last_row.start + offset..band.last_row.end + offset;
        }
        for i in 0..parent.len() {
            parent[i] = find(&mut parent, i as u32);
        }
        (Components { runs, width, height }, parent)
    }

    /// The components, by the roots `label` returned, keeping those `keep`
    /// accepts from their bounding box (`x0, y0, x1, y1`).
    pub fn select(&self, roots: &[u32], keep: impl Fn(u32, u32, u32, u32) -> bool) -> Vec<Component> {
        let mut boxes: Vec<(u32, u32, u32, u32, u32)> = vec![(u32::MAX, u32::MAX, 0, 0, 0); self.runs.len()];
        for (run, &root) in self.runs.iter().zip(roots) {
            let b = &mut boxes[root as usize];
            b.0 = b.0.min(run.x0);
            b.1 = b.1.min(run.y);
            b.2 = b.2.max(run.x1);
            b.3 = b.3.max(run.y + 1);
            b.4 += run.x1 - run.x0;
        }
        let mut slot = vec![u32::MAX; self.runs.len()];
        let mut kept: Vec<Component> = Vec::new();
        for (root, &(x0, y0, x1, y1, area)) in boxes.iter().enumerate() {
            if area > 0 && keep(x0, y0, x1, y1) {
                slot[root] = kept.len() as u32;
                kept.push(Component { x0, y0, x1, y1, area, runs: Vec::new() });
            }
        }
        for (i, &root) in roots.iter().enumerate() {
            if let Some(c) = kept.get_mut(slot[root as usize] as usize) {
                c.runs.push(i as u32);
            }
        }
        kept
    }

    /// Each row of the component with its leftmost dark pixel and the
    /// column after its rightmost one, top to bottom.
    pub fn row_extents(&self, c: &Component) -> Vec<(u32, u32, u32)> {
        let mut rows: Vec<(u32, u32, u32)> = (c.y0..c.y1).map(|y| (y, u32::MAX, 0)).collect();
        for &i in &c.runs {
            let run = self.runs[i as usize];
            let row = &mut rows[(run.y - c.y0) as usize];
            row.1 = row.1.min(run.x0);
            row.2 = row.2.max(run.x1);
        }
        rows.retain(|r| r.1 != u32::MAX);
        rows
    }

    /// Mean grey level of the component's pixels in `image`.
    pub fn mean_intensity(&self, image: &GrayImage, c: &Component) -> f64 {
        let w = self.width as usize;
        let sum: u64 = c
            .runs
            .iter()
            .map(|&i| {
                let run = self.runs[i as usize];
                let start = run.y as usize * w;
                image.as_raw()[start + run.x0 as usize..start + run.x1 as usize]
                    .iter()
                    .map(|&p| u64::from(p))
                    .sum::<u64>()
            })
            .sum();
        sum as f64 / f64::from(c.area.max(1))
    }

    /// The component alone, as a binary image of its bounding box grown by
    /// one pixel on each side (255 = the component), and that image's origin.
    pub fn mask(&self, c: &Component) -> (GrayImage, (u32, u32)) {
        let (ox, oy) = (c.x0.saturating_sub(1), c.y0.saturating_sub(1));
        let (w, h) = ((c.x1 + 1).min(self.width) - ox, (c.y1 + 1).min(self.height) - oy);
        let mut mask = GrayImage::new(w, h);
        for &i in &c.runs {
            let run = self.runs[i as usize];
            for x in run.x0..run.x1 {
                mask.put_pixel(x - ox, run.y - oy, image::Luma([255]));
            }
        }
        (mask, (ox, oy))
    }
}

/// Rows per band labelled on its own before the bands are joined.
const LABEL_BAND_ROWS: usize = 128;

/// One band's runs, their union-find parents (indices local to the band), and
/// the runs of its first and last rows.
struct Band {
    runs: Vec<Run>,
    parent: Vec<u32>,
    first_row: std::ops::Range<usize>,
    last_row: std::ops::Range<usize>,
}

/// Labels the rows of one band (`rows`, whole rows of width `w`, the first
/// being image row `y0`).
fn label_band(rows: &[u8], w: usize, y0: usize) -> Band {
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<u32> = Vec::new();
    let (mut first_row, mut previous) = (0..0, 0..0);
    for (dy, row) in rows.chunks_exact(w).enumerate() {
        let start = runs.len();
        let mut x = 0;
        while let Some(start) = row[x..].iter().position(|&v| v != 0) {
            let x0 = x + start;
            let x1 = row[x0..].iter().position(|&v| v == 0).map_or(w, |len| x0 + len);
            let index = runs.len() as u32;
            runs.push(Run { y: (y0 + dy) as u32, x0: x0 as u32, x1: x1 as u32 });
            parent.push(index);
            if x1 == w {
                break;
            }
            x = x1;
        }
        let current = start..runs.len();
        if dy == 0 {
            first_row = current.clone();
        } else {
            join_overlapping(&runs, &mut parent, previous.clone(), current.clone());
        }
        previous = current;
    }
    Band { runs, parent, first_row, last_row: previous }
}

/// Joins runs of consecutive rows that share at least one column.
fn join_overlapping(runs: &[Run], parent: &mut [u32], above: std::ops::Range<usize>, below: std::ops::Range<usize>) {
    let mut i = above.start;
    for j in below {
        let b = runs[j];
        while i < above.end && runs[i].x1 <= b.x0 {
            i += 1;
        }
        let mut k = i;
        while k < above.end && runs[k].x0 < b.x1 {
            union(parent, k as u32, j as u32);
            k += 1;
        }
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let grand = parent[parent[i as usize] as usize];
        parent[i as usize] = grand;
        i = grand;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // The lower index becomes the root, so roots stay in scan order.
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn threshold_marks_pixels_darker_than_their_clipped_neighbourhood_mean() {
        // Taller than one band of rows, so band edges are checked too.
        let img = GrayImage::from_fn(53, 150, |x, y| Luma([((x * 37 + y * 91 + x * y) % 251) as u8]));
        let (radius, delta) = (4i64, 7i64);
        let ours = threshold_dark(&img, radius as u32, delta as i32);
        for y in 0..150i64 {
            for x in 0..53i64 {
                let (mut sum, mut count) = (0i64, 0i64);
                for yy in (y - radius).max(0)..=(y + radius).min(149) {
                    for xx in (x - radius).max(0)..=(x + radius).min(52) {
                        sum += i64::from(img.get_pixel(xx as u32, yy as u32).0[0]);
                        count += 1;
                    }
                }
                let p = i64::from(img.get_pixel(x as u32, y as u32).0[0]);
                let dark = (p as f64) < sum as f64 / count as f64 - delta as f64;
                assert_eq!(ours[(y * 53 + x) as usize], u8::from(dark), "at ({x}, {y})");
            }
        }
    }

    #[test]
    fn images_narrower_or_shorter_than_the_window_are_thresholded() {
        for w in 1..=16u32 {
            for h in [1u32, 3, 200] {
                let img = GrayImage::from_fn(w, h, |x, y| Luma([((x * 53 + y * 29) % 256) as u8]));
                assert_eq!(threshold_dark(&img, 7, 7).len(), (w * h) as usize);
            }
        }
    }

    #[test]
    fn labels_4_connected_regions_with_their_boxes() {
        #[rustfmt::skip]
        let binary: Vec<u8> = vec![
            1, 1, 0, 0, 1,
            0, 1, 0, 1, 1,
            0, 0, 1, 0, 0, // diagonal to the first region: a separate one
            1, 0, 1, 1, 0,
        ];
        let (c, roots) = Components::label(&binary, 5, 4);
        let mut found = c.select(&roots, |_, _, _, _| true);
        found.sort_by_key(|c| (c.y0, c.x0));
        let boxes: Vec<(u32, u32, u32, u32, u32)> = found.iter().map(|c| (c.x0, c.y0, c.x1, c.y1, c.area)).collect();
        assert_eq!(boxes, [(0, 0, 2, 2, 3), (3, 0, 5, 2, 3), (2, 2, 4, 4, 3), (0, 3, 1, 4, 1)]);
        assert_eq!(c.row_extents(&found[2]), [(2, 2, 3), (3, 2, 4)]);
        let (mask, origin) = c.mask(&found[2]);
        assert_eq!(origin, (1, 1));
        assert_eq!(mask.get_pixel(1, 1).0[0], 255);
        assert_eq!(mask.get_pixel(2, 2).0[0], 255);
        assert_eq!(mask.get_pixel(2, 1).0[0], 0);
    }

    #[test]
    fn regions_spanning_several_bands_are_one_region() {
        // A 3-px-wide stripe down 300 rows (three bands), and a U whose arms
        // meet only in the last band.
        let (w, h) = (20u32, 300u32);
        let mut binary = vec![0u8; (w * h) as usize];
        for y in 0..h as usize {
            for x in 1..4 {
                binary[y * w as usize + x] = 1;
            }
            binary[y * w as usize + 10] = 1;
            binary[y * w as usize + 15] = 1;
        }
        for x in 10..=15 {
            binary[299 * w as usize + x] = 1;
        }
        let (c, roots) = Components::label(&binary, w, h);
        let mut found = c.select(&roots, |_, _, _, _| true);
        found.sort_by_key(|c| c.x0);
        let boxes: Vec<(u32, u32, u32, u32, u32)> = found.iter().map(|c| (c.x0, c.y0, c.x1, c.y1, c.area)).collect();
        assert_eq!(boxes, [(1, 0, 4, 300, 900), (10, 0, 16, 300, 604)]);
    }

    #[test]
    fn a_u_shape_joins_into_one_region() {
        #[rustfmt::skip]
        let binary: Vec<u8> = vec![
            1, 0, 1,
            1, 0, 1,
            1, 1, 1,
        ];
        let (c, roots) = Components::label(&binary, 3, 3);
        assert_eq!(c.select(&roots, |_, _, _, _| true).len(), 1);
    }
}

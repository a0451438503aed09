//! Printed markers lying on the surface: a white sheet with a black-bordered
//! bit grid, placed in world millimetres so that it goes through the same
//! homography as the texture.
//!
//! Layout of a print for an `n × n` code, in cells: a 1-cell black border
//! around the bits (the marker's outer square is `(n + 2)` cells, its side in
//! mm is `side_mm`), and a white quiet margin around that, on white paper.
//! Decoys look the same but carry bits that decode to no marker.

use crate::geometry::Point;
use crate::marker::Dictionary;
use crate::synth::noise::CellRng;
use serde::{Deserialize, Serialize};

/// What a print shows: a real code of the dictionary, or random bits that are
/// no code of it (a decoy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MarkerContent {
    Code { id: u32 },
    Decoy { cells: Vec<bool> },
}

/// One printed marker (or decoy) as the scene places it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerSpec {
    /// Dictionary name as [`Dictionary::by_name`] takes it (e.g. `ARUCO_ORIGINAL`).
    pub dictionary: String,
    pub content: MarkerContent,
    /// Side of the outer black square, mm.
    pub side_mm: f64,
    /// Where the marker's centre appears in the image, px.
    pub centre_px: Point,
    /// Direction of the printed top edge (top-left → top-right) in the image at
    /// the centre, degrees clockwise from the image x axis (y is down).
    pub rotation_deg: f64,
    /// Width of the white quiet margin, in cells.
    pub margin_cells: f64,
}

impl MarkerSpec {
    /// Marker `id` of `dictionary`, `side_mm` wide, centred at `centre_px`.
    pub fn code(dictionary: &str, id: u32, side_mm: f64, centre_px: Point, rotation_deg: f64) -> MarkerSpec {
        MarkerSpec {
            dictionary: dictionary.to_owned(),
            content: MarkerContent::Code { id },
            side_mm,
            centre_px,
            rotation_deg,
            margin_cells: 1.0,
        }
    }

    pub fn is_decoy(&self) -> bool {
        matches!(self.content, MarkerContent::Decoy { .. })
    }
}

/// Random `n × n` cells that [`Dictionary::identify`] rejects in every
/// rotation, in `dictionary` and in every common dictionary of the same size
/// (so no default detector reads them); `None` if none was found in many tries.
pub fn decoy_cells(dictionary: &Dictionary, seed: u64) -> Option<Vec<bool>> {
    let n = dictionary.marker_size;
    let same_size: Vec<&Dictionary> =
        Dictionary::common().into_iter().filter(|d| d.marker_size == n).chain([dictionary]).collect();
    let mut rng = CellRng::new(seed);
    (0..1000).find_map(|_| {
        let cells: Vec<bool> = (0..n * n).map(|_| rng.unit() < 0.5).collect();
        let bits = Dictionary::pack_cells(&cells);
        same_size.iter().all(|d| d.identify(bits).is_none()).then_some(cells)
    })
}

/// A print placed on the surface, in world millimetres.
#[derive(Debug, Clone)]
pub struct Print {
    centre: Point,
    /// Unit vector of the print's x axis (left to right along its top edge).
    x_axis: Point,
    /// Unit vector of the print's y axis (top to bottom), x_axis turned 90°
    /// clockwise in the y-down frame.
    y_axis: Point,
    cell_mm: f64,
    /// Bits per side.
    n: usize,
    /// Row-major, true = white.
    cells: Vec<bool>,
    margin_cells: f64,
    paper_tone: f32,
    ink_tone: f32,
}

impl Print {
    /// A print of `n × n` `cells`, `side_mm` wide, centred at world point `centre`,
    /// its top edge along the world direction `x_axis` (any non-zero vector).
    pub fn new(centre: Point, x_axis: Point, side_mm: f64, cells: Vec<bool>, n: usize, margin_cells: f64) -> Print {
        let x_axis = x_axis.scale(1.0 / x_axis.norm());
        let y_axis = Point::new(-x_axis.y, x_axis.x);
        Print {
            centre,
            x_axis,
            y_axis,
            cell_mm: side_mm / (n + 2) as f64,
            n,
            cells,
            margin_cells,
            paper_tone: 0.9,
            ink_tone: 0.05,
        }
    }

    /// The print's centre, world mm.
    pub fn centre(&self) -> Point {
        self.centre
    }

    /// Point at print coordinates `(a, b)` in cells from the outer top-left corner.
    fn world_at(&self, a: f64, b: f64) -> Point {
        let half = (self.n + 2) as f64 / 2.0;
        self.centre.add(self.x_axis.scale((a - half) * self.cell_mm)).add(self.y_axis.scale((b - half) * self.cell_mm))
    }

    /// The outer black square's corners: top-left, top-right, bottom-right,
    /// bottom-left of the print (OpenCV's order), world mm.
    pub fn corners(&self) -> [Point; 4] {
        let s = (self.n + 2) as f64;
        [self.world_at(0.0, 0.0), self.world_at(s, 0.0), self.world_at(s, s), self.world_at(0.0, s)]
    }

    /// The sheet's corners (marker plus quiet margin), world mm.
    pub fn paper_corners(&self) -> [Point; 4] {
        let (lo, hi) = (-self.margin_cells, (self.n + 2) as f64 + self.margin_cells);
        [self.world_at(lo, lo), self.world_at(hi, lo), self.world_at(hi, hi), self.world_at(lo, hi)]
    }

    /// The printed tone at world point `p`, or `None` off the sheet.
    #[inline]
    pub fn tone_at(&self, p: Point) -> Option<f32> {
        let d = p.sub(self.centre);
        let half = (self.n + 2) as f64 / 2.0;
        let a = d.dot(self.x_axis) / self.cell_mm + half;
        let b = d.dot(self.y_axis) / self.cell_mm + half;
        let outer = (self.n + 2) as f64;
        let on_paper = |v: f64| v >= -self.margin_cells && v < outer + self.margin_cells;
        if !(on_paper(a) && on_paper(b)) {
            return None;
        }
        if a < 0.0 || b < 0.0 || a >= outer || b >= outer {
            return Some(self.paper_tone);
        }
        let (col, row) = (a as usize, b as usize);
        let white = if col == 0 || row == 0 || col == self.n + 1 || row == self.n + 1 {
            false
        } else {
            self.cells[(row - 1) * self.n + (col - 1)]
        };
        Some(if white { self.paper_tone } else { self.ink_tone })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn print() -> Print {
        // 2 × 2 bits: white, black / black, white. Cell = 10 mm, side 40 mm.
        Print::new(Point::new(100.0, 50.0), Point::new(1.0, 0.0), 40.0, vec![true, false, false, true], 2, 1.0)
    }

    #[test]
    fn corners_are_in_opencv_order() {
        let c = print().corners();
        assert_eq!(c[0], Point::new(80.0, 30.0));
        assert_eq!(c[1], Point::new(120.0, 30.0));
        assert_eq!(c[2], Point::new(120.0, 70.0));
        assert_eq!(c[3], Point::new(80.0, 70.0));
    }

    #[test]
    fn border_bits_and_margin_print_as_laid_out() {
        let p = print();
        let at = |x, y| p.tone_at(Point::new(x, y));
        assert_eq!(at(85.0, 50.0), Some(0.05)); // left border
        assert_eq!(at(95.0, 45.0), Some(0.9)); // bit (0, 0) white
        assert_eq!(at(105.0, 45.0), Some(0.05)); // bit (0, 1) black
        assert_eq!(at(75.0, 50.0), Some(0.9)); // quiet margin
        assert_eq!(at(65.0, 50.0), None); // off the sheet
    }

    #[test]
    fn decoys_are_no_code() {
        let d = Dictionary::by_name("ARUCO_ORIGINAL").unwrap();
        let cells = decoy_cells(d, 42).unwrap();
        assert_eq!(cells.len(), 25);
        assert!(d.identify(Dictionary::pack_cells(&cells)).is_none());
    }
}

//! Plane geometry shared by every layer: points, polygons and homographies.
//!
//! Image coordinates follow the usual convention: x to the right, y down, and
//! pixel centres at integer + 0.5 (so the image spans `[0, w] × [0, h]`).

use serde::{Deserialize, Serialize};

/// A point in image or world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    pub fn distance(self, other: Point) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    #[allow(
        clippy::should_implement_trait,
        reason = "Point's arithmetic is five by-value methods (add, sub, scale, dot, cross) that read left to right in chains; operators for two of them would mix two styles"
    )]
    pub fn add(self, o: Point) -> Point {
        Point::new(self.x + o.x, self.y + o.y)
    }

    #[allow(clippy::should_implement_trait, reason = "see `add`")]
    pub fn sub(self, o: Point) -> Point {
        Point::new(self.x - o.x, self.y - o.y)
    }

    pub fn scale(self, k: f64) -> Point {
        Point::new(self.x * k, self.y * k)
    }

    /// z component of the cross product of `self` and `o` as 2-D vectors.
    pub fn cross(self, o: Point) -> f64 {
        self.x * o.y - self.y * o.x
    }

    pub fn dot(self, o: Point) -> f64 {
        self.x * o.x + self.y * o.y
    }

    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }

    /// `[x, y]`, the form used in JSON output.
    pub fn to_array(self) -> [f64; 2] {
        [self.x, self.y]
    }
}

/// The mean of `points` (the origin for none): a quadrilateral marker's
/// centre, an ROI's middle.
pub fn mean_point(points: &[Point]) -> Point {
    let sum = points.iter().fold(Point::new(0.0, 0.0), |acc, &p| acc.add(p));
    sum.scale(1.0 / points.len().max(1) as f64)
}

/// Signed area of a closed polygon (shoelace); positive when the vertices run
/// clockwise on screen (y down), i.e. counter-clockwise in maths orientation.
pub fn signed_area(poly: &[Point]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum::<f64>() / 2.0
}

/// Length of the closed outline through `poly`.
pub fn perimeter(poly: &[Point]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].distance(poly[(i + 1) % n])).sum()
}

/// Whether a closed polygon is strictly convex (all turns the same way, none flat).
pub fn is_convex(poly: &[Point]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut sign = 0.0;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let c = poly[(i + 2) % n];
        let turn = b.sub(a).cross(c.sub(b));
        if turn.abs() < 1e-12 {
            return false;
        }
        if sign == 0.0 {
            sign = turn.signum();
        } else if turn.signum() != sign {
            return false;
        }
    }
    true
}

/// Whether `p` lies inside the closed polygon `poly` (even-odd rule).
pub fn contains(poly: &[Point], p: Point) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// A projective map of the plane, as a row-major 3×3 matrix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Homography(pub [f64; 9]);

impl Homography {
    pub const IDENTITY: Homography = Homography([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);

    /// The homography that maps each `from[i]` to `to[i]`, or `None` when the
    /// points are degenerate (three of them collinear).
    pub fn from_points(from: &[Point; 4], to: &[Point; 4]) -> Option<Homography> {
        // Direct linear transform with h33 = 1: two equations per point pair.
        let mut a = [[0.0f64; 9]; 8];
        for i in 0..4 {
            let (x, y) = (from[i].x, from[i].y);
            let (u, v) = (to[i].x, to[i].y);
            a[2 * i] = [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, u];
            a[2 * i + 1] = [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, v];
        }
        let h = solve_linear_8(a)?;
        Some(Homography([h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0]))
    }

    pub fn apply(&self, p: Point) -> Point {
        let m = &self.0;
        let w = m[6] * p.x + m[7] * p.y + m[8];
        Point::new((m[0] * p.x + m[1] * p.y + m[2]) / w, (m[3] * p.x + m[4] * p.y + m[5]) / w)
    }

    /// The composition `self ∘ other` (apply `other` first).
    pub fn compose(&self, other: &Homography) -> Homography {
        let (a, b) = (&self.0, &other.0);
        let mut m = [0.0; 9];
        for r in 0..3 {
            for c in 0..3 {
                m[r * 3 + c] = (0..3).map(|k| a[r * 3 + k] * b[k * 3 + c]).sum();
            }
        }
        Homography(m)
    }

    pub fn inverse(&self) -> Option<Homography> {
        let m = &self.0;
        let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6]);
        if det.abs() < 1e-15 {
            return None;
        }
        let inv = [
            (m[4] * m[8] - m[5] * m[7]) / det,
            (m[2] * m[7] - m[1] * m[8]) / det,
            (m[1] * m[5] - m[2] * m[4]) / det,
            (m[5] * m[6] - m[3] * m[8]) / det,
            (m[0] * m[8] - m[2] * m[6]) / det,
            (m[2] * m[3] - m[0] * m[5]) / det,
            (m[3] * m[7] - m[4] * m[6]) / det,
            (m[1] * m[6] - m[0] * m[7]) / det,
            (m[0] * m[4] - m[1] * m[3]) / det,
        ];
        Some(Homography(inv))
    }
}

/// Solves an 8×8 system given as an augmented 8×9 matrix, by Gaussian
/// elimination with partial pivoting.
fn solve_linear_8(mut a: [[f64; 9]; 8]) -> Option<[f64; 8]> {
    for col in 0..8 {
        let pivot = (col..8).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        for row in 0..8 {
            if row != col {
                let (f, pivot_row) = (a[row][col] / a[col][col], a[col]);
                for (value, pivot) in a[row].iter_mut().zip(pivot_row).skip(col) {
                    *value -= f * pivot;
                }
            }
        }
    }
    let mut x = [0.0; 8];
    for i in 0..8 {
        x[i] = a[i][8] / a[i][i];
    }
    Some(x)
}

/// Intersection of the infinite lines `a0–a1` and `b0–b1`; `None` when parallel.
pub fn line_intersection(a0: Point, a1: Point, b0: Point, b1: Point) -> Option<Point> {
    let da = a1.sub(a0);
    let db = b1.sub(b0);
    let denom = da.cross(db);
    if denom.abs() < 1e-12 {
        return None;
    }
    let t = b0.sub(a0).cross(db) / denom;
    Some(a0.add(da.scale(t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> [Point; 4] {
        [Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(1.0, 1.0), Point::new(0.0, 1.0)]
    }

    #[test]
    fn homography_maps_the_four_points_and_inverts() {
        let to = [Point::new(10.0, 20.0), Point::new(110.0, 25.0), Point::new(105.0, 130.0), Point::new(5.0, 118.0)];
        let h = Homography::from_points(&square(), &to).unwrap();
        for (f, t) in square().iter().zip(&to) {
            assert!(h.apply(*f).distance(*t) < 1e-9);
        }
        let inv = h.inverse().unwrap();
        let p = Point::new(0.3, 0.7);
        assert!(inv.apply(h.apply(p)).distance(p) < 1e-9);
        assert!(h.compose(&inv).apply(Point::new(42.0, -3.0)).distance(Point::new(42.0, -3.0)) < 1e-6);
    }

    #[test]
    fn degenerate_points_have_no_homography() {
        let line = [Point::new(0.0, 0.0), Point::new(1.0, 1.0), Point::new(2.0, 2.0), Point::new(3.0, 3.0)];
        assert!(Homography::from_points(&square(), &line).is_none());
    }

    #[test]
    fn polygon_measures() {
        let sq = square();
        assert_eq!(signed_area(&sq), 1.0);
        assert_eq!(perimeter(&sq), 4.0);
        assert!(is_convex(&sq));
        assert!(contains(&sq, Point::new(0.5, 0.5)));
        assert!(!contains(&sq, Point::new(1.5, 0.5)));
        let dart = [Point::new(0.0, 0.0), Point::new(2.0, 1.0), Point::new(4.0, 0.0), Point::new(2.0, 3.0)];
        assert!(!is_convex(&dart));
    }

    #[test]
    fn lines_intersect() {
        let p =
            line_intersection(Point::new(0.0, 0.0), Point::new(2.0, 2.0), Point::new(0.0, 2.0), Point::new(2.0, 0.0))
                .unwrap();
        assert!(p.distance(Point::new(1.0, 1.0)) < 1e-12);
        assert!(
            line_intersection(Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(0.0, 1.0), Point::new(1.0, 1.0))
                .is_none()
        );
    }
}

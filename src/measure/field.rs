//! The scale across a photo taken at a tilt. A plane seen in perspective
//! has, at pixel `(x, y)`, a scale of `c · (1 + a·x + b·y)^{3/2}` px/mm (the
//! root of the photo → plane homography's Jacobian, as in
//! [`SurfaceScale`](crate::marker::SurfaceScale)), so the patch scales of one
//! photo, read by a model trained on local labels, fix `c`, `a` and `b`. The
//! fit is robust (Huber weights, iteratively re-weighted), and the tilt is
//! kept only where it stands out of the patches' own scatter: otherwise the
//! field is flat at the median, which is then the better figure everywhere.

use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// Fewest patches a tilt is fitted to.
pub const MIN_FIT_PATCHES: usize = 8;

/// Standard errors by which the fitted tilt must differ from none to be kept.
pub const TILT_SIGMAS: f64 = 3.0;

/// A tilt that changes the scale by less than this share anywhere in the
/// photo is dropped: it cannot matter to a measurement.
const MIN_TILT_EFFECT: f64 = 0.01;

/// Huber's tuning constant, in robust standard deviations of the residuals.
const HUBER_K: f64 = 1.345;

/// The photo's px/mm as a function of position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScaleField {
    /// Positions are measured from the photo's centre in units of its longer side.
    origin: Point,
    unit: f64,
    log_c: f64,
    a: f64,
    b: f64,
    /// How many standard errors the fitted tilt lies from none (0 when flat).
    pub tilt_sigmas: f64,
}

impl ScaleField {
    /// One scale everywhere.
    pub fn flat(px_per_mm: f64, width: u32, height: u32) -> ScaleField {
        let (origin, unit) = frame(width, height);
        ScaleField { origin, unit, log_c: px_per_mm.ln(), a: 0.0, b: 0.0, tilt_sigmas: 0.0 }
    }

    /// The field of a `width × height` photo from patch centres and their
    /// scales: tilted where the patches show a tilt beyond their scatter,
    /// flat at the median otherwise. `None` with no usable patch.
    pub fn fit(points: &[(Point, f64)], width: u32, height: u32) -> Option<ScaleField> {
        let points: Vec<(Point, f64)> = points.iter().copied().filter(|(_, s)| s.is_finite() && *s > 0.0).collect();
        let mut scales: Vec<f64> = points.iter().map(|&(_, s)| s).collect();
        scales.sort_by(f64::total_cmp);
        let median = crate::stats::quantile(&scales, 0.5)?;
        let flat = ScaleField::flat(median, width, height);
        if points.len() < MIN_FIT_PATCHES {
            return Some(flat);
        }
        let tilted = fit_tilt(&points, flat)?;
        let corners =
            [(0.0, 0.0), (f64::from(width), 0.0), (0.0, f64::from(height)), (f64::from(width), f64::from(height))];
        let bases: Vec<f64> = corners.iter().map(|&(x, y)| tilted.base(Point::new(x, y))).collect();
        let visible = bases.iter().all(|&b| b > 0.0);
        let matters = bases.iter().any(|&b| (b.powf(1.5) - 1.0).abs() > MIN_TILT_EFFECT);
        Some(if visible && matters && tilted.tilt_sigmas >= TILT_SIGMAS { tilted } else { flat })
    }

    /// The tilt the patches show, if they show one: [`ScaleField::fit`]
    /// when it is tilted. What the command line prints across a photo and
    /// what the app measures ROIs with, so that both read the same tilt.
    pub fn tilt_shown(points: &[(Point, f64)], width: u32, height: u32) -> Option<ScaleField> {
        ScaleField::fit(points, width, height).filter(ScaleField::is_tilted)
    }

    pub fn px_per_mm_at(&self, p: Point) -> f64 {
        (self.log_c + 1.5 * self.base(p).max(f64::MIN_POSITIVE).ln()).exp()
    }

    /// The least and greatest scale at the corners of a `width × height`
    /// photo, where a tilted field is at its extremes.
    pub fn range_over(&self, width: u32, height: u32) -> (f64, f64) {
        let (w, h) = (f64::from(width), f64::from(height));
        let at = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)].map(|(x, y)| self.px_per_mm_at(Point::new(x, y)));
        (at.iter().copied().fold(f64::INFINITY, f64::min), at.iter().copied().fold(0.0, f64::max))
    }

    pub fn is_tilted(&self) -> bool {
        self.a != 0.0 || self.b != 0.0
    }

    /// `1 + a·x + b·y` at photo pixel `p`.
    fn base(&self, p: Point) -> f64 {
        let (x, y) = self.normalised(p);
        1.0 + self.a * x + self.b * y
    }

    fn normalised(&self, p: Point) -> (f64, f64) {
        ((p.x - self.origin.x) / self.unit, (p.y - self.origin.y) / self.unit)
    }
}

fn frame(width: u32, height: u32) -> (Point, f64) {
    let (w, h) = (f64::from(width), f64::from(height));
    (Point::new(w / 2.0, h / 2.0), w.max(h).max(1.0))
}

/// Gauss–Newton on the log scales with Huber weights, from `start`.
fn fit_tilt(points: &[(Point, f64)], start: ScaleField) -> Option<ScaleField> {
    let xy: Vec<(f64, f64)> = points.iter().map(|&(p, _)| start.normalised(p)).collect();
    let z: Vec<f64> = points.iter().map(|&(_, s)| s.ln()).collect();
    let mut field = start;
    let mut sigma = 1.0;
    let mut normal = [[0.0; 3]; 3];
    for _ in 0..50 {
        let rows: Vec<([f64; 3], f64)> = xy
            .iter()
            .zip(&z)
            .map(|(&(x, y), &zi)| {
                let u = (1.0 + field.a * x + field.b * y).max(1e-3);
                ([1.0, 1.5 * x / u, 1.5 * y / u], zi - field.log_c - 1.5 * u.ln())
            })
            .collect();
        let mut abs: Vec<f64> = rows.iter().map(|(_, r)| r.abs()).collect();
        abs.sort_by(f64::total_cmp);
        sigma = (1.4826 * crate::stats::quantile(&abs, 0.5)?).max(1e-9);
        normal = [[0.0; 3]; 3];
        let mut rhs = [0.0; 3];
        for (j, r) in &rows {
            let w = (HUBER_K * sigma / r.abs().max(f64::MIN_POSITIVE)).min(1.0);
            for i in 0..3 {
                rhs[i] += w * j[i] * r;
                for k in 0..3 {
                    normal[i][k] += w * j[i] * j[k];
                }
            }
        }
        let step = solve3(normal, rhs)?;
        field.log_c += step[0];
        field.a += step[1];
        field.b += step[2];
        if step.iter().all(|s| s.abs() < 1e-10) {
            break;
        }
    }
    // The tilt's Wald statistic: (a, b) against its covariance σ² (JᵀWJ)⁻¹.
    let inverse = invert3(normal)?;
    let (caa, cab, cbb) = (inverse[1][1], inverse[1][2], inverse[2][2]);
    let det = caa * cbb - cab * cab;
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    let (a, b) = (field.a, field.b);
    let wald = (cbb * a * a - 2.0 * cab * a * b + caa * b * b) / det / (sigma * sigma);
    field.tilt_sigmas = wald.max(0.0).sqrt();
    Some(field)
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Solves `m · x = rhs` by Cramer's rule; `None` when `m` is singular.
fn solve3(m: [[f64; 3]; 3], rhs: [f64; 3]) -> Option<[f64; 3]> {
    let d = det3(&m);
    if d.is_nan() || d.abs() <= 1e-300 {
        return None;
    }
    Some(std::array::from_fn(|c| {
        let mut mc = m;
        for r in 0..3 {
            mc[r][c] = rhs[r];
        }
        det3(&mc) / d
    }))
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let columns: Option<Vec<[f64; 3]>> =
        (0..3).map(|c| solve3(m, std::array::from_fn(|r| if r == c { 1.0 } else { 0.0 }))).collect();
    let columns = columns?;
    Some(std::array::from_fn(|r| std::array::from_fn(|c| columns[c][r])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const W: u32 = 2000;
    const H: u32 = 1500;

    /// A plane 1.8× finer on the right than on the left, and a little along y.
    fn truth(p: Point) -> f64 {
        let (x, y) = ((p.x - 1000.0) / 2000.0, (p.y - 750.0) / 2000.0);
        4.0 * (1.0 + 0.45 * x - 0.1 * y).powf(1.5)
    }

    fn patches(n: usize, noise: f64, scale: impl Fn(Point) -> f64, seed: u64) -> Vec<(Point, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let p = Point::new(rng.random_range(150.0..1850.0), rng.random_range(150.0..1350.0));
                (p, scale(p) * (1.0 + noise * rng.random_range(-1.0..1.0)))
            })
            .collect()
    }

    #[test]
    fn noiseless_patches_give_the_plane_back() {
        let field = ScaleField::fit(&patches(50, 0.0, truth, 1), W, H).unwrap();
        assert!(field.is_tilted());
        for p in [Point::new(0.0, 0.0), Point::new(2000.0, 700.0), Point::new(400.0, 1500.0)] {
            assert!((field.px_per_mm_at(p) / truth(p) - 1.0).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn a_tilt_is_found_through_patch_noise_and_outliers() {
        let mut points = patches(50, 0.2, truth, 2);
        // A few patches on a stain read twice the scale.
        for p in points.iter_mut().take(4) {
            p.1 *= 2.0;
        }
        let field = ScaleField::fit(&points, W, H).unwrap();
        assert!(field.is_tilted() && field.tilt_sigmas > TILT_SIGMAS, "{field:?}");
        let mut scales: Vec<f64> = points.iter().map(|p| p.1).collect();
        scales.sort_by(f64::total_cmp);
        let median = crate::stats::quantile(&scales, 0.5).unwrap();
        // At the left and right edges the truth is 0.69× and 1.36× the middle's.
        for p in [Point::new(100.0, 750.0), Point::new(1900.0, 750.0)] {
            let err = (field.px_per_mm_at(p) / truth(p) - 1.0).abs();
            let flat_err = (median / truth(p) - 1.0).abs();
            assert!(
                err < 0.15 && err < flat_err / 2.0,
                "{p:?}: {:.1} % (the median: {:.1} %)",
                100.0 * err,
                100.0 * flat_err
            );
        }
    }

    #[test]
    fn a_photo_facing_the_surface_stays_flat_at_the_median() {
        for seed in 0..20 {
            let points = patches(50, 0.2, |_| 4.0, 10 + seed);
            let field = ScaleField::fit(&points, W, H).unwrap();
            let mut scales: Vec<f64> = points.iter().map(|p| p.1).collect();
            scales.sort_by(f64::total_cmp);
            let median = crate::stats::quantile(&scales, 0.5).unwrap();
            // A 3σ test passes a flat photo but rarely; allow one in twenty.
            if !field.is_tilted() {
                assert!((field.px_per_mm_at(Point::new(0.0, 0.0)) - median).abs() < 1e-12);
            }
        }
        let tilted =
            (0..20).filter(|s| ScaleField::fit(&patches(50, 0.2, |_| 4.0, 10 + s), W, H).unwrap().is_tilted()).count();
        assert!(tilted <= 1, "{tilted} of 20 flat photos fitted with a tilt");
    }

    #[test]
    fn too_few_patches_give_a_flat_field() {
        let field = ScaleField::fit(&patches(5, 0.0, truth, 3), W, H).unwrap();
        assert!(!field.is_tilted());
        assert_eq!(ScaleField::fit(&[], W, H), None);
    }
}

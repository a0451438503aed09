//! Seeded random placement of rotated square patches in a photo, away from
//! exclusion polygons, and the largest square a photo has room for.
//!
//! A candidate draws its angle uniformly in `[0, π)` first, then its centre
//! uniformly over the positions where the square at that angle stays inside
//! the image; it is kept when its square touches no exclusion. So the angles
//! of kept patches are uniform except for what the exclusions remove, and
//! the image border never costs a try.

use super::region::{Bounds, distance_to_polygon, inside_image, polygons_touch};
use super::{Patch, PatchError, PatchSpec};
use crate::geometry::Point;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Places patches in one photo: its size and the polygons to keep clear of.
#[derive(Debug, Clone)]
pub struct PatchSampler<'a> {
    width: u32,
    height: u32,
    exclusions: &'a [Vec<Point>],
    bounds: Vec<Bounds>,
}

/// Patches placed within a budget of tries, however many that was.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    pub patches: Vec<Patch>,
    /// Candidates drawn, kept or not.
    pub tries: usize,
}

impl<'a> PatchSampler<'a> {
    /// A sampler for a `width × height` photo; `exclusions` are closed
    /// polygons (already grown by their safety margins, see
    /// [`grow_outward`](super::grow_outward)).
    pub fn new(width: u32, height: u32, exclusions: &'a [Vec<Point>]) -> Self {
        let bounds = exclusions.iter().map(|e| Bounds::of(e)).collect();
        PatchSampler { width, height, exclusions, bounds }
    }

    /// Whether `patch` lies wholly inside the image and touches no exclusion.
    pub fn fits(&self, patch: &Patch) -> bool {
        let corners = patch.corners();
        if !inside_image(&corners, f64::from(self.width), f64::from(self.height)) {
            return false;
        }
        let b = Bounds::of(&corners);
        !self.exclusions.iter().zip(&self.bounds).any(|(e, eb)| eb.overlaps(&b) && polygons_touch(&corners, e))
    }

    /// One candidate of side `size_px`: a uniform angle, then a uniform centre
    /// among those that keep the turned square inside the image. `None` when
    /// the square at that angle is wider than the image.
    pub fn candidate(&self, size_px: f64, rng: &mut ChaCha8Rng) -> Option<Patch> {
        let angle_rad = rng.random_range(0.0..std::f64::consts::PI);
        let (s, c) = angle_rad.sin_cos();
        let half_extent = size_px / 2.0 * (s.abs() + c.abs());
        let x = uniform_between(rng, half_extent, f64::from(self.width) - half_extent);
        let y = uniform_between(rng, half_extent, f64::from(self.height) - half_extent);
        Some(Patch { centre: Point::new(x?, y?), angle_rad, size_px })
    }

    /// Draws candidates until one fits or `max_tries` are spent; returns it
    /// (if any) and the tries used.
    pub fn place(&self, size_px: f64, rng: &mut ChaCha8Rng, max_tries: usize) -> (Option<Patch>, usize) {
        for tries in 1..=max_tries {
            if let Some(p) = self.candidate(size_px, rng).filter(|p| self.fits(p)) {
                return (Some(p), tries);
            }
        }
        (None, max_tries)
    }

    /// Up to `count` patches of side `size_px` within `max_tries` candidates
    /// in all, from one ChaCha8 stream seeded by `seed`.
    pub fn sample(&self, size_px: f64, count: usize, seed: u64, max_tries: usize) -> Sampled {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Sampled { patches: Vec::with_capacity(count), tries: 0 };
        while out.patches.len() < count && out.tries < max_tries {
            let (patch, used) = self.place(size_px, &mut rng, max_tries - out.tries);
            out.tries += used;
            out.patches.extend(patch);
        }
        out
    }
}

/// A uniform draw in `[lo, hi]` (always consuming one draw, for
/// reproducible streams), or `None` when the range is empty.
fn uniform_between(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> Option<f64> {
    let t: f64 = rng.random();
    (hi >= lo).then_some(lo + t * (hi - lo))
}

/// As many as possible of `count` patches (up to `max_tries` candidates in
/// all), for callers that can work with fewer; fails only on a bad spec.
pub fn sample_patches_partial(
    width: u32,
    height: u32,
    spec: &PatchSpec,
    exclusions: &[Vec<Point>],
    count: usize,
    seed: u64,
    max_tries: usize,
) -> Result<Sampled, PatchError> {
    spec.validate()?;
    Ok(PatchSampler::new(width, height, exclusions).sample(spec.size_px, count, seed, max_tries))
}

/// Exactly `count` patches of `spec.size_px` at random centres and angles,
/// inside the image and clear of every exclusion, deterministic by `seed`;
/// an error saying how many fitted when `max_tries` candidates were not enough.
pub fn sample_patches(
    width: u32,
    height: u32,
    spec: &PatchSpec,
    exclusions: &[Vec<Point>],
    count: usize,
    seed: u64,
    max_tries: usize,
) -> Result<Vec<Patch>, PatchError> {
    let got = sample_patches_partial(width, height, spec, exclusions, count, seed, max_tries)?;
    if got.patches.len() < count {
        return Err(PatchError::NoRoom {
            size_px: spec.size_px,
            width,
            height,
            wanted: count,
            placed: got.patches.len(),
            tries: got.tries,
        });
    }
    Ok(got.patches)
}

/// Candidate centres per image side in the coarse search of [`largest_free_square`].
const COARSE_GRID: usize = 48;
/// Halvings of the step in its local refinement.
const REFINE_STEPS: usize = 24;

/// The side of the largest square that fits somewhere in the photo at every
/// rotation: inside the image and clear of the exclusions.
///
/// A square of side `s` fits at every angle about a centre exactly when the
/// disc of radius `s / √2` around it does, so this is `√2` times the radius
/// of the largest free disc, found by a grid search over centres refined
/// locally around the best few. The clearance is 1-Lipschitz in the centre,
/// so the answer is never above the truth and is within a fraction of a
/// pixel of it.
pub fn largest_free_square(width: u32, height: u32, exclusions: &[Vec<Point>]) -> f64 {
    let (w, h) = (f64::from(width), f64::from(height));
    let clearance = |p: Point| {
        let border = p.x.min(w - p.x).min(p.y).min(h - p.y);
        exclusions.iter().map(|e| distance_to_polygon(e, p)).fold(border, f64::min).max(0.0)
    };
    let (dx, dy) = (w / COARSE_GRID as f64, h / COARSE_GRID as f64);
    let mut coarse: Vec<(f64, Point)> = (0..COARSE_GRID)
        .flat_map(|i| (0..COARSE_GRID).map(move |j| Point::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dy)))
        .map(|p| (clearance(p), p))
        .collect();
    coarse.sort_by(|a, b| b.0.total_cmp(&a.0));
    let best = coarse.iter().take(8).map(|&(r, p)| refine_clearance(&clearance, p, r, dx.max(dy))).fold(0.0, f64::max);
    best * std::f64::consts::SQRT_2
}

/// Hill-climbs the clearance from `p` by compass steps, halving the step
/// whenever no neighbour improves.
fn refine_clearance(clearance: &impl Fn(Point) -> f64, mut p: Point, mut best: f64, mut step: f64) -> f64 {
    for _ in 0..REFINE_STEPS {
        let moves =
            [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        let better = moves
            .iter()
            .map(|&(mx, my)| p.add(Point::new(mx * step, my * step)))
            .map(|q| (clearance(q), q))
            .filter(|(r, _)| *r > best)
            .max_by(|a, b| a.0.total_cmp(&b.0));
        match better {
            Some((r, q)) => (best, p) = (r, q),
            None => step /= 2.0,
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patches::grow_outward;

    fn marker_at(x: f64, y: f64, side: f64, turn: f64) -> Vec<Point> {
        let c = Point::new(x, y);
        (0..4)
            .map(|k| {
                let a = turn + std::f64::consts::FRAC_PI_4 + k as f64 * std::f64::consts::FRAC_PI_2;
                c.add(Point::new(a.cos(), a.sin()).scale(side / std::f64::consts::SQRT_2))
            })
            .collect()
    }

    #[test]
    fn no_patch_touches_the_marker_or_leaves_the_image_over_many_seeds() {
        let spec = PatchSpec { size_px: 300.0, out_px: 64 };
        for seed in 0..200u64 {
            // A different photo, marker and margin for each seed.
            let (w, h) = (900 + (seed % 7) as u32 * 60, 700 + (seed % 5) as u32 * 50);
            let marker = marker_at(
                200.0 + (seed % 11) as f64 * 50.0,
                150.0 + (seed % 3) as f64 * 150.0,
                120.0,
                seed as f64 * 0.37,
            );
            let margin = 10.0 + (seed % 4) as f64 * 15.0;
            let exclusion = vec![grow_outward(&marker, margin)];
            let got = sample_patches_partial(w, h, &spec, &exclusion, 20, seed, 20_000).unwrap();
            assert!(!got.patches.is_empty(), "seed {seed}: nothing placed");
            for p in &got.patches {
                let corners = p.corners();
                assert!(inside_image(&corners, w as f64, h as f64), "seed {seed}: {p:?} leaves the image");
                assert!((0.0..std::f64::consts::PI).contains(&p.angle_rad));
                // Every point of the square, sampled densely, stays clear of
                // the marker by the margin.
                for i in 0..=30 {
                    for j in 0..=30 {
                        let q = p.to_image(i as f64 * p.size_px / 30.0, j as f64 * p.size_px / 30.0);
                        assert!(
                            distance_to_polygon(&marker, q) >= margin - 1e-9,
                            "seed {seed}: {q:?} within the margin"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_patches() {
        let spec = PatchSpec { size_px: 200.0, out_px: 64 };
        let ex = vec![grow_outward(&marker_at(400.0, 300.0, 100.0, 0.2), 20.0)];
        let a = sample_patches(1000, 700, &spec, &ex, 30, 42, 10_000).unwrap();
        let b = sample_patches(1000, 700, &spec, &ex, 30, 42, 10_000).unwrap();
        let c = sample_patches(1000, 700, &spec, &ex, 30, 43, 10_000).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn angles_spread_over_the_half_turn() {
        let spec = PatchSpec { size_px: 100.0, out_px: 32 };
        let got = sample_patches(2000, 2000, &spec, &[], 2000, 5, 100_000).unwrap();
        let mut quarters = [0usize; 4];
        for p in &got {
            quarters[(p.angle_rad / std::f64::consts::FRAC_PI_4) as usize] += 1;
        }
        assert!(quarters.iter().all(|&q| (420..580).contains(&q)), "{quarters:?}");
    }

    #[test]
    fn no_room_says_how_many_fitted_and_why() {
        let spec = PatchSpec { size_px: 850.0, out_px: 299 };
        let marker = vec![grow_outward(&marker_at(600.0, 400.0, 300.0, 0.0), 30.0)];
        let err = sample_patches(1200, 800, &spec, &marker, 50, 1, 500).unwrap_err();
        assert_eq!(
            err.to_string(),
            "no room for 50 patches of 850 px outside the marker and ROIs in a 1200×800 photo: 0 of 50 placed after 500 tries"
        );
        let partial = sample_patches_partial(1200, 800, &spec, &marker, 50, 1, 500).unwrap();
        assert_eq!((partial.patches.len(), partial.tries), (0, 500));
    }

    #[test]
    fn partial_sampling_returns_what_fits() {
        // Room on the left only: a 400 × 260 strip.
        let spec = PatchSpec { size_px: 200.0, out_px: 64 };
        let block = vec![vec![
            Point::new(400.0, 0.0),
            Point::new(1000.0, 0.0),
            Point::new(1000.0, 260.0),
            Point::new(400.0, 260.0),
        ]];
        let got = sample_patches_partial(1000, 260, &spec, &block, 10, 3, 5_000).unwrap();
        assert_eq!(got.patches.len(), 10);
        assert!(got.patches.iter().all(|p| p.corners().iter().all(|c| c.x < 400.0)));
        assert!(matches!(
            sample_patches(1000, 260, &PatchSpec { size_px: 400.0, out_px: 64 }, &block, 1, 3, 1000),
            Err(PatchError::NoRoom { placed: 0, .. })
        ));
    }

    #[test]
    fn largest_free_square_fits_the_widest_free_disc() {
        // Nothing excluded: the disc is the image's inscribed one.
        let s = largest_free_square(1000, 400, &[]);
        assert!((s - 400.0 / std::f64::consts::SQRT_2).abs() < 0.5, "{s}");
        // A marker filling the right part leaves a 300 × 400 free strip on the left.
        let wall = vec![vec![
            Point::new(300.0, 0.0),
            Point::new(1000.0, 0.0),
            Point::new(1000.0, 400.0),
            Point::new(300.0, 400.0),
        ]];
        let s = largest_free_square(1000, 400, &wall);
        assert!((s - 300.0 / std::f64::consts::SQRT_2).abs() < 0.5, "{s}");
        // And that square, at any angle, really fits there.
        let sampler = PatchSampler::new(1000, 400, &wall);
        for k in 0..16 {
            let p = Patch { centre: Point::new(150.0, 200.0), angle_rad: k as f64 * 0.2, size_px: s - 0.01 };
            assert!(sampler.fits(&p), "{p:?}");
        }
    }
}

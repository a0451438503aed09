//! Brick and block walls in stretcher bond.
//!
//! Units have their real work sizes (a UK/EU brick is 215 × 65 mm, a concrete
//! block 440 × 215 mm, both laid with 10 mm joints), so coursing and joint
//! spacing are a true scale cue. Each unit has its own tone and surface grain;
//! edges are worn by noise of a few millimetres; joints are mortar with sand
//! grain and a shadow on the upper side of recessed bed joints. Edges are
//! antialiased from the signed distance to the worn unit outline.

use super::Surface;
use crate::synth::noise::{CellRng, Fbm, derive, hash2, mix64, octave_weight, unit};

/// What a masonry wall is made of, in millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    /// Unit face length and height.
    pub unit_mm: (f64, f64),
    /// Joint width (bed and head joints alike).
    pub joint_mm: f64,
    /// Mean tone of the units and the unit-to-unit spread.
    pub unit_tone: (f64, f64),
    /// Mortar tone.
    pub mortar_tone: f64,
    /// Surface grain: coarse amplitude and wavelength (mm), fine speckle amplitude.
    pub grain: (f64, f64, f64),
    /// Amplitude of edge wear, mm.
    pub wear_mm: f64,
    /// Depth of the shadow in bed joints (0 = flush joints).
    pub joint_shadow: f64,
    /// Darkness of the small pits in the unit faces.
    pub pits: f64,
}

impl Recipe {
    /// Bricks (most walls) or concrete blocks, with a random palette.
    pub fn random(seed: u64) -> Recipe {
        let mut r = CellRng::new(derive(seed, 0xB41C));
        let block = r.unit() < 0.3;
        let unit_mm = if block { (440.0, 215.0) } else { (215.0, 65.0) };
        let unit_tone = if block { r.range(0.5, 0.68) } else { r.range(0.25, 0.55) };
        Recipe {
            unit_mm,
            joint_mm: r.range(8.0, 12.0),
            unit_tone: (unit_tone, r.range(0.02, 0.08)),
            mortar_tone: r.range(0.55, 0.8),
            grain: (
                r.range(0.02, 0.06),
                r.range(6.0, 20.0),
                if block { r.range(0.06, 0.12) } else { r.range(0.03, 0.07) },
            ),
            wear_mm: r.range(0.3, 2.0),
            joint_shadow: r.range(0.0, 0.35),
            pits: r.range(0.05, 0.3),
        }
    }
}

/// A prepared masonry surface (unbounded: it needs no feature lists).
pub struct MasonrySurface {
    recipe: Recipe,
    seed: u64,
    coarse: Fbm,
    speckle: Fbm,
    wear: Fbm,
    mortar_sand: Fbm,
    /// The most the wear noise can move an edge, mm.
    wear_reach: f64,
}

impl MasonrySurface {
    pub fn new(recipe: Recipe, seed: u64) -> MasonrySurface {
        MasonrySurface {
            coarse: Fbm {
                seed: derive(seed, 1),
                wavelength_mm: recipe.grain.1,
                octaves: 3,
                gain: 0.5,
                amplitude: recipe.grain.0,
            },
            speckle: Fbm {
                seed: derive(seed, 2),
                wavelength_mm: 1.6,
                octaves: 2,
                gain: 0.6,
                amplitude: recipe.grain.2,
            },
            wear: Fbm { seed: derive(seed, 3), wavelength_mm: 8.0, octaves: 3, gain: 0.5, amplitude: recipe.wear_mm },
            mortar_sand: Fbm { seed: derive(seed, 4), wavelength_mm: 1.5, octaves: 2, gain: 0.6, amplitude: 0.06 },
            wear_reach: recipe.wear_mm * (1.0 + 0.5 + 0.25),
            seed,
            recipe,
        }
    }

    /// Horizontal offset of a course: half a unit on alternate courses (stretcher
    /// bond), plus a few millimetres of laying error.
    fn course_offset(&self, course: i64) -> f64 {
        let (length, _) = self.recipe.unit_mm;
        let jitter = (unit(hash2(self.seed, 0, course)) - 0.5) * 8.0;
        if course.rem_euclid(2) == 1 { length / 2.0 + jitter } else { jitter }
    }

    /// Base tone of unit `(column, course)`, before its surface grain.
    fn unit_tone(&self, column: i64, course: i64) -> f64 {
        let h = hash2(derive(self.seed, 5), column, course);
        let (mean, spread) = self.recipe.unit_tone;
        mean + spread * crate::synth::noise::normal_pair(h).0
    }

    /// Surface grain of the units at a point (one field over the wall; each
    /// unit's own base tone sets it apart from its neighbours), with pits.
    fn unit_grain(&self, x: f64, y: f64, mm_per_px: f64) -> f64 {
        self.coarse.at(x, y, mm_per_px) + self.speckle.at(x, y, mm_per_px) - self.pit_depth(x, y, mm_per_px)
    }

    /// Small round pits in the unit faces: at most one per 3 mm lattice cell,
    /// kept inside its cell so that one cell decides each point. Below the
    /// pixel they fade into the mean instead of aliasing.
    fn pit_depth(&self, x: f64, y: f64, mm_per_px: f64) -> f64 {
        const CELL_MM: f64 = 3.0;
        let (cx, cy) = ((x / CELL_MM).floor(), (y / CELL_MM).floor());
        let h = hash2(derive(self.seed, 6), cx as i64, cy as i64);
        if unit(h) > 0.35 {
            return 0.0;
        }
        let radius = 0.2 + 0.5 * unit(mix64(h ^ 1));
        let visible = octave_weight(4.0 * radius, mm_per_px);
        if visible <= 0.0 {
            return 0.0;
        }
        let room = CELL_MM - 2.0 * radius;
        let px = (cx * CELL_MM) + radius + room * unit(mix64(h ^ 2));
        let py = (cy * CELL_MM) + radius + room * unit(mix64(h ^ 3));
        let d = (x - px).hypot(y - py) - radius;
        visible * self.recipe.pits * (0.5 - d / mm_per_px).clamp(0.0, 1.0)
    }

    fn mortar_tone(&self, y_in_course: f64, x: f64, y: f64, mm_per_px: f64) -> f64 {
        let (_, height) = self.recipe.unit_mm;
        let joint = self.recipe.joint_mm;
        // In the bed joint below a unit, the upper part lies in the unit's shadow.
        let shade = if y_in_course > height {
            let depth = 1.0 - ((y_in_course - height) / joint).clamp(0.0, 1.0);
            1.0 - self.recipe.joint_shadow * depth
        } else {
            1.0
        };
        (self.recipe.mortar_tone + self.mortar_sand.at(x, y, mm_per_px)) * shade
    }
}

impl Surface for MasonrySurface {
    fn tone(&self, x: f64, y: f64, mm_per_px: f64) -> f32 {
        let (length, height) = self.recipe.unit_mm;
        let joint = self.recipe.joint_mm;
        let pitch_y = height + joint;
        let pitch_x = length + joint;
        let course = (y / pitch_y).floor() as i64;
        // The point can be covered by a unit of this course (this column or the
        // next, across a head joint) or of the next course (across a bed joint).
        let mut candidates = [(0i64, 0i64, f64::INFINITY); 3];
        let mut n = 0;
        for c in [course, course + 1] {
            let yl = y - c as f64 * pitch_y;
            if c != course && yl < -joint {
                continue;
            }
            let xl = x - self.course_offset(c);
            let column = (xl / pitch_x).floor() as i64;
            let u = xl - column as f64 * pitch_x;
            // Distance to this unit and, past its end, to the next one along.
            let dy = (-yl).max(yl - height);
            let d_here = (-u).max(u - length).max(dy);
            let d_next = (pitch_x - u).max(u - pitch_x - length).max(dy);
            candidates[n] = (column, c, d_here);
            n += 1;
            if c == course && n < 3 {
                candidates[n] = (column + 1, c, d_next);
                n += 1;
            }
        }
        // Wear eats into the units from their outline; it only matters within
        // its reach of an edge, so the noise is skipped elsewhere.
        let near_edge =
            candidates[..n].iter().any(|&(_, _, d)| d > -self.wear_reach - 0.5 * mm_per_px && d < 0.5 * mm_per_px);
        if near_edge {
            let wear = self.wear.at(x, y, mm_per_px.max(0.5)).abs();
            candidates[..n].iter_mut().for_each(|c| c.2 += wear);
        }
        let y_in_course = y - course as f64 * pitch_y;
        let mut colour = 0.0;
        let mut alpha = 0.0;
        for &(column, c, d) in &candidates[..n] {
            let cover = (0.5 - d / mm_per_px).clamp(0.0, 1.0);
            if cover > 0.0 {
                colour += (1.0 - alpha) * cover * self.unit_tone(column, c);
                alpha += (1.0 - alpha) * cover;
            }
        }
        if alpha > 0.0 {
            colour += alpha * self.unit_grain(x, y, mm_per_px);
        }
        if alpha < 0.999 {
            colour += (1.0 - alpha) * self.mortar_tone(y_in_course, x, y, mm_per_px);
        }
        colour.clamp(0.0, 1.0) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain_bricks() -> MasonrySurface {
        let recipe = Recipe {
            unit_mm: (215.0, 65.0),
            joint_mm: 10.0,
            unit_tone: (0.3, 0.0),
            mortar_tone: 0.8,
            grain: (0.0, 10.0, 0.0),
            wear_mm: 0.0,
            joint_shadow: 0.0,
            pits: 0.0,
        };
        let mut s = MasonrySurface::new(recipe, 1);
        s.mortar_sand.amplitude = 0.0;
        s
    }

    #[test]
    fn courses_repeat_at_unit_height_plus_joint() {
        let s = plain_bricks();
        let x = 300.0;
        // Mid-brick and mid-joint down one column of courses, 75 mm apart.
        for course in 0..4 {
            let top = course as f64 * 75.0;
            let mid_unit = s.course_offset(course) + 100.0;
            assert!((s.tone(mid_unit, top + 30.0, 0.1) - 0.3).abs() < 0.01, "unit of course {course}");
            assert!((s.tone(x, top + 70.0, 0.1) - 0.8).abs() < 0.01, "bed joint of course {course}");
        }
    }

    #[test]
    fn head_joints_are_a_joint_wide() {
        let s = plain_bricks();
        let offset = s.course_offset(0);
        // In course 0 the head joint after the first unit spans [215, 225] + offset.
        assert!((s.tone(offset + 100.0, 30.0, 0.1) - 0.3).abs() < 0.01);
        assert!((s.tone(offset + 220.0, 30.0, 0.1) - 0.8).abs() < 0.01);
        assert!((s.tone(offset + 230.0, 30.0, 0.1) - 0.3).abs() < 0.01);
        // Half a pixel into the joint the edge is half covered.
        let edge = s.tone(offset + 215.0, 30.0, 1.0);
        assert!((edge - 0.55).abs() < 0.02, "{edge}");
    }
}

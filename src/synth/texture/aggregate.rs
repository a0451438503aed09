//! Particulate surfaces: stones of many sizes set in a finer matrix.
//!
//! Concrete and asphalt differ in their recipe, not in how they are drawn.
//! The stones follow a grading curve of Fuller–Thompson form, where the share
//! of aggregate passing a sieve of size d is (d / D)^n with D the maximum size
//! and n about 0.45–0.5 (Fuller and Thompson 1907; n = 0.45 is the FHWA
//! maximum-density line used for asphalt mixes). The curve is split into
//! sieve classes of halving size; each class gets the area intensity its share
//! implies and is scattered as a Poisson process over a lattice of generation
//! cells, each cell seeded from its coordinates, so the same seed always puts
//! the same stone at the same place in millimetres, whatever part of the
//! surface is rendered. Larger stones are drawn over smaller ones, so small
//! particles fill the gaps between big ones as they do in a real section.
//!
//! Particles finer than the pixel (below 1.5 px) are not drawn one by one:
//! their share of the area shifts the matrix tone instead, and the matrix's
//! own noise carries the sand-sized detail.

use super::Surface;
use super::grid::{Grid, Rect};
use crate::synth::noise::{CellRng, Fbm, derive, hash2};

/// How a particulate surface is made, in physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    /// Largest stone, mm (the grading curve's D).
    pub max_size_mm: f64,
    /// Smallest stone drawn as a particle, mm; finer material is matrix.
    pub min_size_mm: f64,
    /// Exponent n of the grading curve (d / D)^n.
    pub fuller_exponent: f64,
    /// Total area intensity of stones (expected stone area per unit area,
    /// before overlaps; the covered fraction is 1 − e^(−intensity)).
    pub stone_intensity: f64,
    /// Share of rounded (gravel) stones; the rest are angular (crushed).
    pub rounded_share: f64,
    /// Mean and spread of the stones' tones.
    pub stone_tone: (f64, f64),
    /// Amplitude of the mineral grain inside each stone.
    pub stone_grain: f64,
    /// Strength of the shading that makes stones look rounded under a
    /// low light: relative brightening on the lit side, darkening opposite.
    pub relief: f64,
    /// Direction the light comes from, degrees in the surface plane.
    pub light_deg: f64,
    /// Base tone of the matrix (cement paste or bitumen mastic).
    pub matrix_tone: f64,
    /// Large-scale mottling of the matrix: amplitude and coarsest wavelength (mm).
    pub mottle: (f64, f64),
    /// Sand-sized grain of the matrix: amplitude and coarsest wavelength (mm).
    pub sand: (f64, f64),
    /// Air voids / surface pores: area intensity, diameter range (mm), tone.
    pub voids: (f64, (f64, f64), f64),
}

impl Recipe {
    /// A concrete surface: gravel or crushed stone up to 16–32 mm in grey paste,
    /// with pores of 0.5–6 mm. How much aggregate shows varies, from a formed face
    /// (mostly paste) to an exposed or worn one.
    pub fn concrete(seed: u64) -> Recipe {
        let mut r = CellRng::new(derive(seed, 0xC0C0));
        let max_size_mm = [16.0, 22.4, 32.0][(r.unit() * 3.0) as usize];
        let paste = r.range(0.5, 0.72);
        Recipe {
            max_size_mm,
            min_size_mm: 1.0,
            fuller_exponent: r.range(0.42, 0.55),
            stone_intensity: r.range(0.3, 0.85),
            rounded_share: r.unit(),
            stone_tone: (paste + r.range(-0.2, 0.15), r.range(0.05, 0.13)),
            stone_grain: r.range(0.02, 0.07),
            relief: r.range(0.0, 0.12),
            light_deg: r.range(0.0, 360.0),
            matrix_tone: paste,
            mottle: (r.range(0.02, 0.07), r.range(60.0, 200.0)),
            sand: (r.range(0.03, 0.07), r.range(1.5, 3.0)),
            voids: (r.range(0.004, 0.03), (0.5, r.range(3.0, 6.0)), r.range(0.12, 0.3)),
        }
    }

    /// An asphalt surface: dense-graded angular stone up to 8–16 mm in dark
    /// binder, with small voids.
    pub fn asphalt(seed: u64) -> Recipe {
        let mut r = CellRng::new(derive(seed, 0xA5A5));
        let max_size_mm = [8.0, 11.2, 16.0][(r.unit() * 3.0) as usize];
        let binder = r.range(0.07, 0.2);
        Recipe {
            max_size_mm,
            min_size_mm: 1.0,
            fuller_exponent: r.range(0.45, 0.55),
            stone_intensity: r.range(0.6, 1.1),
            rounded_share: r.range(0.0, 0.15),
            stone_tone: (r.range(0.3, 0.6), r.range(0.06, 0.12)),
            stone_grain: r.range(0.02, 0.05),
            relief: r.range(0.05, 0.25),
            light_deg: r.range(0.0, 360.0),
            matrix_tone: binder,
            mottle: (r.range(0.01, 0.04), r.range(80.0, 250.0)),
            sand: (r.range(0.03, 0.06), r.range(1.0, 2.0)),
            voids: (r.range(0.01, 0.05), (1.0, r.range(3.0, 5.0)), binder * r.range(0.2, 0.5)),
        }
    }

    /// Sieve classes of halving size from the maximum down to the minimum, each
    /// with its share of the stone area from the grading curve.
    pub fn size_classes(&self) -> Vec<SizeClass> {
        let passing = |d: f64| (d / self.max_size_mm).powf(self.fuller_exponent);
        let below_min = passing(self.min_size_mm);
        let mut classes = Vec::new();
        let mut hi = self.max_size_mm;
        while hi > self.min_size_mm * 1.0001 {
            let lo = (hi / 2.0).max(self.min_size_mm);
            let share = (passing(hi) - passing(lo)) / (1.0 - below_min);
            classes.push(SizeClass { min_mm: lo, max_mm: hi, intensity: share * self.stone_intensity });
            hi = lo;
        }
        classes
    }
}

/// One sieve class of particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeClass {
    pub min_mm: f64,
    pub max_mm: f64,
    /// Expected particle area per unit surface area.
    pub intensity: f64,
}

impl SizeClass {
    /// Mean particle area for diameters log-uniform over the class (the
    /// shapes below keep the area of a circle of that diameter).
    fn mean_area(&self) -> f64 {
        let (a, b) = (self.min_mm, self.max_mm);
        let mean_d2 = if b / a < 1.0001 { a * a } else { (b * b - a * a) / (2.0 * (b / a).ln()) };
        std::f64::consts::FRAC_PI_4 * mean_d2
    }
}

/// What a particle is, which decides how it is shaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Material {
    Stone,
    Void,
}

/// One particle: a centre, a bounding radius and its outline in `outlines`.
#[derive(Debug, Clone, Copy)]
struct Particle {
    x: f64,
    y: f64,
    bound: f32,
    tone: f32,
    /// Seed of the particle's own grain.
    grain_seed: u32,
    material: Material,
    /// Outline as half-planes (angular) or an ellipse (rounded) in `outlines`.
    outline_start: u32,
    outline_len: u8,
}

/// Angular stones are convex polygons given by half-planes `n · p ≤ c` (unit n,
/// relative to the centre); rounded ones are ellipses stored as
/// `[cos, sin, a]`, `[b, 0, 0]` (outline_len 0 marks the ellipse).
type Outline = [f32; 3];

/// A prepared particulate surface over one area.
pub struct AggregateSurface {
    particles: Vec<Particle>,
    outlines: Vec<Outline>,
    grid: Grid,
    matrix_tone: f64,
    mottle: Fbm,
    sand: Fbm,
    grain_amplitude: f64,
    /// Light direction scaled by the relief strength.
    relief: (f64, f64),
}

impl AggregateSurface {
    pub fn new(recipe: Recipe, seed: u64, area: Rect, finest_mm_per_px: f64) -> AggregateSurface {
        let smallest_drawn = 1.5 * finest_mm_per_px;
        let mut particles = Vec::new();
        let mut outlines = Vec::new();
        let mut folded_intensity = 0.0;
        for (index, class) in recipe.size_classes().iter().enumerate() {
            if class.max_mm < smallest_drawn {
                folded_intensity += class.intensity;
                continue;
            }
            let class_seed = derive(seed, 0x5700 + index as u64);
            scatter(class, class_seed, area, Material::Stone, &recipe, &mut particles, &mut outlines);
        }
        let (void_intensity, (void_min, void_max), _) = recipe.voids;
        let voids = SizeClass {
            min_mm: void_min.max(smallest_drawn.min(void_max)),
            max_mm: void_max,
            intensity: void_intensity,
        };
        if voids.max_mm >= smallest_drawn {
            scatter(&voids, derive(seed, 0x7010), area, Material::Void, &recipe, &mut particles, &mut outlines);
        }
        let circles: Vec<(f64, f64, f64)> = particles.iter().map(|p| (p.x, p.y, p.bound as f64)).collect();
        let cell_mm = (recipe.min_size_mm.max(smallest_drawn) * 2.0).max(area.width().max(area.height()) / 4096.0);
        let grid = Grid::build(area, cell_mm, &circles);
        // Sub-pixel stones still cover their share of the area: blend their mean
        // tone into the matrix rather than dropping them.
        let folded_cover = 1.0 - (-folded_intensity).exp();
        let matrix_tone = recipe.matrix_tone + folded_cover * 0.7 * (recipe.stone_tone.0 - recipe.matrix_tone);
        AggregateSurface {
            particles,
            outlines,
            grid,
            matrix_tone,
            mottle: Fbm {
                seed: derive(seed, 0x3077),
                wavelength_mm: recipe.mottle.1,
                octaves: 3,
                gain: 0.5,
                amplitude: recipe.mottle.0,
            },
            sand: Fbm {
                seed: derive(seed, 0x5A4D),
                wavelength_mm: recipe.sand.1,
                octaves: 3,
                gain: 0.7,
                amplitude: recipe.sand.0,
            },
            grain_amplitude: recipe.stone_grain,
            relief: {
                let (s, c) = recipe.light_deg.to_radians().sin_cos();
                (recipe.relief * c, recipe.relief * s)
            },
        }
    }

    /// Number of particles drawn individually (for tests and diagnostics).
    pub fn particle_count(&self) -> usize {
        self.particles.len()
    }

    /// Signed distance (mm, negative inside) from the particle's outline to a
    /// point at offset `(dx, dy)` from its centre.
    #[inline]
    fn signed_distance(&self, p: &Particle, dx: f64, dy: f64) -> f64 {
        let start = p.outline_start as usize;
        if p.outline_len == 0 {
            let [c, s, a] = self.outlines[start];
            let b = self.outlines[start + 1][0];
            let (c, s, a, b) = (c as f64, s as f64, a as f64, b as f64);
            ellipse_distance(dx * c + dy * s, -dx * s + dy * c, a, b)
        } else {
            let planes = &self.outlines[start..start + p.outline_len as usize];
            planes.iter().map(|[nx, ny, c]| *nx as f64 * dx + *ny as f64 * dy - *c as f64).fold(f64::MIN, f64::max)
        }
    }

    #[inline]
    fn particle_tone(&self, p: &Particle, x: f64, y: f64, distance: f64, mm_per_px: f64) -> f64 {
        match p.material {
            Material::Stone => {
                // A dome lit from one side: brighter where its surface faces the light.
                let r = p.bound as f64;
                let shade = 1.0 + (self.relief.0 * (x - p.x) + self.relief.1 * (y - p.y)) / r;
                let grain = Fbm {
                    seed: p.grain_seed as u64,
                    wavelength_mm: 1.2,
                    octaves: 2,
                    gain: 0.6,
                    amplitude: self.grain_amplitude,
                };
                p.tone as f64 * shade + grain.at(x, y, mm_per_px)
            }
            // A pore is shadowed deepest at its centre and lighter at its lip.
            Material::Void => {
                let depth = (-distance / p.bound as f64).clamp(0.0, 1.0);
                p.tone as f64 * (1.8 - 0.8 * depth)
            }
        }
    }

    #[inline]
    fn matrix(&self, x: f64, y: f64, mm_per_px: f64) -> f64 {
        self.matrix_tone + self.mottle.at(x, y, mm_per_px) + self.sand.at(x, y, mm_per_px)
    }
}

impl Surface for AggregateSurface {
    fn tone(&self, x: f64, y: f64, mm_per_px: f64) -> f32 {
        // Front-to-back "over" compositing of the particles covering the pixel,
        // with each one's coverage from its signed distance.
        let mut colour = 0.0;
        let mut alpha = 0.0;
        for &index in self.grid.candidates(x, y) {
            let p = &self.particles[index as usize];
            let (dx, dy) = (x - p.x, y - p.y);
            let reach = p.bound as f64 + mm_per_px;
            if dx * dx + dy * dy > reach * reach {
                continue;
            }
            let distance = self.signed_distance(p, dx, dy);
            let cover = (0.5 - distance / mm_per_px).clamp(0.0, 1.0);
            if cover <= 0.0 {
                continue;
            }
            colour += (1.0 - alpha) * cover * self.particle_tone(p, x, y, distance, mm_per_px);
            alpha += (1.0 - alpha) * cover;
            if alpha > 0.999 {
                return colour.clamp(0.0, 1.0) as f32;
            }
        }
        (colour + (1.0 - alpha) * self.matrix(x, y, mm_per_px)).clamp(0.0, 1.0) as f32
    }
}

/// Signed distance to an axis-aligned ellipse with semi-axes `a`, `b`
/// (first-order approximation f / |∇f|, exact on the outline, good near it).
#[inline]
fn ellipse_distance(u: f64, v: f64, a: f64, b: f64) -> f64 {
    let k0 = ((u / a).powi(2) + (v / b).powi(2)).sqrt();
    let k1 = ((u / (a * a)).powi(2) + (v / (b * b)).powi(2)).sqrt();
    if k1 < 1e-12 { -a.min(b) } else { k0 * (k0 - 1.0) / k1 }
}

/// Scatters one size class over `area` as a Poisson process on a lattice of
/// generation cells, each seeded from its lattice coordinates.
fn scatter(
    class: &SizeClass,
    seed: u64,
    area: Rect,
    material: Material,
    recipe: &Recipe,
    particles: &mut Vec<Particle>,
    outlines: &mut Vec<Outline>,
) {
    let cell = 4.0 * class.max_mm;
    let expected_per_cell = class.intensity * cell * cell / class.mean_area();
    let reach = area.grown(class.max_mm);
    let (gx0, gx1) = ((reach.min_x / cell).floor() as i64, (reach.max_x / cell).floor() as i64);
    let (gy0, gy1) = ((reach.min_y / cell).floor() as i64, (reach.max_y / cell).floor() as i64);
    for gy in gy0..=gy1 {
        for gx in gx0..=gx1 {
            let mut rng = CellRng::new(hash2(seed, gx, gy));
            for _ in 0..rng.poisson(expected_per_cell) {
                let x = (gx as f64 + rng.unit()) * cell;
                let y = (gy as f64 + rng.unit()) * cell;
                let diameter = rng.log_range(class.min_mm, class.max_mm);
                let particle = make_particle(x, y, diameter, material, recipe, &mut rng, outlines);
                let r = particle.bound as f64;
                if x + r >= area.min_x && x - r <= area.max_x && y + r >= area.min_y && y - r <= area.max_y {
                    particles.push(particle);
                } else {
                    outlines.truncate(particle.outline_start as usize);
                }
            }
        }
    }
}

fn make_particle(
    x: f64,
    y: f64,
    diameter: f64,
    material: Material,
    recipe: &Recipe,
    rng: &mut CellRng,
    outlines: &mut Vec<Outline>,
) -> Particle {
    let outline_start = outlines.len() as u32;
    let rounded = material == Material::Void || rng.unit() < recipe.rounded_share;
    let aspect = if material == Material::Void { rng.range(0.8, 1.0) } else { rng.range(0.55, 1.0) };
    let angle = rng.range(0.0, std::f64::consts::PI);
    let (bound, outline_len) = if rounded {
        push_ellipse(diameter, aspect, angle, outlines)
    } else {
        push_polygon(diameter, aspect, angle, rng, outlines)
    };
    let tone = match material {
        Material::Stone => recipe.stone_tone.0 + recipe.stone_tone.1 * rng.normal(),
        Material::Void => recipe.voids.2,
    };
    Particle {
        x,
        y,
        bound: bound as f32,
        tone: tone.clamp(0.02, 0.98) as f32,
        grain_seed: rng.next_u64() as u32,
        material,
        outline_start,
        outline_len,
    }
}

/// An ellipse with the area of a circle of `diameter`; returns its bounding
/// radius and the outline length marker (0).
fn push_ellipse(diameter: f64, aspect: f64, angle: f64, outlines: &mut Vec<Outline>) -> (f64, u8) {
    let a = diameter / 2.0 / aspect.sqrt();
    let b = diameter / 2.0 * aspect.sqrt();
    outlines.push([angle.cos() as f32, angle.sin() as f32, a as f32]);
    outlines.push([b as f32, 0.0, 0.0]);
    (a, 0)
}

/// A convex polygon of 5–9 sides: half-planes with evenly spread, jittered
/// normals at jittered distances, stretched by `aspect` and turned by `angle`.
fn push_polygon(diameter: f64, aspect: f64, angle: f64, rng: &mut CellRng, outlines: &mut Vec<Outline>) -> (f64, u8) {
    let sides = 5 + (rng.unit() * 5.0) as usize;
    let spacing = std::f64::consts::TAU / sides as f64;
    let start = rng.range(0.0, spacing);
    let radius = diameter / 2.0;
    let (sx, sy) = (1.0 / aspect.sqrt(), aspect.sqrt());
    let (sa, ca) = angle.sin_cos();
    let mut planes = Vec::with_capacity(sides);
    for i in 0..sides {
        let theta = start + spacing * (i as f64 + rng.range(-0.3, 0.3));
        let c = radius * rng.range(0.8, 1.05);
        // Stretch: the half-plane n·q ≤ c in the unstretched frame becomes
        // (nx/sx, ny/sy)·p ≤ c; then rotate the normal by `angle`.
        let (nx, ny) = (theta.cos() / sx, theta.sin() / sy);
        let norm = nx.hypot(ny);
        let (nx, ny, c) = (nx / norm, ny / norm, c / norm);
        planes.push([nx * ca - ny * sa, nx * sa + ny * ca, c]);
    }
    let bound = polygon_bound(&planes).min(2.5 * radius * sx);
    outlines.extend(planes.iter().map(|p| p.map(|v| v as f32)));
    (bound, sides as u8)
}

/// An upper bound of the distance from the centre to the polygon: the farthest
/// intersection of consecutive half-plane boundaries.
fn polygon_bound(planes: &[[f64; 3]]) -> f64 {
    let n = planes.len();
    (0..n)
        .map(|i| {
            let [a1, b1, c1] = planes[i];
            let [a2, b2, c2] = planes[(i + 1) % n];
            let det = a1 * b2 - a2 * b1;
            if det.abs() < 1e-9 {
                return f64::INFINITY;
            }
            let x = (c1 * b2 - c2 * b1) / det;
            let y = (a1 * c2 - a2 * c1) / det;
            x.hypot(y)
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(side: f64) -> Rect {
        Rect { min_x: 0.0, min_y: 0.0, max_x: side, max_y: side }
    }

    #[test]
    fn grading_shares_sum_to_the_intensity() {
        let r = Recipe::concrete(3);
        let classes = r.size_classes();
        let total: f64 = classes.iter().map(|c| c.intensity).sum();
        assert!((total - r.stone_intensity).abs() < 1e-9);
        assert!(classes[0].max_mm == r.max_size_mm && classes.last().unwrap().min_mm == r.min_size_mm);
        // Fuller: coarser classes hold more of the area than finer ones.
        assert!(classes[0].intensity > classes.last().unwrap().intensity);
    }

    #[test]
    fn polygons_contain_their_centre_and_stay_in_bound() {
        let mut rng = CellRng::new(9);
        for _ in 0..200 {
            let mut outlines = Vec::new();
            let (bound, n) = push_polygon(10.0, 0.6, 1.0, &mut rng, &mut outlines);
            let max_c = outlines.iter().map(|o| o[2]).fold(0.0f32, f32::max);
            assert!(n >= 5 && max_c > 0.0);
            // Points on a circle of the bound radius are outside or on the outline.
            for k in 0..64 {
                let t = k as f64 / 64.0 * std::f64::consts::TAU;
                let (x, y) = (bound * 1.0001 * t.cos(), bound * 1.0001 * t.sin());
                let d =
                    outlines.iter().map(|o| o[0] as f64 * x + o[1] as f64 * y - o[2] as f64).fold(f64::MIN, f64::max);
                assert!(d >= -1e-3, "inside beyond bound: {d}");
            }
        }
    }

    #[test]
    fn ellipse_distance_is_zero_on_the_outline() {
        assert!(ellipse_distance(3.0, 0.0, 3.0, 1.0).abs() < 1e-12);
        assert!(ellipse_distance(0.0, 1.0, 3.0, 1.0).abs() < 1e-12);
        assert!((ellipse_distance(0.0, 1.5, 3.0, 1.0) - 0.5).abs() < 1e-9);
        assert!(ellipse_distance(0.0, 0.0, 3.0, 1.0) < 0.0);
    }

    #[test]
    fn the_same_seed_puts_the_same_stones_in_overlapping_areas() {
        let r = Recipe::concrete(5);
        let a = AggregateSurface::new(r.clone(), 5, area(300.0), 0.2);
        let b = AggregateSurface::new(r, 5, Rect { min_x: 100.0, min_y: 100.0, max_x: 500.0, max_y: 400.0 }, 0.2);
        for i in 0..50 {
            let (x, y) = (150.0 + i as f64 * 2.9, 180.0 + i as f64 * 1.7);
            assert_eq!(a.tone(x, y, 0.2), b.tone(x, y, 0.2));
        }
    }

    #[test]
    fn coarse_footprints_fold_fine_stones_into_the_matrix() {
        let r = Recipe::concrete(5);
        let fine = AggregateSurface::new(r.clone(), 5, area(200.0), 0.1);
        let coarse = AggregateSurface::new(r, 5, area(200.0), 2.0);
        assert!(
            coarse.particle_count() < fine.particle_count() / 2,
            "{} vs {}",
            coarse.particle_count(),
            fine.particle_count()
        );
    }

    #[test]
    fn asphalt_is_darker_than_concrete() {
        let mean = |s: &AggregateSurface| {
            (0..400).map(|i| s.tone((i % 20) as f64 * 9.7, (i / 20) as f64 * 9.3, 0.25) as f64).sum::<f64>() / 400.0
        };
        let c = AggregateSurface::new(Recipe::concrete(1), 1, area(200.0), 0.25);
        let a = AggregateSurface::new(Recipe::asphalt(1), 1, area(200.0), 0.25);
        assert!(mean(&a) < mean(&c), "asphalt {} concrete {}", mean(&a), mean(&c));
    }
}

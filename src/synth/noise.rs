//! Stateless randomness for per-pixel and per-feature work.
//!
//! Rendering runs over rows in parallel, so anything random inside it must not
//! depend on the order in which pixels are visited. Everything here is a pure
//! function of a seed and integer coordinates (a SplitMix64-style integer hash),
//! so the same seed gives the same image whatever the thread count.
//!
//! Value noise is evaluated in world millimetres, and [`Fbm`] drops the octaves
//! whose wavelength is too short for the pixel footprint (a level-of-detail
//! low-pass), so fine texture never aliases into spurious patterns.

/// Mixes a 64-bit value into a well-distributed 64-bit hash (the SplitMix64
/// finaliser, Steele, Lea and Flood 2014).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and two signed lattice coordinates (one finaliser round over
/// the coordinates spread by two odd multipliers; cheap enough for every
/// lattice corner of every noise octave of every pixel).
#[inline]
pub fn hash2(seed: u64, x: i64, y: i64) -> u64 {
    mix64(seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
}

/// Derives an independent seed for a named purpose, so that streams used for
/// different things never overlap.
pub fn derive(seed: u64, purpose: u64) -> u64 {
    mix64(seed ^ mix64(purpose.wrapping_add(0x632B_E59B_D9B4_E019)))
}

/// The top 53 bits of a hash as a float in `[0, 1)`.
#[inline]
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Two independent standard normal deviates from one hash (Box–Muller).
#[inline]
pub fn normal_pair(h: u64) -> (f64, f64) {
    let u1 = ((h >> 32) as f64 + 0.5) / 4_294_967_296.0;
    let u2 = ((h & 0xFFFF_FFFF) as f64) / 4_294_967_296.0;
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

/// A small sequential generator over [`mix64`], for generating the features of
/// one lattice cell where a full ChaCha stream would be needlessly heavy.
#[derive(Debug, Clone)]
pub struct CellRng(u64);

impl CellRng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Log-uniform in `[lo, hi)`: every ratio equally likely, as sizes are.
    pub fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }

    pub fn normal(&mut self) -> f64 {
        normal_pair(self.next_u64()).0
    }

    /// A Poisson-distributed count with mean `lambda` (Knuth's product method
    /// for small means, a rounded normal approximation for large ones).
    pub fn poisson(&mut self, lambda: f64) -> usize {
        if lambda <= 0.0 {
            return 0;
        }
        if lambda > 30.0 {
            return (lambda + lambda.sqrt() * self.normal()).round().max(0.0) as usize;
        }
        let limit = (-lambda).exp();
        let mut product = self.unit();
        let mut count = 0;
        while product > limit {
            product *= self.unit();
            count += 1;
        }
        count
    }
}

/// Quintic fade (C2-continuous), so noise gradients have no lattice creases.
#[inline]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lattice_value(seed: u64, x: i64, y: i64) -> f64 {
    unit(hash2(seed, x, y)) * 2.0 - 1.0
}

/// Value noise in `[-1, 1]` with unit lattice spacing.
pub fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i64, fy as i64);
    let (tx, ty) = (fade(x - fx), fade(y - fy));
    let a = lattice_value(seed, ix, iy);
    let b = lattice_value(seed, ix + 1, iy);
    let c = lattice_value(seed, ix, iy + 1);
    let d = lattice_value(seed, ix + 1, iy + 1);
    let top = a + (b - a) * tx;
    let bottom = c + (d - c) * tx;
    top + (bottom - top) * ty
}

/// How much of an octave of the given wavelength survives at a pixel footprint:
/// full above three pixels per wavelength, none below 1.5 (Nyquist is two).
#[inline]
pub fn octave_weight(wavelength_mm: f64, mm_per_px: f64) -> f64 {
    let r = wavelength_mm / mm_per_px;
    ((r - 1.5) / 1.5).clamp(0.0, 1.0)
}

/// Fractal sum of value-noise octaves in world millimetres, band-limited to what
/// the pixel footprint can show.
#[derive(Debug, Clone, Copy)]
pub struct Fbm {
    pub seed: u64,
    /// Wavelength of the coarsest octave, mm.
    pub wavelength_mm: f64,
    pub octaves: u32,
    /// Amplitude ratio between successive octaves (each half the wavelength).
    pub gain: f64,
    /// Amplitude of the coarsest octave.
    pub amplitude: f64,
}

impl Fbm {
    /// The noise at world point `(x, y)` mm for a pixel footprint `mm_per_px`.
    pub fn at(&self, x: f64, y: f64, mm_per_px: f64) -> f64 {
        let mut sum = 0.0;
        let mut wavelength = self.wavelength_mm;
        let mut amplitude = self.amplitude;
        for octave in 0..self.octaves {
            let w = octave_weight(wavelength, mm_per_px);
            if w <= 0.0 {
                break;
            }
            let f = 1.0 / wavelength;
            let seed = self.seed.wrapping_add((octave as u64).wrapping_mul(0x5851_F42D_4C95_7F2D));
            sum += w * amplitude * value_noise(seed, x * f, y * f);
            wavelength *= 0.5;
            amplitude *= self.gain;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_are_stable_and_spread() {
        assert_eq!(hash2(1, 2, 3), hash2(1, 2, 3));
        assert_ne!(hash2(1, 2, 3), hash2(1, 3, 2));
        let mean: f64 = (0..10_000).map(|i| unit(hash2(7, i, -i))).sum::<f64>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02);
    }

    #[test]
    fn normal_pairs_have_unit_variance() {
        let n = 20_000;
        let var: f64 = (0..n).map(|i| normal_pair(mix64(i)).0.powi(2)).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }

    #[test]
    fn poisson_mean_matches() {
        let mut rng = CellRng::new(3);
        for lambda in [0.5, 4.0, 50.0] {
            let n = 4000;
            let mean = (0..n).map(|_| rng.poisson(lambda)).sum::<usize>() as f64 / n as f64;
            assert!((mean - lambda).abs() < 0.1 * lambda + 0.05, "{lambda}: {mean}");
        }
    }

    #[test]
    fn value_noise_is_continuous_and_bounded() {
        for i in 0..1000 {
            let x = i as f64 * 0.0137 - 3.0;
            let v = value_noise(5, x, 0.3 * x);
            assert!((-1.0..=1.0).contains(&v));
            let w = value_noise(5, x + 1e-6, 0.3 * x);
            assert!((v - w).abs() < 1e-4);
        }
    }

    #[test]
    fn fine_octaves_vanish_at_coarse_footprints() {
        let fbm = Fbm { seed: 1, wavelength_mm: 1.0, octaves: 4, gain: 0.5, amplitude: 1.0 };
        assert_eq!(fbm.at(0.3, 0.7, 10.0), 0.0);
        assert_ne!(fbm.at(0.3, 0.7, 0.01), 0.0);
    }
}

//! Procedural surfaces built from physical sizes in millimetres, so that the
//! scale cue in a rendered photo is real: an aggregate of 16 mm covers twice
//! the pixels at twice the px/mm.
//!
//! A surface is a function from a world point (mm) and the pixel footprint
//! there (mm per pixel) to a tone in `[0, 1]`. The footprint lets each surface
//! filter itself: particle edges are antialiased analytically from their
//! signed distance (a one-pixel box filter), and noise octaves finer than the
//! pixel are left out rather than aliased.
//!
//! Families:
//! - [`aggregate`]: concrete (a Fuller-graded aggregate in cement paste with
//!   sand and air voids) and asphalt (dense-graded angular stone in dark binder);
//! - [`masonry`]: brick or block walls in stretcher bond with mortar joints;
//! - [`photo`]: real photographs of surfaces at a nominal resolution, tiled
//!   by mirrored repeats (not procedural: built from loaded files).
//!
//! A surface's look (grading, palette, unit sizes) is drawn from its seed, so
//! every photo of one scene shows the same piece of wall.

pub mod aggregate;
pub mod grid;
pub mod masonry;
pub mod photo;

pub use grid::Rect;

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The surface families the generator knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureKind {
    Concrete,
    Asphalt,
    Masonry,
    /// A real photograph of a surface (see [`photo`]).
    Photo,
}

impl TextureKind {
    /// The procedural families: every family `--texture` can name. Photos are
    /// not among them, since they come from files, not from a seed.
    pub const ALL: [TextureKind; 3] = [TextureKind::Concrete, TextureKind::Asphalt, TextureKind::Masonry];

    pub fn name(self) -> &'static str {
        match self {
            TextureKind::Concrete => "concrete",
            TextureKind::Asphalt => "asphalt",
            TextureKind::Masonry => "masonry",
            TextureKind::Photo => "photo",
        }
    }
}

impl fmt::Display for TextureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TextureKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TextureKind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown texture `{s}` (expected concrete, asphalt or masonry)"))
    }
}

/// A surface that can be sampled anywhere in its prepared area.
pub trait Surface: Sync {
    /// Tone in `[0, 1]` of the surface around world point `(x, y)` mm, filtered
    /// for a pixel footprint of `mm_per_px`.
    fn tone(&self, x: f64, y: f64, mm_per_px: f64) -> f32;
}

/// Builds the surface of `kind` laid out from `seed`, its mix drawn from
/// `mix_seed` (or from `seed` when there is none), with its features prepared
/// over `area` (world mm) at detail down to `finest_mm_per_px`, the smallest
/// pixel footprint that will sample it. `None` for [`TextureKind::Photo`],
/// which is no function of a seed: see [`photo::PhotoLibrary::surface`].
pub fn build(
    kind: TextureKind,
    seed: u64,
    mix_seed: Option<u64>,
    area: Rect,
    finest_mm_per_px: f64,
) -> Option<Box<dyn Surface>> {
    let mix = mix_seed.unwrap_or(seed);
    Some(match kind {
        TextureKind::Concrete => {
            Box::new(aggregate::AggregateSurface::new(aggregate::Recipe::concrete(mix), seed, area, finest_mm_per_px))
        }
        TextureKind::Asphalt => {
            Box::new(aggregate::AggregateSurface::new(aggregate::Recipe::asphalt(mix), seed, area, finest_mm_per_px))
        }
        TextureKind::Masonry => Box::new(masonry::MasonrySurface::new(masonry::Recipe::random(mix), seed)),
        TextureKind::Photo => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse_and_print() {
        for k in TextureKind::ALL {
            assert_eq!(k.name().parse::<TextureKind>().unwrap(), k);
        }
        assert!("granite".parse::<TextureKind>().is_err());
        assert!("photo".parse::<TextureKind>().is_err(), "photos come from files, not from --texture");
        assert_eq!(serde_json::to_string(&TextureKind::Asphalt).unwrap(), "\"asphalt\"");
    }
}

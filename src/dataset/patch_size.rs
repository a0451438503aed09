//! The dataset's patch size in source pixels: fixed, or by the thesis's rule.
//!
//! The rule (thesis, chapter 6, on the patch-size experiment): larger
//! patches are more accurate, but the size is fixed for all photos and must
//! not overlap the marker, so "users should determine a reasonably large
//! patch size that can be extracted from the image captured at the closest
//! distance without overlapping with the marker" (850 px for their 18–20 MP
//! photos). The closest photos show the largest marker and leave the least
//! room, so the size that fits every photo is decided by them.
//!
//! Made exact here: each photo's room is the largest square that fits beside
//! its grown marker at every rotation (patches are drawn at any angle, and a
//! size that fitted only upright would bias the angles of the closest
//! photos); the size is the smallest room over all photos, times a headroom
//! factor (at exactly the largest size only one centre would fit, and the
//! sampler needs an area to draw from), divided by the largest zoom factor
//! (a zoomed training patch is that much larger).

use super::DatasetError;
use crate::geometry::Point;
use crate::patches::largest_free_square;
use serde::{Deserialize, Serialize};

/// How the patch side in source pixels is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum PatchSizeRule {
    /// This many source pixels.
    Fixed { px: f64 },
    /// The thesis's rule (see the module doc): `headroom` × the room in the
    /// tightest photo, ÷ the largest zoom, at most `max_px` when given.
    LargestBesideMarker { headroom: f64, max_px: Option<f64> },
}

impl Default for PatchSizeRule {
    fn default() -> Self {
        PatchSizeRule::LargestBesideMarker { headroom: 0.8, max_px: None }
    }
}

/// Patches smaller than this are refused: they hold too little texture to
/// tell a scale by (the thesis's 100 px patches already did much worse).
pub const MIN_PATCH_PX: f64 = 16.0;

/// The chosen size and a sentence saying how it was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchSizeChoice {
    pub size_px: f64,
    pub note: String,
}

/// A photo as the rule sees it: its size and what patches must avoid (its
/// grown marker).
pub struct PhotoRoom<'a> {
    pub path: &'a str,
    pub width: u32,
    pub height: u32,
    pub px_per_mm: f64,
    pub exclusions: &'a [Vec<Point>],
}

impl PatchSizeRule {
    /// Checks the rule's own numbers.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            PatchSizeRule::Fixed { px } if !(px.is_finite() && px >= MIN_PATCH_PX) => {
                Err(format!("a fixed patch size must be at least {MIN_PATCH_PX} px, not {px}"))
            }
            PatchSizeRule::LargestBesideMarker { headroom, .. } if !(headroom > 0.0 && headroom <= 1.0) => {
                Err(format!("the patch-size headroom must be in (0, 1], not {headroom}"))
            }
            PatchSizeRule::LargestBesideMarker { max_px: Some(m), .. } if !(m.is_finite() && m >= MIN_PATCH_PX) => {
                Err(format!("the largest patch size must be at least {MIN_PATCH_PX} px, not {m}"))
            }
            _ => Ok(()),
        }
    }

    /// The patch side for these photos, whose patches may be zoomed up to
    /// `max_zoom` times.
    pub fn choose(&self, photos: &[PhotoRoom], max_zoom: f64) -> Result<PatchSizeChoice, DatasetError> {
        match *self {
            PatchSizeRule::Fixed { px } => Ok(PatchSizeChoice { size_px: px, note: format!("{px:.0} px, fixed") }),
            PatchSizeRule::LargestBesideMarker { headroom, max_px } => {
                largest_beside_marker(photos, headroom, max_px, max_zoom)
            }
        }
    }
}

fn largest_beside_marker(
    photos: &[PhotoRoom],
    headroom: f64,
    max_px: Option<f64>,
    max_zoom: f64,
) -> Result<PatchSizeChoice, DatasetError> {
    let tightest = photos
        .iter()
        .map(|p| (largest_free_square(p.width, p.height, p.exclusions), p))
        .min_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.path.cmp(b.1.path)))
        .ok_or_else(|| DatasetError::Config("no photos to choose a patch size for".into()))?;
    let (room, photo) = tightest;
    let by_rule = (room * headroom / max_zoom).floor();
    let size_px = max_px.map_or(by_rule, |m| by_rule.min(m.floor()));
    if size_px < MIN_PATCH_PX {
        return Err(DatasetError::NoRoom {
            photo: photo.path.to_string(),
            reason: format!(
                "the largest square beside its marker is {room:.0} px, which leaves patches of {size_px:.0} px \
                 (at least {MIN_PATCH_PX} needed): lower the marker margin, or leave the photo out"
            ),
        });
    }
    let zoom = if max_zoom > 1.0 { format!(" ÷ {max_zoom:.2} (the largest zoom)") } else { String::new() };
    let cap = if size_px < by_rule { format!(", capped at {size_px:.0} px") } else { String::new() };
    Ok(PatchSizeChoice {
        size_px,
        note: format!(
            "{size_px:.0} px: {headroom:.2} × {room:.0} px (the largest square that fits beside the marker at any angle \
             in {}, the tightest of {} photos, {:.3} px/mm){zoom}{cap}",
            photo.path,
            photos.len(),
            photo.px_per_mm
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patches::grow_outward;

    fn square(x: f64, y: f64, s: f64) -> Vec<Point> {
        vec![Point::new(x, y), Point::new(x + s, y), Point::new(x + s, y + s), Point::new(x, y + s)]
    }

    #[test]
    fn the_closest_photo_with_the_biggest_marker_decides() {
        // Same 1600 × 1000 photos; the marker near the left edge, bigger when closer.
        let far = [grow_outward(&square(50.0, 450.0, 100.0), 0.0)];
        let close = [grow_outward(&square(50.0, 100.0, 800.0), 0.0)];
        let photos = [
            PhotoRoom { path: "s/far.jpg", width: 1600, height: 1000, px_per_mm: 1.0, exclusions: &far },
            PhotoRoom { path: "s/close.jpg", width: 1600, height: 1000, px_per_mm: 8.0, exclusions: &close },
        ];
        let rule = PatchSizeRule::LargestBesideMarker { headroom: 1.0, max_px: None };
        let got = rule.choose(&photos, 1.0).unwrap();
        // Beside the close marker: a free strip 1600 − 850 = 750 px wide, 1000 high.
        let want = (750.0 / std::f64::consts::SQRT_2).floor();
        assert!((got.size_px - want).abs() <= 1.0, "{got:?}");
        assert!(got.note.contains("s/close.jpg"), "{}", got.note);
        let zoomed = PatchSizeRule::LargestBesideMarker { headroom: 0.8, max_px: None }.choose(&photos, 1.25).unwrap();
        assert!((zoomed.size_px - (got.size_px * 0.8 / 1.25).floor()).abs() <= 1.0, "{zoomed:?}");
        let capped =
            PatchSizeRule::LargestBesideMarker { headroom: 1.0, max_px: Some(300.0) }.choose(&photos, 1.0).unwrap();
        assert_eq!(capped.size_px, 300.0);
    }

    #[test]
    fn a_photo_filled_by_its_marker_is_named() {
        let full = [square(-10.0, -10.0, 700.0)];
        let photos = [PhotoRoom { path: "s/macro.jpg", width: 640, height: 480, px_per_mm: 20.0, exclusions: &full }];
        let err = PatchSizeRule::default().choose(&photos, 1.0).unwrap_err();
        assert!(err.to_string().starts_with("s/macro.jpg leaves no room"), "{err}");
    }

    #[test]
    fn bad_rules_are_refused() {
        assert!(PatchSizeRule::Fixed { px: 4.0 }.validate().is_err());
        assert!(PatchSizeRule::LargestBesideMarker { headroom: 1.5, max_px: None }.validate().is_err());
        assert!(PatchSizeRule::default().validate().is_ok());
    }
}

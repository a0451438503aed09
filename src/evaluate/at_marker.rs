//! The marker's own scale, read from the texture around it: each test
//! photo's estimate checked at the one place whose scale is known exactly,
//! once with the photo's one figure (the median of its patches) and once
//! with the scale field fitted to them ([`ScaleField`]), which follows a
//! tilted surface across the photo. It is the error an inspector meets who
//! measures a defect where the marker would have been.

use super::stats::{ErrorStats, percent_error};
use crate::geometry::Point;
use crate::measure::ScaleField;
use serde::Serialize;

/// One test photo: its marker and its patches' predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerPhoto {
    pub photo: String,
    pub width: u32,
    pub height: u32,
    pub marker_centre: Point,
    /// The marker's scale: the truth at its centre.
    pub marker_px_per_mm: f64,
    /// Each patch's centre and predicted px/mm.
    pub patches: Vec<(Point, f64)>,
}

/// The two ways of reading the marker's scale from the texture, compared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtMarkerReport {
    /// The photo's median everywhere.
    pub median: ErrorStats,
    /// The fitted field at the marker's centre.
    pub field: ErrorStats,
    /// Photos whose field kept a tilt.
    pub tilted: usize,
}

impl AtMarkerReport {
    /// `None` without photos.
    pub fn new(photos: &[MarkerPhoto]) -> Option<AtMarkerReport> {
        let mut median = Vec::new();
        let mut field = Vec::new();
        let mut tilted = 0;
        for photo in photos {
            let f = ScaleField::fit(&photo.patches, photo.width, photo.height)?;
            let mut scales: Vec<f64> = photo.patches.iter().map(|&(_, s)| s).collect();
            scales.sort_by(f64::total_cmp);
            median.push(percent_error(crate::stats::quantile(&scales, 0.5)?, photo.marker_px_per_mm));
            field.push(percent_error(f.px_per_mm_at(photo.marker_centre), photo.marker_px_per_mm));
            tilted += usize::from(f.is_tilted());
        }
        Some(AtMarkerReport {
            median: ErrorStats::from_signed_errors(&median)?,
            field: ErrorStats::from_signed_errors(&field)?,
            tilted,
        })
    }

    pub fn to_markdown(&self) -> String {
        let row = |name: &str, s: &ErrorStats| {
            format!(
                "| {name} | {} | {:.1} % ± {:.1} % | {:.1} % | {:.1} % | {:.1} % | {:+.1} % |\n",
                s.count,
                s.mean_abs_pct,
                s.sd_abs_pct,
                s.median_abs_pct,
                100.0 * s.share_within_10_pct,
                100.0 * s.share_within_20_pct,
                s.mean_signed_pct
            )
        };
        format!(
            "## The marker's scale, read from the texture around it\n\n\
             Each photo's estimate at its marker's centre against the marker's own scale. The field follows a \
             tilted surface across the photo (kept in {} of {} photos, where the tilt stands {} standard errors out \
             of the patches' scatter; flat at the median elsewhere).\n\n\
             |  | n | abs. error, mean ± sd | median | within 10 % | within 20 % | bias |\n\
             |:--|--:|--:|--:|--:|--:|--:|\n{}{}",
            self.tilted,
            self.median.count,
            crate::measure::field::TILT_SIGMAS,
            row("the photo's median", &self.median),
            row("the scale field at the marker", &self.field),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn photo(name: &str, scale: impl Fn(Point) -> f64, marker: Point) -> MarkerPhoto {
        let patches = (0..60)
            .map(|i| {
                let p = Point::new(150.0 + (i % 10) as f64 * 190.0, 150.0 + (i / 10) as f64 * 240.0);
                (p, scale(p))
            })
            .collect();
        MarkerPhoto {
            photo: name.into(),
            width: 2000,
            height: 1500,
            marker_centre: marker,
            marker_px_per_mm: scale(marker),
            patches,
        }
    }

    #[test]
    fn the_field_reads_a_tilted_photos_marker_where_the_median_cannot() {
        let tilted = |p: Point| 4.0 * (1.0 + 0.4 * (p.x - 1000.0) / 2000.0).powf(1.5);
        let photos =
            [photo("a.jpg", tilted, Point::new(1800.0, 300.0)), photo("b.jpg", |_| 3.0, Point::new(200.0, 200.0))];
        let report = AtMarkerReport::new(&photos).unwrap();
        assert_eq!((report.median.count, report.tilted), (2, 1));
        assert!(report.field.mean_abs_pct < 1e-6, "{report:?}");
        assert!(report.median.mean_abs_pct > 9.0, "{report:?}");
        let md = report.to_markdown();
        assert!(md.contains("kept in 1 of 2 photos") && md.contains("| the scale field at the marker | 2 |"), "{md}");
    }
}

//! The report's figures, as PNG files: the Actual-to-Predicted scatter of
//! the thesis's Figures 6.2–6.3, the loss curves of its Figure 6.1, and box
//! plots of the error.
//!
//! Text is drawn with a subset of DejaVu Sans embedded in the binary
//! (`font/`), so the plots look the same on a bare machine with no system
//! fonts. Plots are drawn into memory and encoded with the `image` crate the
//! library already uses, which keeps plotters' own encoder (and its older
//! `image`) out of the build.

use super::stats::{BANDS_PCT, sorted};
use super::{EpochMetrics, EvaluateError, write_atomically};
use crate::stats::quantile;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans, cut down to Latin-1 and a few signs (see `font/README.md`).
static FONT: &[u8] = include_bytes!("font/DejaVuSans-subset.ttf");
/// The family every text style below names; plotters' own labels use it too.
const FAMILY: &str = "sans-serif";

const ATP_SIZE: (u32, u32) = (800, 800);
const LOSS_SIZE: (u32, u32) = (1000, 600);
const BOX_SIZE: (u32, u32) = (960, 620);

/// The colour of the error bands and boxes.
const BAND: RGBColor = RGBColor(31, 119, 180);
const TRAIN: RGBColor = RGBColor(31, 119, 180);
const VALIDATION: RGBColor = RGBColor(214, 39, 40);

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws an Actual-to-Predicted scatter of `(actual, predicted)` scales:
/// the line of correct prediction, dashed lines at ±10 % and a light band
/// at ±20 %, on equal axes.
pub fn plot_atp(path: &Path, title: &str, points: &[(f64, f64)]) -> Result<(), EvaluateError> {
    render_png(path, ATP_SIZE, |root| draw_atp(root, title, points))
}

/// Draws the train and validation MAPE per epoch on a log scale (epochs
/// whose value is not positive are left out; no epochs give empty axes).
pub fn plot_loss(path: &Path, metrics: &[EpochMetrics]) -> Result<(), EvaluateError> {
    render_png(path, LOSS_SIZE, |root| draw_loss(root, metrics))
}

/// Draws one box plot per named group of absolute % errors: quartiles,
/// median, whiskers to the furthest value within 1.5 IQR, and the values
/// beyond as dots, over dashed lines at 10 % and 20 %.
pub fn plot_error_boxes(path: &Path, groups: &[(&str, Vec<f64>)]) -> Result<(), EvaluateError> {
    render_png(path, BOX_SIZE, |root| draw_boxes(root, groups))
}

/// Draws on a white canvas of `size` and writes it to `path` as PNG.
fn render_png(path: &Path, (w, h): (u32, u32), draw: impl FnOnce(&Area) -> DrawResult) -> Result<(), EvaluateError> {
    let failed = |reason: String| EvaluateError::Plot { path: path.into(), reason };
    register_embedded_font().map_err(failed)?;
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(e.to_string()))?;
        draw(&root).map_err(|e| failed(e.to_string()))?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    let image = image::RgbImage::from_raw(w, h, pixels).expect("the buffer holds w × h RGB pixels");
    let mut png = Vec::new();
    // Flat colours and straight lines: the best compression halves the file.
    let encoder = PngEncoder::new_with_quality(&mut png, CompressionType::Best, FilterType::Adaptive);
    image.write_with_encoder(encoder).map_err(|source| EvaluateError::Encode { path: path.into(), source })?;
    write_atomically(path, &png)
}

/// Registers the embedded font once per process; plotters keeps it.
fn register_embedded_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err("the embedded font is not a valid TrueType font".into()) }
}

fn draw_atp(root: &Area, title: &str, points: &[(f64, f64)]) -> DrawResult {
    let (lo, hi) = atp_range(points);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FAMILY, 20))
        .margin(20)
        .x_label_area_size(56)
        .y_label_area_size(64)
        .build_cartesian_2d(lo..hi, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("actual scale (px/mm)")
        .y_desc("predicted scale (px/mm)")
        .axis_desc_style((FAMILY, 17))
        .label_style((FAMILY, 14))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;

    let [inner, outer] = BANDS_PCT.map(|pct| pct / 100.0);
    let band_fill = BAND.mix(0.15).filled();
    chart
        .draw_series(std::iter::once(Polygon::new(band_polygon(1.0 - outer, 1.0 + outer, lo, hi), band_fill)))?
        .label("±20 %")
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], band_fill));
    let dashed = BAND.stroke_width(2);
    for k in [1.0 - inner, 1.0 + inner] {
        let series = chart.draw_series(DashedLineSeries::new(clipped_line(k, lo, hi), 8, 6, dashed))?;
        if k < 1.0 {
            series.label("±10 %").legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], dashed));
        }
    }
    let exact = RED.stroke_width(2);
    chart
        .draw_series(LineSeries::new(clipped_line(1.0, lo, hi), exact))?
        .label("predicted = actual")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], exact));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()?;
    // Dots last, over the legend too: a badly overestimated image belongs in
    // its corner and must not hide behind it. Dense clouds of patches need
    // see-through dots to show where they pile up.
    let dot = BLACK.mix(if points.len() > 300 { 0.3 } else { 0.75 }).filled();
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, dot)))?;
    Ok(())
}

/// Equal axes holding every point with a tenth of room either side; the
/// room is relative, as the error bands are, so a lone image still shows them.
fn atp_range(points: &[(f64, f64)]) -> (f64, f64) {
    let values = points.iter().flat_map(|&(a, p)| [a, p]);
    let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !(min.is_finite() && max.is_finite() && max > 0.0) {
        return (0.0, 1.0);
    }
    (min - 0.1 * min.abs(), max * 1.1)
}

/// The part of the line `predicted = k · actual` (k > 0) inside the square
/// `[lo, hi]²`, as its two ends: plotters does not clip to the plot area.
fn clipped_line(k: f64, lo: f64, hi: f64) -> [(f64, f64); 2] {
    let x0 = lo.max(lo / k);
    let x1 = hi.min(hi / k);
    [(x0, k * x0), (x1, k * x1)]
}

/// The band between `predicted = k_lo · actual` and `k_hi · actual`
/// (0 < k_lo < 1 < k_hi) for positive actual scales, cut to the square
/// `[lo, hi]²`. Each edge bends only where it meets the square, so the
/// polygon needs only those corners.
fn band_polygon(k_lo: f64, k_hi: f64, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let start = lo.max(0.0);
    let mut xs = vec![start, hi];
    xs.extend([lo / k_lo, hi / k_hi].into_iter().filter(|&x| x > start && x < hi));
    xs.sort_by(f64::total_cmp);
    let upper = xs.iter().map(|&x| (x, (k_hi * x).min(hi)));
    let lower = xs.iter().rev().map(|&x| (x, (k_lo * x).max(lo)));
    upper.chain(lower).collect()
}

fn draw_loss(root: &Area, metrics: &[EpochMetrics]) -> DrawResult {
    let train = positive_series(metrics, |m| m.train_mape);
    let validation = positive_series(metrics, |m| m.validation_mape);
    let first = metrics.iter().map(|m| m.epoch).min().unwrap_or(1);
    let last = metrics.iter().map(|m| m.epoch).max().unwrap_or(1);
    let (y_lo, y_hi) = log_range(train.iter().chain(&validation).map(|&(_, v)| v));
    let (labelled, light) = log_ticks(y_lo, y_hi);
    let y_axis = (y_lo..y_hi).log_scale().with_key_points(labelled).with_light_points(light);
    let caption = if metrics.is_empty() { "Loss per epoch (no epochs recorded)" } else { "Loss per epoch" };
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FAMILY, 20))
        .margin(20)
        .x_label_area_size(56)
        .y_label_area_size(70)
        .build_cartesian_2d(first.saturating_sub(1)..last + 1, y_axis)?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("MAPE (%), log scale")
        .axis_desc_style((FAMILY, 17))
        .label_style((FAMILY, 14))
        .y_label_formatter(&|v| tick_label(*v))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    for (points, color, name) in [(&train, TRAIN, "train"), (&validation, VALIDATION, "validation")] {
        let line = color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), line))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], line));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.3))
        .draw()?;
    Ok(())
}

/// `(epoch, value)` for the epochs where a log scale can show the value.
fn positive_series(metrics: &[EpochMetrics], value: impl Fn(&EpochMetrics) -> f64) -> Vec<(usize, f64)> {
    metrics.iter().map(|m| (m.epoch, value(m))).filter(|&(_, v)| v.is_finite() && v > 0.0).collect()
}

/// A log axis holding every value with a little room; 1–100 % when empty.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (min, max) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if min.is_finite() && max.is_finite() { (min / 1.3, max * 1.3) } else { (1.0, 100.0) }
}

/// Labelled and unlabelled ticks for a log axis over `lo..hi` (positive):
/// 1, 2 and 5 times each power of ten labelled, the other digits as light
/// lines, or every digit labelled where the range is too short to hold
/// three of those. (Plotters' own log ticks skip everything below the first
/// power of ten in the range, and draw that one twice.)
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let digits = (first..=last).flat_map(|e| (1..=9).map(move |m| (m, f64::from(m) * 10f64.powi(e))));
    let in_range: Vec<(i32, f64)> = digits.filter(|&(_, v)| v >= lo && v <= hi).collect();
    let (bold, light): (Vec<_>, Vec<_>) = in_range.iter().partition(|(m, _)| matches!(m, 1 | 2 | 5));
    let values = |ticks: Vec<&(i32, f64)>| ticks.into_iter().map(|&(_, v)| v).collect::<Vec<f64>>();
    if bold.len() >= 3 {
        (values(bold), values(light))
    } else {
        (in_range.iter().map(|&(_, v)| v).collect(), Vec::new())
    }
}

/// A tick value with three significant digits at most and no trailing zeros.
fn tick_label(value: f64) -> String {
    let digits = if value > 0.0 { (2 - value.log10().floor() as i32).clamp(0, 6) as usize } else { 2 };
    let text = format!("{value:.digits$}");
    if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
}

/// A Tukey box: quartiles, whiskers at the furthest values within 1.5 IQR
/// of the box, and the values beyond.
#[derive(Debug, Clone, PartialEq)]
struct BoxSummary {
    q1: f64,
    median: f64,
    q3: f64,
    low_whisker: f64,
    high_whisker: f64,
    outliers: Vec<f64>,
}

impl BoxSummary {
    fn of(values: &[f64]) -> Option<BoxSummary> {
        let s = sorted(values);
        let (q1, median, q3) = (quantile(&s, 0.25)?, quantile(&s, 0.5)?, quantile(&s, 0.75)?);
        let reach = 1.5 * (q3 - q1);
        let inside = |v: f64| v >= q1 - reach && v <= q3 + reach;
        Some(BoxSummary {
            q1,
            median,
            q3,
            low_whisker: s.iter().copied().find(|&v| inside(v)).unwrap_or(q1),
            high_whisker: s.iter().rev().copied().find(|&v| inside(v)).unwrap_or(q3),
            outliers: s.iter().copied().filter(|&v| !inside(v)).collect(),
        })
    }
}

fn draw_boxes(root: &Area, groups: &[(&str, Vec<f64>)]) -> DrawResult {
    let slots = groups.len().max(1) as f64;
    let largest = groups.iter().flat_map(|(_, v)| v.iter().copied()).fold(BANDS_PCT[1], f64::max);
    let mut chart = ChartBuilder::on(root)
        .caption("Absolute error of the scale", (FAMILY, 20))
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..slots, 0.0..largest * 1.08)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_label_formatter(&|_| String::new())
        .y_desc("absolute error (%)")
        .axis_desc_style((FAMILY, 17))
        .label_style((FAMILY, 14))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    for band in BANDS_PCT {
        chart.draw_series(DashedLineSeries::new([(0.0, band), (slots, band)], 8, 6, BAND.mix(0.6).stroke_width(1)))?;
    }
    for (slot, (_, values)) in groups.iter().enumerate() {
        if let Some(summary) = BoxSummary::of(values) {
            draw_box(&mut chart, slot as f64 + 0.5, &summary)?;
        }
    }
    label_slots(root, &chart, groups)
}

type BoxChart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One box centred on `x`, its slot one unit wide.
fn draw_box(chart: &mut BoxChart, x: f64, s: &BoxSummary) -> DrawResult {
    let (half, cap) = (0.22, 0.1);
    chart.draw_series([
        Rectangle::new([(x - half, s.q1), (x + half, s.q3)], BAND.mix(0.25).filled()),
        Rectangle::new([(x - half, s.q1), (x + half, s.q3)], BLACK.stroke_width(1)),
    ])?;
    let segments = [
        [(x, s.q3), (x, s.high_whisker)],
        [(x, s.q1), (x, s.low_whisker)],
        [(x - cap, s.high_whisker), (x + cap, s.high_whisker)],
        [(x - cap, s.low_whisker), (x + cap, s.low_whisker)],
    ];
    chart.draw_series(segments.map(|ends| PathElement::new(ends.to_vec(), BLACK.stroke_width(1))))?;
    chart.draw_series([PathElement::new(vec![(x - half, s.median), (x + half, s.median)], RED.stroke_width(2))])?;
    chart.draw_series(s.outliers.iter().map(|&v| Circle::new((x, v), 3, BLACK.mix(0.6).filled())))?;
    Ok(())
}

/// Each group's name and count under its box: the axis has no labels of
/// its own, since its numbers mean nothing.
fn label_slots(root: &Area, chart: &BoxChart, groups: &[(&str, Vec<f64>)]) -> DrawResult {
    let style = TextStyle::from((FAMILY, 15)).pos(Pos::new(HPos::Center, VPos::Top));
    for (slot, (name, values)) in groups.iter().enumerate() {
        let (x, y) = chart.backend_coord(&(slot as f64 + 0.5, 0.0));
        root.draw(&Text::new(name.to_string(), (x, y + 10), style.clone()))?;
        root.draw(&Text::new(format!("n = {}", values.len()), (x, y + 30), style.clone()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dark_pixels(path: &Path) -> usize {
        let img = image::open(path).unwrap().to_rgb8();
        img.pixels().filter(|p| p.0.iter().all(|&c| c < 100)).count()
    }

    #[test]
    fn text_renders_with_the_embedded_font() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("text.png");
        render_png(&path, (200, 60), |root| {
            root.draw(&Text::new("12.5 % ± 3", (10, 20), (FAMILY, 24)))?;
            Ok(())
        })
        .unwrap();
        assert!(dark_pixels(&path) > 50, "no text was drawn");
    }

    #[test]
    fn a_failed_drawing_is_reported_with_the_file() {
        let path = Path::new("never/written.png");
        let err = render_png(path, (10, 10), |_| Err("nothing to draw".into())).unwrap_err().to_string();
        assert_eq!(err, "cannot draw never/written.png: nothing to draw");
    }

    #[test]
    fn lines_and_bands_stay_inside_the_square() {
        let (lo, hi) = (1.0, 5.0);
        for k in [0.8, 0.9, 1.0, 1.1, 1.2] {
            let [(x0, y0), (x1, y1)] = clipped_line(k, lo, hi);
            for v in [x0, y0, x1, y1] {
                assert!((lo - 1e-12..=hi + 1e-12).contains(&v), "k {k}: {v}");
            }
            assert!((y0 - k * x0).abs() < 1e-12 && (y1 - k * x1).abs() < 1e-12);
        }
        let band = band_polygon(0.8, 1.2, lo, hi);
        assert!(band.iter().all(|&(x, y)| (lo..=hi).contains(&x) && (lo..=hi).contains(&y)), "{band:?}");
        // Corners where the edges meet the square: x = 1 / 0.8 below, x = 5 / 1.2 above.
        assert!(band.iter().any(|&(x, y)| (x - 1.25).abs() < 1e-12 && (y - 1.0).abs() < 1e-12), "{band:?}");
        assert!(band.iter().any(|&(x, y)| (x - 5.0 / 1.2).abs() < 1e-12 && (y - 5.0).abs() < 1e-12), "{band:?}");
    }

    #[test]
    fn the_atp_axes_hold_every_point() {
        let points = [(2.0, 2.2), (6.0, 9.0), (3.0, 0.5)];
        let (lo, hi) = atp_range(&points);
        assert!(points.iter().all(|&(a, p)| a > lo && a < hi && p > lo && p < hi), "{lo}..{hi}");
        assert_eq!(atp_range(&[]), (0.0, 1.0));
        let (lo, hi) = atp_range(&[(3.0, 3.0)]);
        assert!(lo < 3.0 && hi > 3.0);
    }

    #[test]
    fn box_whiskers_stop_at_the_last_value_within_reach() {
        let values = [1.0, 2.0, 3.0, 4.0, 5.0, 40.0];
        let b = BoxSummary::of(&values).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (2.25, 3.5, 4.75));
        assert_eq!((b.low_whisker, b.high_whisker), (1.0, 5.0));
        assert_eq!(b.outliers, vec![40.0]);
        assert!(BoxSummary::of(&[]).is_none());
    }

    #[test]
    fn tick_labels_keep_three_significant_digits() {
        assert_eq!(tick_label(100.0), "100");
        assert_eq!(tick_label(12.345), "12.3");
        assert_eq!(tick_label(2.0), "2");
        assert_eq!(tick_label(0.0512), "0.0512");
    }

    #[test]
    fn log_ticks_label_one_two_five_or_every_digit_in_a_short_range() {
        let (bold, light) = log_ticks(4.0, 70.0);
        assert_eq!(bold, vec![5.0, 10.0, 20.0, 50.0]);
        assert_eq!(light, vec![4.0, 6.0, 7.0, 8.0, 9.0, 30.0, 40.0, 60.0, 70.0]);
        let (bold, light) = log_ticks(5.5, 9.5);
        assert_eq!((bold, light), (vec![6.0, 7.0, 8.0, 9.0], vec![]));
    }

    #[test]
    fn loss_curves_leave_out_values_a_log_scale_cannot_show() {
        let metrics = [
            EpochMetrics { epoch: 1, train_mape: 0.0, validation_mape: 40.0, learning_rate: 1e-3, seconds: 1.0 },
            EpochMetrics { epoch: 2, train_mape: 20.0, validation_mape: 30.0, learning_rate: 1e-3, seconds: 1.0 },
        ];
        assert_eq!(positive_series(&metrics, |m| m.train_mape), vec![(2, 20.0)]);
        let (lo, hi) = log_range([20.0, 40.0].into_iter());
        assert!(lo < 20.0 && hi > 40.0);
        assert_eq!(log_range(std::iter::empty()), (1.0, 100.0));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("loss.png");
        plot_loss(&path, &metrics).unwrap();
        assert!(dark_pixels(&path) > 100);
    }
}

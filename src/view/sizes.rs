//! How big the page draws a photo: the preview on screen, and the canvas of
//! the annotated PNG within what browsers draw.

/// The longest side of the preview the page draws, px. Enough for a sharp
/// picture on a desktop screen or a 3× phone screen; a 20 MP photo at full
/// size would cost 80 MB of bitmap for nothing.
pub const PREVIEW_MAX_SIDE: u32 = 2048;

/// The longest canvas side browsers draw, px.
pub const MAX_CANVAS_SIDE: u32 = 16_384;
/// The largest canvas area browsers draw (Chromium's limit), px.
pub const MAX_CANVAS_AREA: u64 = 268_435_456;

/// Size of a preview of a `w`×`h` photo: the same shape, its longer side at
/// most [`PREVIEW_MAX_SIDE`].
pub fn preview_size(w: u32, h: u32) -> (u32, u32) {
    let long = w.max(h).max(1);
    if long <= PREVIEW_MAX_SIDE {
        return (w.max(1), h.max(1));
    }
    let k = f64::from(PREVIEW_MAX_SIDE) / f64::from(long);
    (((f64::from(w) * k).round() as u32).max(1), ((f64::from(h) * k).round() as u32).max(1))
}

/// The canvas size for a `w`×`h` photo and the factor it is drawn at: 1
/// unless the photo is beyond the browser's canvas limits.
pub fn canvas_size(w: u32, h: u32) -> (u32, u32, f64) {
    let (w, h) = (w.max(1), h.max(1));
    let by_side = f64::from(MAX_CANVAS_SIDE) / f64::from(w.max(h));
    let by_area = (MAX_CANVAS_AREA as f64 / (f64::from(w) * f64::from(h))).sqrt();
    let k = by_side.min(by_area).min(1.0);
    if k >= 1.0 {
        return (w, h, 1.0);
    }
    let fit = |v: u32| ((f64::from(v) * k).floor() as u32).max(1);
    (fit(w), fit(h), k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preview_sizes_keep_the_shape() {
        assert_eq!(preview_size(640, 480), (640, 480));
        assert_eq!(preview_size(5472, 3648), (PREVIEW_MAX_SIDE, 1365));
        assert_eq!(preview_size(3648, 5472), (1365, PREVIEW_MAX_SIDE));
    }

    #[test]
    fn the_annotated_png_keeps_the_photo_size_within_the_canvas_limits() {
        assert_eq!(canvas_size(5472, 3648), (5472, 3648, 1.0));
        let (w, h, k) = canvas_size(20_000, 10_000);
        assert!(w <= MAX_CANVAS_SIDE && k < 1.0 && (f64::from(h) - 10_000.0 * k).abs() < 1.0, "{w}×{h} at {k}");
        let (w, h, _) = canvas_size(16_000, 16_000);
        assert!(u64::from(w) * u64::from(h) <= MAX_CANVAS_AREA && w == h, "{w}×{h}");
    }
}

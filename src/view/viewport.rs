//! Zoom and pan of the photo as one small value, [`Viewport`], and the one
//! mapping between view and photo coordinates that drawing, hit testing and
//! painting all go through, so a click lands on the photo pixel under it at
//! any zoom.
//!
//! The view shows the whole photo at zoom 1 ("fit"), stretched per axis to
//! the view's box (the preview's rounding makes the two shapes differ by a
//! fraction of a pixel). A viewport is independent of the view's size on
//! screen: the same one serves CSS pixels (pointer events) and canvas pixels
//! (painting).

use crate::geometry::Point;

/// The deepest zoom, relative to fit: a 20 MP photo fitted to a 900 px wide
/// view then shows each photo pixel about 10 screen pixels wide.
pub const MAX_ZOOM: f64 = 64.0;

/// How much of the photo is shown, and which part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewport {
    /// Magnification relative to the whole photo fitted to the view (≥ 1).
    pub zoom: f64,
    /// The photo pixel at the view's top-left corner.
    pub origin: Point,
}

/// A photo of `photo` pixels shown in a view of `view` units (CSS or canvas
/// pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub photo: (f64, f64),
    pub view: (f64, f64),
}

impl Frame {
    pub fn new(photo: (f64, f64), view: (f64, f64)) -> Frame {
        Frame { photo, view }
    }

    /// View units per photo pixel at zoom 1, per axis.
    fn fit_scale(self) -> Point {
        Point::new(self.view.0 / self.photo.0.max(1e-9), self.view.1 / self.photo.1.max(1e-9))
    }
}

impl Default for Viewport {
    fn default() -> Self {
        Viewport::FIT
    }
}

impl Viewport {
    /// The whole photo.
    pub const FIT: Viewport = Viewport { zoom: 1.0, origin: Point::new(0.0, 0.0) };

    /// View units per photo pixel, per axis.
    pub fn scale(self, f: Frame) -> Point {
        f.fit_scale().scale(self.zoom)
    }

    /// The photo point under the view point `s`.
    pub fn to_photo(self, f: Frame, s: Point) -> Point {
        let k = self.scale(f);
        Point::new(self.origin.x + s.x / k.x, self.origin.y + s.y / k.y)
    }

    /// Where the photo point `p` is in the view.
    pub fn to_view(self, f: Frame, p: Point) -> Point {
        let k = self.scale(f);
        Point::new((p.x - self.origin.x) * k.x, (p.y - self.origin.y) * k.y)
    }

    /// `units` view units as photo pixels (the mean of the two axes), for
    /// tolerances that should feel the same at every zoom.
    pub fn photo_length(self, f: Frame, units: f64) -> f64 {
        let k = self.scale(f);
        units * 2.0 / (k.x + k.y)
    }

    /// The part of the photo shown: its top-left corner and size, photo px.
    pub fn visible(self, photo: (f64, f64)) -> (Point, Point) {
        (self.origin, Point::new(photo.0 / self.zoom, photo.1 / self.zoom))
    }

    /// Zoomed by `factor`, the photo point `anchor` staying where it is in
    /// the view (the pointer's point, for the wheel).
    pub fn zoomed_about(self, anchor: Point, factor: f64, photo: (f64, f64)) -> Viewport {
        let zoom = clamp_zoom(self.zoom * factor);
        let keep = self.zoom / zoom;
        let origin =
            Point::new(anchor.x - (anchor.x - self.origin.x) * keep, anchor.y - (anchor.y - self.origin.y) * keep);
        Viewport { zoom, origin }.clamped(photo)
    }

    /// Zoomed by `factor` about the middle of what is shown (the buttons and
    /// keys).
    pub fn zoomed(self, factor: f64, photo: (f64, f64)) -> Viewport {
        let (corner, size) = self.visible(photo);
        self.zoomed_about(corner.add(size.scale(0.5)), factor, photo)
    }

    /// Moved with a drag of `delta` view units: the photo follows the pointer.
    pub fn dragged(self, f: Frame, delta: Point) -> Viewport {
        let k = self.scale(f);
        let origin = Point::new(self.origin.x - delta.x / k.x, self.origin.y - delta.y / k.y);
        Viewport { origin, ..self }.clamped(f.photo)
    }

    /// Moved and zoomed by two fingers going from `before` to `after` (view
    /// units): the photo point under their midpoint follows it, and the zoom
    /// follows their spread.
    pub fn pinched(self, f: Frame, before: [Point; 2], after: [Point; 2]) -> Viewport {
        let mid = |p: [Point; 2]| p[0].add(p[1]).scale(0.5);
        let spread_before = before[0].distance(before[1]);
        let factor = if spread_before > 1.0 { after[0].distance(after[1]) / spread_before } else { 1.0 };
        let anchor = self.to_photo(f, mid(before));
        let zoomed = Viewport { zoom: clamp_zoom(self.zoom * factor), ..self };
        // Where the anchor must be: under the new midpoint.
        let k = zoomed.scale(f);
        let m = mid(after);
        let origin = Point::new(anchor.x - m.x / k.x, anchor.y - m.y / k.y);
        Viewport { origin, ..zoomed }.clamped(f.photo)
    }

    /// Within the limits: zoom from fit to [`MAX_ZOOM`], and the view never
    /// beyond the photo's edges.
    pub fn clamped(self, photo: (f64, f64)) -> Viewport {
        let zoom = clamp_zoom(self.zoom);
        let (_, size) = Viewport { zoom, ..self }.visible(photo);
        let x = self.origin.x.clamp(0.0, (photo.0 - size.x).max(0.0));
        let y = self.origin.y.clamp(0.0, (photo.1 - size.y).max(0.0));
        Viewport { zoom, origin: Point::new(x, y) }
    }

    /// The zoom as users read it: "250 %" (100 % is the whole photo).
    pub fn percent(self) -> String {
        format!("{:.0} %", self.zoom * 100.0)
    }
}

fn clamp_zoom(z: f64) -> f64 {
    if z.is_finite() { z.clamp(1.0, MAX_ZOOM) } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PHOTO: (f64, f64) = (5472.0, 3648.0);
    /// A 20 MP photo in a 912 × 608 CSS px box.
    fn frame() -> Frame {
        Frame::new(PHOTO, (912.0, 608.0))
    }

    fn close(a: Point, b: Point) -> bool {
        a.distance(b) < 1e-9
    }

    #[test]
    fn at_fit_the_view_spans_the_photo() {
        let v = Viewport::FIT;
        assert!(close(v.to_photo(frame(), Point::new(0.0, 0.0)), Point::new(0.0, 0.0)));
        assert!(close(v.to_photo(frame(), Point::new(912.0, 608.0)), Point::new(5472.0, 3648.0)));
        assert!(close(v.to_photo(frame(), Point::new(456.0, 152.0)), Point::new(2736.0, 912.0)));
    }

    #[test]
    fn view_and_photo_coordinates_are_inverse_at_any_zoom_and_pan() {
        let v = Viewport { zoom: 17.5, origin: Point::new(1234.25, 987.5) };
        for s in [Point::new(0.0, 0.0), Point::new(100.3, 7.9), Point::new(911.0, 607.5)] {
            let p = v.to_photo(frame(), s);
            assert!(close(v.to_view(frame(), p), s), "{s:?} → {p:?}");
        }
        // One view unit is 1/(zoom × fit) photo pixels.
        let a = v.to_photo(frame(), Point::new(10.0, 10.0));
        let b = v.to_photo(frame(), Point::new(11.0, 10.0));
        assert!((b.x - a.x - 6.0 / 17.5).abs() < 1e-12, "{}", b.x - a.x);
    }

    #[test]
    fn the_wheel_zooms_about_the_pointer() {
        let f = frame();
        let pointer = Point::new(700.0, 100.0);
        let mut v = Viewport::FIT;
        for _ in 0..10 {
            let under = v.to_photo(f, pointer);
            v = v.zoomed_about(under, 1.3, PHOTO);
            assert!(close(v.to_view(f, under), pointer), "{v:?}");
        }
        assert!(v.zoom > 13.0);
        // Back out: the far limit is the whole photo again.
        let v = v.zoomed_about(v.to_photo(f, pointer), 1e-6, PHOTO);
        assert_eq!(v, Viewport::FIT);
    }

    #[test]
    fn zoom_and_pan_stay_within_the_photo() {
        let v = Viewport::FIT.zoomed(1000.0, PHOTO);
        assert_eq!(v.zoom, MAX_ZOOM);
        let (corner, size) = v.visible(PHOTO);
        assert!(close(corner.add(size.scale(0.5)), Point::new(2736.0, 1824.0)), "zoomed about the middle");
        // A huge drag stops at the photo's right and bottom edges.
        let v = Viewport { zoom: 4.0, origin: Point::new(0.0, 0.0) }.dragged(frame(), Point::new(-1e6, -1e6));
        assert!(close(v.origin, Point::new(5472.0 * 0.75, 3648.0 * 0.75)), "{v:?}");
        let v = v.dragged(frame(), Point::new(1e6, 1e6));
        assert!(close(v.origin, Point::new(0.0, 0.0)));
        // At fit there is nothing to pan.
        assert_eq!(Viewport::FIT.dragged(frame(), Point::new(50.0, 50.0)), Viewport::FIT);
    }

    #[test]
    fn a_drag_moves_the_photo_with_the_pointer() {
        let f = frame();
        let v = Viewport { zoom: 8.0, origin: Point::new(2000.0, 1500.0) };
        let grabbed = v.to_photo(f, Point::new(300.0, 200.0));
        let moved = v.dragged(f, Point::new(-40.0, 25.0));
        assert!(close(moved.to_view(f, grabbed), Point::new(260.0, 225.0)), "{moved:?}");
    }

    #[test]
    fn two_fingers_zoom_with_their_spread_and_pan_with_their_midpoint() {
        let f = frame();
        let v = Viewport { zoom: 2.0, origin: Point::new(1000.0, 800.0) };
        let before = [Point::new(400.0, 300.0), Point::new(500.0, 300.0)];
        let after = [Point::new(380.0, 320.0), Point::new(580.0, 320.0)];
        let under = v.to_photo(f, Point::new(450.0, 300.0));
        let w = v.pinched(f, before, after);
        assert!((w.zoom - 4.0).abs() < 1e-12);
        assert!(close(w.to_view(f, under), Point::new(480.0, 320.0)), "{w:?}");
    }

    #[test]
    fn tolerances_shrink_in_photo_pixels_as_the_zoom_grows() {
        let f = frame();
        assert!((Viewport::FIT.photo_length(f, 10.0) - 60.0).abs() < 1e-9);
        let v = Viewport { zoom: 10.0, ..Viewport::FIT };
        assert!((v.photo_length(f, 10.0) - 6.0).abs() < 1e-9);
        assert_eq!(v.percent(), "1000 %");
        assert_eq!(Viewport::FIT.percent(), "100 %");
    }
}

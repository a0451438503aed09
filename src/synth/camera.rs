//! The pinhole camera that looks at the surface plane, and the plane-to-image
//! homography it implies.
//!
//! The surface is the world plane Z = 0 with coordinates in millimetres (x to
//! the right, y down when seen frontally). The camera sits on the plane's
//! normal through the world origin, at distance D; the plane is tilted about
//! an in-plane axis and the camera is rolled about its optical axis. With
//! intrinsics K = [[f, 0, W/2], [0, f, H/2], [0, 0, 1]] the plane maps to the
//! image by `H = K · [r1 r2 t]` (Hartley and Zisserman, *Multiple View
//! Geometry*, §8.1.1), so the world origin lands on the image centre. D is
//! chosen so that a frontal view has exactly the nominal px/mm at the centre:
//! D = f / scale. The texture, the markers and their ground-truth corners all
//! go through this one homography.

use crate::geometry::{Homography, Point};
use serde::{Deserialize, Serialize};

/// Where the camera is and how it looks at the plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    /// Out-of-plane tilt of the surface relative to the image plane, degrees.
    pub tilt_deg: f64,
    /// Direction of the tilt axis in the surface plane, degrees from the x axis.
    pub tilt_axis_deg: f64,
    /// In-plane rotation of the camera about its optical axis, degrees.
    pub rotation_deg: f64,
    /// Focal length in pixels; `None` uses the image width (a moderate wide angle,
    /// about 36 mm in 35 mm-equivalent terms on a 3:2 sensor).
    pub focal_px: Option<f64>,
}

impl Default for CameraPose {
    fn default() -> Self {
        Self { tilt_deg: 0.0, tilt_axis_deg: 0.0, rotation_deg: 0.0, focal_px: None }
    }
}

/// Largest angle, degrees, between a viewing ray and the plane normal that the
/// model accepts; beyond it the plane is too oblique to render meaningfully.
const MAX_RAY_INCIDENCE_DEG: f64 = 80.0;

/// The plane-to-image map of a camera, with what the renderer needs from it.
#[derive(Debug, Clone, Copy)]
pub struct PlaneView {
    /// World millimetres to image pixels.
    pub to_image: Homography,
    /// Image pixels to world millimetres.
    pub to_world: Homography,
    /// |det| of `to_world`, for the per-pixel footprint.
    to_world_det: f64,
}

impl PlaneView {
    /// The view of the plane by a camera with `pose`, making an image of
    /// `width × height` px with `px_per_mm` at the centre when frontal.
    /// `None` when the pose would show the plane edge-on or behind the camera.
    pub fn new(width: u32, height: u32, px_per_mm: f64, pose: &CameraPose) -> Option<PlaneView> {
        let f = pose.focal_px.unwrap_or(width as f64);
        if !(f > 0.0 && px_per_mm > 0.0) {
            return None;
        }
        let half_diagonal = (width as f64).hypot(height as f64) / 2.0;
        let worst_ray = (half_diagonal / f).atan().to_degrees() + pose.tilt_deg.abs();
        if worst_ray >= MAX_RAY_INCIDENCE_DEG {
            return None;
        }
        let r = rotation(pose);
        let d = f / px_per_mm;
        let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
        // K · [r1 r2 t] with t = (0, 0, d).
        let m = [
            f * r[0][0] + cx * r[2][0],
            f * r[0][1] + cx * r[2][1],
            cx * d,
            f * r[1][0] + cy * r[2][0],
            f * r[1][1] + cy * r[2][1],
            cy * d,
            r[2][0],
            r[2][1],
            d,
        ];
        let to_image = Homography(m.map(|v| v / d));
        let to_world = to_image.inverse()?;
        let to_world_det = determinant(&to_world.0).abs();
        Some(PlaneView { to_image, to_world, to_world_det })
    }

    /// Size of one pixel on the surface at image point `(x, y)`, mm (the square
    /// root of the local area scale).
    #[inline]
    pub fn mm_per_px(&self, x: f64, y: f64) -> f64 {
        let m = &self.to_world.0;
        let w = m[6] * x + m[7] * y + m[8];
        (self.to_world_det / (w * w * w).abs()).sqrt()
    }

    /// Local scale at image point `p`, px/mm (geometric mean of the two
    /// principal stretches of the homography there).
    pub fn px_per_mm_at(&self, p: Point) -> f64 {
        1.0 / self.mm_per_px(p.x, p.y)
    }
}

/// R = Rz(rotation) · R_axis(tilt): first tilt the plane about its in-plane
/// axis, then roll the camera.
fn rotation(pose: &CameraPose) -> [[f64; 3]; 3] {
    let tilt = axis_rotation(pose.tilt_axis_deg.to_radians(), pose.tilt_deg.to_radians());
    let (s, c) = pose.rotation_deg.to_radians().sin_cos();
    let roll = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
    matmul3(&roll, &tilt)
}

/// Rodrigues' rotation by `angle` about the unit axis (cos a, sin a, 0).
fn axis_rotation(axis_angle: f64, angle: f64) -> [[f64; 3]; 3] {
    let (ux, uy) = (axis_angle.cos(), axis_angle.sin());
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [[c + ux * ux * t, ux * uy * t, uy * s], [ux * uy * t, c + uy * uy * t, -ux * s], [-uy * s, ux * s, c]]
}

fn matmul3(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    m
}

fn determinant(m: &[f64; 9]) -> f64 {
    m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frontal_view_is_a_pure_scale_about_the_centre() {
        let v = PlaneView::new(400, 300, 4.0, &CameraPose::default()).unwrap();
        let p = v.to_image.apply(Point::new(10.0, -5.0));
        assert!(p.distance(Point::new(240.0, 130.0)) < 1e-9);
        assert!((v.px_per_mm_at(Point::new(17.0, 280.0)) - 4.0).abs() < 1e-9);
    }

    #[test]
    fn roll_rotates_the_image_about_its_centre() {
        let pose = CameraPose { rotation_deg: 90.0, ..CameraPose::default() };
        let v = PlaneView::new(400, 300, 2.0, &pose).unwrap();
        // World +x now points down in the image.
        let p = v.to_image.apply(Point::new(10.0, 0.0));
        assert!(p.distance(Point::new(200.0, 170.0)) < 1e-9, "{p:?}");
    }

    #[test]
    fn tilt_keeps_the_centre_and_varies_the_scale() {
        let pose = CameraPose { tilt_deg: 20.0, tilt_axis_deg: 0.0, ..CameraPose::default() };
        let v = PlaneView::new(600, 400, 3.0, &pose).unwrap();
        assert!(v.to_image.apply(Point::new(0.0, 0.0)).distance(Point::new(300.0, 200.0)) < 1e-9);
        let top = v.px_per_mm_at(Point::new(300.0, 20.0));
        let bottom = v.px_per_mm_at(Point::new(300.0, 380.0));
        assert!((top - bottom).abs() > 0.1, "tilt about x should change scale along y: {top} {bottom}");
        // The footprint agrees with a finite difference of the inverse map.
        let (x, y) = (123.0, 321.0);
        let a = v.to_world.apply(Point::new(x, y));
        let b = v.to_world.apply(Point::new(x + 1.0, y));
        let c = v.to_world.apply(Point::new(x, y + 1.0));
        let area = b.sub(a).cross(c.sub(a)).abs();
        assert!((area.sqrt() - v.mm_per_px(x, y)).abs() < 1e-3);
    }

    #[test]
    fn edge_on_views_are_refused() {
        let pose = CameraPose { tilt_deg: 70.0, ..CameraPose::default() };
        assert!(PlaneView::new(600, 400, 3.0, &pose).is_none());
    }
}

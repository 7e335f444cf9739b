//! Conventions shared by every stage: pixels, frames, units and axes.
//!
//! Takes nothing in; gives the few helpers that turn angles into axes and
//! back, and the camera intrinsics ([`Intrinsics`], [`Pinhole`]) through
//! which the renderer casts rays and the measurement lifts pixels.
//!
//! # Pixels
//! Pixel centres sit at integer coordinates `(u, v)`: `u` grows to the right,
//! `v` grows downwards, and pixel `(0, 0)` covers `[-0.5, 0.5] × [-0.5, 0.5]`.
//! The principal point (where the optical axis meets the image) is the image
//! centre `((W − 1)/2, (H − 1)/2)`.
//!
//! # Frames
//! - **world**: the scene file's frame, lengths in mm.
//! - **camera**: x right, y up, z toward the camera (right-handed); the
//!   camera looks along −z. A scene's default camera pose makes camera and
//!   world axes coincide.
//! - **sphere-fitted** (Lin & Yang §2.2, `x'–y'–z'`): the camera frame's axes
//!   with the origin moved to a sphere's centre, so a visible surface point
//!   has `z' ≥ 0`, as in the paper's `z' = sqrt(R² − x'² − y'²)`.
//! - **body**: fixed to a sphere; sticker directions and surface texture live
//!   here. Rotations are named `target_from_source`, so compositions read
//!   right to left: `camera_from_body = camera_from_world * world_from_body`.
//!
//! # Units
//! Angular velocity ω is in rad/s, in the camera frame, right-hand rule.
//! Lengths are mm in scenes and pixels in images. Angles are radians inside
//! the library; degrees appear only in scene files and reports, and names
//! say so (`polar_deg`).

use glam::{DVec2, DVec3};

/// Unit axis in the camera frame from its polar angle (radians, measured from
/// the optical axis +z, toward the camera) and azimuth (radians, from +x
/// toward +y).
///
/// # Examples
/// ```
/// let a = spinbench::geom::axis_from_polar_azimuth(0.0, 1.0);
/// assert!((a.z - 1.0).abs() < 1e-12);
/// ```
pub fn axis_from_polar_azimuth(polar: f64, azimuth: f64) -> DVec3 {
    DVec3::new(
        polar.sin() * azimuth.cos(),
        polar.sin() * azimuth.sin(),
        polar.cos(),
    )
}

/// Polar angle (radians, from +z) and azimuth (radians, from +x toward +y,
/// in `(−π, π]`) of a non-zero vector. The inverse of
/// [`axis_from_polar_azimuth`].
pub fn polar_azimuth_from_axis(axis: DVec3) -> (f64, f64) {
    let a = axis.normalize_or_zero();
    (a.z.clamp(-1.0, 1.0).acos(), a.y.atan2(a.x))
}

/// Angle in radians between two non-zero vectors, computed with `atan2` so it
/// stays accurate for nearly parallel vectors.
pub fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Principal point `((W − 1)/2, (H − 1)/2)` of a `width × height` image, in
/// pixel coordinates.
pub fn principal_point(width: u32, height: u32) -> (f64, f64) {
    ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0)
}

/// A pinhole camera's intrinsics, the one projection the renderer traces
/// and the measurement back-projects through.
///
/// The focal length and the pixel pitch share a unit: a scene camera states
/// them in mm, a measured camera gives the focal length in pixels with
/// pitch 1 ([`Pinhole::from_focal_px`]). Camera frame as in the module
/// docs: the camera looks along −z, image v grows downwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length, in the unit of `pitch`.
    pub focal: f64,
    /// Size of one pixel on the sensor, in the unit of `focal`.
    pub pitch: f64,
    /// Principal point, pixels.
    pub principal: DVec2,
}

impl Pinhole {
    /// A pinhole known by its focal length in pixels (focal length / pixel
    /// pitch), as a camera calibration gives it.
    pub fn from_focal_px(focal_px: f64, principal: DVec2) -> Pinhole {
        Pinhole {
            focal: focal_px,
            pitch: 1.0,
            principal,
        }
    }

    /// Focal length in pixels.
    pub fn focal_px(&self) -> f64 {
        self.focal / self.pitch
    }

    /// The same camera with the focal length in pixels (pitch 1).
    pub fn in_pixels(&self) -> Pinhole {
        Pinhole::from_focal_px(self.focal_px(), self.principal)
    }

    /// The same camera seen through a crop whose pixel (0, 0) is pixel
    /// `origin` of this one.
    pub fn cropped(&self, origin: DVec2) -> Pinhole {
        Pinhole {
            principal: self.principal - origin,
            ..*self
        }
    }

    /// Unit direction of the ray through pixel position `uv`, camera frame.
    pub fn ray(&self, uv: DVec2) -> DVec3 {
        DVec3::new(
            (uv.x - self.principal.x) * self.pitch,
            (self.principal.y - uv.y) * self.pitch,
            -self.focal,
        )
        .normalize()
    }

    /// Camera-frame point → pixel position; `None` unless it is in front of
    /// the camera.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        if p.z >= -1e-9 {
            return None;
        }
        let k = self.focal / (-p.z * self.pitch);
        Some(DVec2::new(
            self.principal.x + p.x * k,
            self.principal.y - p.y * k,
        ))
    }
}

/// A camera's intrinsics: how camera-frame points and pixel positions
/// relate, for the two models spinbench knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Intrinsics {
    /// Parallel rays along −z (a telecentric lens).
    Orthographic {
        /// Size of one pixel on the object, mm.
        mm_per_px: f64,
        /// Principal point, pixels.
        principal: DVec2,
    },
    /// Perspective through a pinhole.
    Pinhole(Pinhole),
}

impl Intrinsics {
    /// The principal point, pixels.
    pub fn principal(&self) -> DVec2 {
        match self {
            Intrinsics::Orthographic { principal, .. } => *principal,
            Intrinsics::Pinhole(p) => p.principal,
        }
    }

    /// Camera-frame point (mm) → pixel position; `None` if it is not in
    /// front of a pinhole camera.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        match self {
            Intrinsics::Orthographic {
                mm_per_px,
                principal,
            } => Some(DVec2::new(
                principal.x + p.x / mm_per_px,
                principal.y - p.y / mm_per_px,
            )),
            Intrinsics::Pinhole(pin) => pin.project(p),
        }
    }

    /// Ray through pixel position `uv`: origin (mm) and unit direction,
    /// camera frame. Orthographic rays start on the plane z = 0, pinhole
    /// rays at the camera centre.
    pub fn ray(&self, uv: DVec2) -> (DVec3, DVec3) {
        match self {
            Intrinsics::Orthographic {
                mm_per_px,
                principal,
            } => (
                DVec3::new(
                    (uv.x - principal.x) * mm_per_px,
                    (principal.y - uv.y) * mm_per_px,
                    0.0,
                ),
                DVec3::NEG_Z,
            ),
            Intrinsics::Pinhole(pin) => (DVec3::ZERO, pin.ray(uv)),
        }
    }

    /// Unit vector from camera-frame point `p` toward the camera.
    pub fn toward_camera(&self, p: DVec3) -> DVec3 {
        match self {
            Intrinsics::Orthographic { .. } => DVec3::Z,
            Intrinsics::Pinhole(_) => (-p).normalize_or_zero(),
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use super::{
        Intrinsics, Pinhole, angle_between, axis_from_polar_azimuth, polar_azimuth_from_axis,
        principal_point,
    };

    #[test]
    fn polar_azimuth_round_trip() {
        for &(p, a) in &[(0.3, 0.2), (1.5, -2.0), (3.0, 3.1)] {
            let (p2, a2) = polar_azimuth_from_axis(axis_from_polar_azimuth(p, a));
            assert!((p - p2).abs() < 1e-12 && (a - a2).abs() < 1e-12);
        }
    }

    #[test]
    fn angle_between_small_angles_is_accurate() {
        let a = DVec3::X;
        let b = DVec3::new(1.0, 1e-9, 0.0);
        assert!((angle_between(a, b) - 1e-9).abs() < 1e-18);
    }

    #[test]
    fn ray_and_project_are_inverse() {
        let principal = DVec2::new(149.5, 99.5);
        for k in [
            Intrinsics::Orthographic {
                mm_per_px: 0.1,
                principal,
            },
            Intrinsics::Pinhole(Pinhole {
                focal: 25.0,
                pitch: 0.01,
                principal,
            }),
        ] {
            let uv = DVec2::new(37.25, 150.5);
            let (o, d) = k.ray(uv);
            let back = k.project(o + d * 300.0).unwrap();
            assert!((back - uv).length() < 1e-9, "{k:?}: {back:?}");
        }
    }

    #[test]
    fn a_pinhole_in_pixels_casts_the_same_rays() {
        let mm = Pinhole {
            focal: 25.0,
            pitch: 0.01,
            principal: DVec2::new(319.5, 239.5),
        };
        let px = mm.in_pixels();
        assert_eq!(px.focal_px(), 2500.0);
        for uv in [DVec2::new(0.0, 0.0), DVec2::new(600.25, 17.5)] {
            assert!(angle_between(mm.ray(uv), px.ray(uv)) < 1e-12);
        }
        // A crop moves the principal point, not the rays.
        let crop = px.cropped(DVec2::new(100.0, 50.0));
        let uv = DVec2::new(250.0, 80.0);
        assert!(angle_between(crop.ray(uv - DVec2::new(100.0, 50.0)), px.ray(uv)) < 1e-15);
    }

    #[test]
    fn principal_point_is_centre_of_pixel_grid() {
        assert_eq!(principal_point(640, 480), (319.5, 239.5));
    }
}

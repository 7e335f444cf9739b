//! Conventions shared by every stage: pixels, frames, units and axes.
//!
//! Takes nothing in; gives the few helpers that turn angles into axes and back.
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

use glam::DVec3;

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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn principal_point_is_centre_of_pixel_grid() {
        assert_eq!(principal_point(640, 480), (319.5, 239.5));
    }
}

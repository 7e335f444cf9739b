//! Cameras: pixel ↔ ray and point → pixel for the two projection models
//! (orthographic, pinhole perspective) behind one interface, after pbrt's
//! `Camera`.
//!
//! Takes a [`CameraSpec`], gives rays in the camera frame (x right, y up,
//! z toward the camera; see [`crate::geom`]), projections of camera-frame
//! points to pixel coordinates, and the exact image outline of a sphere.
//!
//! For a perspective camera a sphere's outline is an ellipse (the section of
//! its tangent cone by the image plane), elongated radially away from the
//! principal point; [`Outline`] gives its centre, semi-axes and orientation.
//! Ground truth reports that ellipse's centre (also its area centroid) as
//! the sphere's image centre and `sqrt(a·b)` (the equal-area circle) as its
//! image radius.

use glam::{DMat3, DVec2, DVec3};

use crate::geom::{Intrinsics, Pinhole};
use crate::scene::CameraSpec;

/// A camera ready to project; built from a [`CameraSpec`]. Its projection
/// is the spec's [`Intrinsics`] (shared with the measurement's lift); this
/// type adds the pose and the exact outline of a sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The specification.
    pub spec: CameraSpec,
    /// The intrinsics, from the spec.
    pub intrinsics: Intrinsics,
}

/// A sphere's outline in the image: an ellipse (a circle for orthographic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outline {
    /// Centre (also the area centroid), pixels.
    pub center: DVec2,
    /// Semi-major axis, pixels.
    pub semi_major: f64,
    /// Semi-minor axis, pixels.
    pub semi_minor: f64,
    /// Angle of the major axis from +u toward +v, rad.
    pub angle: f64,
    /// Half the outline's extent along u, pixels.
    pub half_width: f64,
    /// Half the outline's extent along v, pixels.
    pub half_height: f64,
}

impl Outline {
    /// Radius of the circle of equal area, `sqrt(a·b)`, pixels.
    pub(crate) fn equivalent_radius(&self) -> f64 {
        (self.semi_major * self.semi_minor).sqrt()
    }

    /// Area, pixels².
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.semi_major * self.semi_minor
    }
}

impl Camera {
    /// Builds a camera from its specification.
    pub fn new(spec: &CameraSpec) -> Camera {
        Camera {
            spec: spec.clone(),
            intrinsics: spec.intrinsics(),
        }
    }

    /// Principal point, pixels.
    pub fn principal(&self) -> DVec2 {
        self.intrinsics.principal()
    }

    /// World point (mm) → camera frame (mm).
    pub fn camera_from_world_point(&self, p_world: DVec3) -> DVec3 {
        self.spec.camera_from_world * (p_world - self.spec.position_mm)
    }

    /// Camera-frame point (mm) → pixel coordinates; `None` if it is not in
    /// front of a perspective camera.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        self.intrinsics.project(p)
    }

    /// Ray through pixel position `(u, v)`: origin (mm) and unit direction,
    /// camera frame. Orthographic rays start on the plane z = 0.
    pub fn ray(&self, u: f64, v: f64) -> (DVec3, DVec3) {
        self.intrinsics.ray(DVec2::new(u, v))
    }

    /// Unit vector from camera-frame point `p` toward the camera.
    pub(crate) fn toward_camera(&self, p: DVec3) -> DVec3 {
        self.intrinsics.toward_camera(p)
    }

    /// Exact image outline of a sphere of `radius_mm` centred at camera-frame
    /// point `center`; `None` if the sphere is not wholly in front of a
    /// perspective camera.
    pub fn outline(&self, center: DVec3, radius_mm: f64) -> Option<Outline> {
        match self.intrinsics {
            Intrinsics::Orthographic { mm_per_px, .. } => {
                let r = radius_mm / mm_per_px;
                Some(Outline {
                    center: self.project(center)?,
                    semi_major: r,
                    semi_minor: r,
                    angle: 0.0,
                    half_width: r,
                    half_height: r,
                })
            }
            Intrinsics::Pinhole(Pinhole {
                focal: f,
                pitch: p,
                principal,
            }) => {
                if -center.z <= radius_mm * (1.0 + 1e-9) {
                    return None;
                }
                // Tangent cone: (d·C)² = |d|² (|C|² − R²), i.e. dᵀ Q d = 0.
                let k = center.length_squared() - radius_mm * radius_mm;
                let q = DMat3::from_cols(center * center.x, center * center.y, center * center.z)
                    - DMat3::from_diagonal(DVec3::splat(k));
                // d = M · (u, v, 1): pixel → image-plane direction (x, y, −f).
                let m = DMat3::from_cols(
                    DVec3::new(p, 0.0, 0.0),
                    DVec3::new(0.0, -p, 0.0),
                    DVec3::new(-principal.x * p, principal.y * p, -f),
                );
                let c = m.transpose() * q * m;
                let (a, b, d) = (c.x_axis.x, c.y_axis.x, c.y_axis.y);
                let (g, h, j) = (c.z_axis.x, c.z_axis.y, c.z_axis.z);
                // Conic a u² + 2b uv + d v² + 2g u + 2h v + j = 0.
                let det = a * d - b * b;
                if det.abs() < 1e-300 {
                    return None;
                }
                let u0 = (b * h - d * g) / det;
                let v0 = (b * g - a * h) / det;
                let c0 = j + g * u0 + h * v0;
                // Eigenvalues of [[a, b], [b, d]].
                let tr = a + d;
                let disc = ((a - d) * (a - d) / 4.0 + b * b).sqrt();
                let (l1, l2) = (tr / 2.0 - disc, tr / 2.0 + disc);
                let (ax1, ax2) = ((-c0 / l1).sqrt(), (-c0 / l2).sqrt());
                let (semi_major, semi_minor, lmin) = if ax1 >= ax2 {
                    (ax1, ax2, l1)
                } else {
                    (ax2, ax1, l2)
                };
                // Eigenvector of the smaller |λ| (major axis).
                let angle = if b.abs() < 1e-300 {
                    if (a - lmin).abs() < (d - lmin).abs() {
                        0.0
                    } else {
                        std::f64::consts::FRAC_PI_2
                    }
                } else {
                    (lmin - a).atan2(b)
                };
                Some(Outline {
                    center: DVec2::new(u0, v0),
                    semi_major,
                    semi_minor,
                    angle,
                    half_width: (-c0 * d / det).sqrt(),
                    half_height: (-c0 * a / det).sqrt(),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec2, DVec3};

    use crate::scene::{CameraSpec, Projection};

    use super::Camera;

    fn spec(projection: Projection) -> CameraSpec {
        CameraSpec {
            projection,
            width: 300,
            height: 200,
            position_mm: DVec3::ZERO,
            camera_from_world: DQuat::IDENTITY,
            fps: 100.0,
            exposure_s: 0.0,
            frames: 1,
            dropped: Vec::new(),
        }
    }

    #[test]
    fn perspective_outline_touches_tangent_rays() {
        let cam = Camera::new(&spec(Projection::Perspective {
            focal_length_mm: 25.0,
            pixel_pitch_mm: 0.01,
        }));
        let c = DVec3::new(30.0, -12.0, -200.0);
        let r = 10.0;
        let o = cam.outline(c, r).unwrap();
        assert!(o.semi_major > o.semi_minor);
        // Points on the ellipse produce rays tangent to the sphere.
        for i in 0..16 {
            let t = i as f64 * std::f64::consts::TAU / 16.0;
            let (ca, sa) = (o.angle.cos(), o.angle.sin());
            let (x, y) = (o.semi_major * t.cos(), o.semi_minor * t.sin());
            let uv = o.center + DVec2::new(x * ca - y * sa, x * sa + y * ca);
            let (_, d) = cam.ray(uv.x, uv.y);
            let dist = (c - d * c.dot(d)).length();
            assert!((dist - r).abs() < 1e-6, "point {i}: distance {dist}");
        }
    }
}

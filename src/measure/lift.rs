//! Lift (Lin & Yang §2.2): a pixel on a sphere's image → a point on the
//! sphere, as a unit vector from its centre in the camera frame.
//!
//! The paper's orthographic lift: `x' = x − X`, `y' = −(y − Y)` (image v
//! points down, camera y up), `z' = sqrt(R² − x'² − y'²)`, clamped to 0 at
//! the limb. The paper's text writes the uncentred `x, y` inside the root;
//! that cannot be meant (z' would depend on where the sphere sits in the
//! image), so we use the centred `x', y'`.
//!
//! With known pinhole intrinsics, [`Lifter::Pinhole`] back-projects instead:
//! the pixel's ray meets a unit sphere placed on the tangent cone's axis at
//! the distance its angular radius implies. The cone comes either from the
//! fitted circle (the rays to its radial extremes: exact for a whole outline
//! near the axis, but a circle fitted to an elliptical outline, worse to a
//! part of one cut by the frame edge, is not the outline), or, better, from
//! the limb points themselves: [`fit_cone`] finds the axis and half-angle
//! whose cone the limb rays are tangent to, by least squares on the angles.
//! A [`SphereLift`] is the lift prepared for one sphere in one frame.

use glam::{DVec2, DVec3};

use crate::geom::Pinhole;

use super::sphere::{Circle, LimbPoints};

/// How pixels are lifted onto the sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lifter {
    /// The paper's orthographic lift (exact for a telecentric lens).
    Orthographic,
    /// Exact back-projection through a pinhole camera.
    Pinhole(Pinhole),
}

/// A sphere's tangent cone seen from a pinhole camera's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// Unit vector from the camera centre toward the sphere centre, camera
    /// frame (x right, y up, z toward the viewer, so z < 0 in front).
    pub axis: DVec3,
    /// Half-angle of the cone (the sphere's angular radius), radians.
    pub half_angle: f64,
}

/// The lift prepared for one sphere in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SphereLift {
    /// The paper's orthographic lift about an image circle.
    Orthographic {
        /// Centre, pixels.
        center: DVec2,
        /// Radius, pixels.
        radius: f64,
    },
    /// Back-projection onto the unit sphere centred at `center` (the
    /// cone's axis over the sine of its half-angle, in sphere radii).
    Pinhole {
        /// The camera.
        camera: Pinhole,
        /// Sphere centre from the camera centre, sphere radii.
        center: DVec3,
    },
}

impl Lifter {
    /// The tangent cone implied by a fitted circle (pinhole only): the
    /// outline's radial extremes are symmetric about the cone's axis, so
    /// their rays give its direction and half-angle (the outline centre
    /// itself is not the centre's projection under perspective).
    pub(crate) fn cone_of_circle(&self, circle: &Circle) -> Option<Cone> {
        let Lifter::Pinhole(camera) = *self else {
            return None;
        };
        let radial = (circle.center - camera.principal)
            .try_normalize()
            .unwrap_or(DVec2::X);
        let near = camera.ray(circle.center - radial * circle.radius);
        let far = camera.ray(circle.center + radial * circle.radius);
        Some(Cone {
            axis: (near + far).normalize(),
            half_angle: 0.5 * crate::geom::angle_between(near, far),
        })
    }

    /// The lift for a sphere seen as `circle`.
    pub fn for_circle(&self, circle: &Circle) -> SphereLift {
        match self.cone_of_circle(circle) {
            Some(cone) => self.for_cone(&cone).unwrap_or(SphereLift::Orthographic {
                center: circle.center,
                radius: circle.radius,
            }),
            None => SphereLift::Orthographic {
                center: circle.center,
                radius: circle.radius,
            },
        }
    }

    /// The lift for a sphere whose tangent cone is known (pinhole only).
    pub(crate) fn for_cone(&self, cone: &Cone) -> Option<SphereLift> {
        let Lifter::Pinhole(camera) = *self else {
            return None;
        };
        let s = cone.half_angle.sin();
        (s > 1e-9 && cone.axis.is_finite()).then(|| SphereLift::Pinhole {
            camera,
            center: cone.axis / s,
        })
    }

    /// Unit vector from the sphere centre to the surface point seen at pixel
    /// `uv`, camera frame (x right, y up, z toward the camera).
    pub fn direction(&self, circle: &Circle, uv: DVec2) -> DVec3 {
        self.for_circle(circle).direction(uv)
    }
}

impl SphereLift {
    /// Unit vector from the sphere centre to the surface point seen at pixel
    /// `uv`, camera frame (x right, y up, z toward the camera).
    pub fn direction(&self, uv: DVec2) -> DVec3 {
        match *self {
            SphereLift::Orthographic { center, radius } => {
                let x = uv.x - center.x;
                let y = -(uv.y - center.y);
                let z = (radius * radius - x * x - y * y).max(0.0).sqrt();
                DVec3::new(x, y, z).normalize_or_zero()
            }
            SphereLift::Pinhole { camera, center } => {
                let d = camera.ray(uv);
                let b = d.dot(center);
                let disc = b * b - (center.length_squared() - 1.0);
                // Beyond the limb (fit error), take the tangent point.
                let t = b - disc.max(0.0).sqrt();
                (d * t - center).normalize_or_zero()
            }
        }
    }
}

impl SphereLift {
    /// The angle between the direction toward the camera and the limb, rad:
    /// a right angle for the orthographic lift, less through a pinhole
    /// (which sees less than a hemisphere).
    pub fn horizon(&self) -> f64 {
        match *self {
            SphereLift::Orthographic { .. } => std::f64::consts::FRAC_PI_2,
            SphereLift::Pinhole { center, .. } => (1.0 / center.length().max(1.0)).acos(),
        }
    }

    /// The pixel where the surface point in direction `d` (unit vector from
    /// the sphere centre, camera frame) is seen: the inverse of
    /// [`direction`](Self::direction) on the visible side. `None` behind a
    /// pinhole camera.
    pub fn project(&self, d: DVec3) -> Option<DVec2> {
        match *self {
            SphereLift::Orthographic { center, radius } => {
                Some(center + DVec2::new(d.x, -d.y) * radius)
            }
            SphereLift::Pinhole { camera, center } => camera.project(center + d),
        }
    }
}

/// The tangent cone of the limb rays: axis and half-angle minimising
/// Σ (angle(ray_i, axis) − half-angle)² (Gauss–Newton from `start`, the
/// axis moved in the plane perpendicular to it). `None` with fewer than 6
/// points or if the fit does not settle.
pub fn fit_cone(rays: &[DVec3], start: &Cone) -> Option<Cone> {
    fit_cone_weighted(rays, &vec![1.0; rays.len()], start)
}

/// [`fit_cone`] minimising Σ wᵢ (angle(rayᵢ, axis) − half-angle)² (one
/// positive weight per ray).
pub fn fit_cone_weighted(rays: &[DVec3], w: &[f64], start: &Cone) -> Option<Cone> {
    if rays.len() < 6 || w.len() != rays.len() {
        return None;
    }
    let (mut axis, mut alpha) = (start.axis.normalize(), start.half_angle);
    for _ in 0..10 {
        // Tangent basis at the axis; a step (p, q) moves it to
        // normalize(axis + p·e1 + q·e2), for which d angle_i/dp = −(ray_i·e1)/sin angle_i.
        let e1 = axis.any_orthonormal_vector();
        let e2 = axis.cross(e1);
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtr = nalgebra::Vector3::<f64>::zeros();
        for (r, &wi) in rays.iter().zip(w) {
            let cos = r.dot(axis).clamp(-1.0, 1.0);
            let ang = cos.acos();
            let sin = ang.sin().max(1e-9);
            let j = nalgebra::Vector3::new(-r.dot(e1) / sin, -r.dot(e2) / sin, -1.0);
            let res = ang - alpha;
            jtj += j * j.transpose() * wi;
            jtr += j * (wi * res);
        }
        let delta = jtj.lu().solve(&(-jtr))?;
        axis = (axis + e1 * delta[0] + e2 * delta[1]).normalize();
        alpha += delta[2];
        if !(alpha > 0.0 && alpha < std::f64::consts::FRAC_PI_2 && axis.is_finite()) {
            return None;
        }
        if delta.norm() < 1e-12 {
            break;
        }
    }
    Some(Cone {
        axis,
        half_angle: alpha,
    })
}

/// [`fit_cone_weighted`] on limb points in pixels (weighted as the
/// outline fit weighs them), through the pinhole `lifter`, starting from
/// the cone of `circle`.
pub(crate) fn fit_cone_to_limb(
    lifter: &Lifter,
    circle: &Circle,
    limb: &LimbPoints,
) -> Option<Cone> {
    let Lifter::Pinhole(camera) = *lifter else {
        return None;
    };
    let start = lifter.cone_of_circle(circle)?;
    let rays: Vec<DVec3> = limb.pts.iter().map(|p| camera.ray(*p)).collect();
    fit_cone_weighted(&rays, &limb.weight, &start)
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use crate::geom::Pinhole;
    use crate::measure::sphere::{Circle, LimbPoints};

    use super::{Lifter, fit_cone_to_limb};

    fn circle() -> Circle {
        Circle::given(DVec2::new(100.0, 80.0), 50.0)
    }

    #[test]
    fn orthographic_lift_uses_centred_coordinates() {
        let d = Lifter::Orthographic.direction(&circle(), DVec2::new(130.0, 40.0));
        // x' = 30, y' = 40, z' = sqrt(2500 − 900 − 1600) = 0.
        assert!((d - DVec3::new(0.6, 0.8, 0.0)).length() < 1e-12);
        let c = Lifter::Orthographic.direction(&circle(), DVec2::new(100.0, 80.0));
        assert!((c - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn cone_fit_recovers_a_sphere_from_part_of_its_limb() {
        // A sphere of radius 15 at (18, −9, −150) seen through f = 1600 px:
        // its tangent rays over a quarter of the limb only.
        let (f, cx, cy) = (1600.0, 239.5, 179.5);
        let centre = DVec3::new(18.0, -9.0, -150.0);
        let axis = centre.normalize();
        let alpha = (15.0 / centre.length()).asin();
        let e1 = axis.any_orthonormal_vector();
        let e2 = axis.cross(e1);
        let limb: Vec<DVec2> = (0..80)
            .map(|i| {
                let t = i as f64 / 80.0 * std::f64::consts::FRAC_PI_2;
                let r = axis * alpha.cos() + (e1 * t.cos() + e2 * t.sin()) * alpha.sin();
                DVec2::new(cx + f * r.x / -r.z, cy - f * r.y / -r.z)
            })
            .collect();
        let l = Lifter::Pinhole(Pinhole::from_focal_px(f, DVec2::new(cx, cy)));
        // Start from a poor circle: 3 px off and 150 px for 160.
        let guess = Circle::given(
            DVec2::new(cx + f * 18.0 / 150.0 + 3.0, cy + f * 9.0 / 150.0 - 2.0),
            150.0,
        );
        let limb = LimbPoints {
            weight: vec![1.0; limb.len()],
            pts: limb,
        };
        let cone = fit_cone_to_limb(&l, &guess, &limb).unwrap();
        assert!(
            crate::geom::angle_between(cone.axis, axis) < 1e-9,
            "{cone:?}"
        );
        assert!((cone.half_angle - alpha).abs() < 1e-9, "{cone:?}");
        // The lift puts the limb rays on the sphere's silhouette (z' = 0 in
        // the frame of the viewing ray) and the centre ray facing the camera.
        let lift = l.for_cone(&cone).unwrap();
        let c_px = DVec2::new(cx + f * 18.0 / 150.0, cy + f * 9.0 / 150.0);
        let d = lift.direction(c_px);
        assert!(crate::geom::angle_between(d, -axis) < 1e-6, "{d:?}");
    }

    #[test]
    fn pinhole_lift_of_the_centre_faces_the_camera() {
        let l = Lifter::Pinhole(Pinhole::from_focal_px(1000.0, DVec2::new(100.0, 80.0)));
        let d = l.direction(&circle(), DVec2::new(100.0, 80.0));
        assert!((d - DVec3::Z).length() < 1e-9, "{d:?}");
    }
}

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
//! the pixel's ray meets a unit sphere placed on the tangent cone's axis (from
//! the rays to the outline's radial extremes) at the distance its angular
//! radius implies. Exact for the true outline; our circle fit to the
//! elliptical outline makes it approximate far off axis.

use glam::{DVec2, DVec3};

use super::sphere::Circle;

/// How pixels are lifted onto the sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lifter {
    /// The paper's orthographic lift (exact for a telecentric lens).
    Orthographic,
    /// Exact back-projection through a pinhole camera.
    Pinhole {
        /// Focal length in pixels (focal length / pixel pitch).
        focal_px: f64,
        /// Principal point u, pixels.
        cx: f64,
        /// Principal point v, pixels.
        cy: f64,
    },
}

impl Lifter {
    /// Unit vector from the sphere centre to the surface point seen at pixel
    /// `uv`, camera frame (x right, y up, z toward the camera).
    pub fn direction(&self, circle: &Circle, uv: DVec2) -> DVec3 {
        match *self {
            Lifter::Orthographic => {
                let x = uv.x - circle.center.x;
                let y = -(uv.y - circle.center.y);
                let r = circle.radius;
                let z = (r * r - x * x - y * y).max(0.0).sqrt();
                DVec3::new(x, y, z).normalize_or_zero()
            }
            Lifter::Pinhole { focal_px, cx, cy } => {
                let ray = |p: DVec2| DVec3::new(p.x - cx, -(p.y - cy), -focal_px).normalize();
                // The outline's radial extremes are symmetric about the
                // tangent cone's axis: their rays give the centre direction
                // and the angular radius (the outline centre itself is not
                // the centre's projection under perspective).
                let radial = (circle.center - DVec2::new(cx, cy))
                    .try_normalize()
                    .unwrap_or(DVec2::X);
                let (near, far) = (
                    ray(circle.center - radial * circle.radius),
                    ray(circle.center + radial * circle.radius),
                );
                let c_dir = (near + far).normalize();
                let alpha = 0.5 * crate::geom::angle_between(near, far);
                let c = c_dir / alpha.sin();
                let d = ray(uv);
                let b = d.dot(c);
                let disc = b * b - (c.length_squared() - 1.0);
                // Beyond the limb (fit error), take the tangent point.
                let t = b - disc.max(0.0).sqrt();
                (d * t - c).normalize_or_zero()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle() -> Circle {
        Circle {
            center: DVec2::new(100.0, 80.0),
            radius: 50.0,
            support: 1.0,
            rms: 0.0,
        }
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
    fn pinhole_lift_of_the_centre_faces_the_camera() {
        let l = Lifter::Pinhole {
            focal_px: 1000.0,
            cx: 100.0,
            cy: 80.0,
        };
        let d = l.direction(&circle(), DVec2::new(100.0, 80.0));
        assert!((d - DVec3::Z).length() < 1e-9, "{d:?}");
    }
}

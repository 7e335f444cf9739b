//! Exact ground truth of a rendered frame, from the scene's geometry alone.
//!
//! Takes a scene, its camera and a frame index, gives one [`SphereTruth`] per
//! sphere and one [`StickerTruth`] per sticker, at the frame's time (the
//! middle of its exposure), plus their CSV forms (`truth.csv`,
//! `stickers.csv`). The measurement's CSV reuses the sphere columns' names.
//!
//! Sticker visibility is integrated over 512 equal-area points on each cap: a
//! point counts when it faces the camera, no other sphere hides it, and it
//! projects inside the image. The projected centroid weights each visible
//! point by its image-area element (`cos θ` for orthographic, `cos θ / (d² cos³ φ)`
//! for perspective, θ the surface tilt, d the distance, φ the ray's angle
//! off the optical axis): it is what a perfect segmentation's 2D pixel mean
//! would give.

use glam::{DQuat, DVec2, DVec3};

use crate::render::camera::{Camera, Outline};
use crate::scene::{Projection, Scene};

/// Points per sticker cap for visibility and centroid integration.
pub const CAP_SAMPLES: usize = 512;

/// Truth for one sphere in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereTruth {
    /// Frame index.
    pub frame: u32,
    /// Sphere index in the scene.
    pub sphere: usize,
    /// Time the truth holds at, s: the middle of the exposure.
    pub time_s: f64,
    /// The frame's time as a camera counts it, s: frame / fps (the start
    /// of its exposure), the `time_s` of every table.
    pub frame_time_s: f64,
    /// Image outline; `None` when the sphere is not wholly in front of a
    /// perspective camera.
    pub outline: Option<Outline>,
    /// Centre in the camera frame, mm.
    pub center_mm: DVec3,
    /// Projection of the centre point, pixels (differs from the outline
    /// centre under perspective).
    pub projected_center_px: Option<DVec2>,
    /// Angular velocity, rad/s, camera frame.
    pub omega: DVec3,
    /// Orientation `camera_from_body`.
    pub camera_from_body: DQuat,
}

/// Truth for one sticker in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct StickerTruth {
    /// Frame index.
    pub frame: u32,
    /// Sphere index.
    pub sphere: usize,
    /// Sticker index on its sphere.
    pub sticker: usize,
    /// Sticker group (`[[spheres.stickers]]` index).
    pub group: usize,
    /// Unit direction of the cap centre, camera frame.
    pub direction: DVec3,
    /// Fraction of the cap's area that is visible, 0–1.
    pub visible_fraction: f64,
    /// Area-weighted centroid of the visible part in the image, pixels.
    pub centroid_px: Option<DVec2>,
    /// Projection of the cap centre point, when it is visible, pixels.
    pub center_px: Option<DVec2>,
}

/// Header of `truth.csv`.
pub const TRUTH_HEADER: &str = "frame,sphere,time_s,mid_exposure_s,center_x_px,center_y_px,radius_px,omega_x,omega_y,omega_z,omega_rad_s,qw,qx,qy,qz,center_x_mm,center_y_mm,center_z_mm,proj_center_x_px,proj_center_y_px,ellipse_a_px,ellipse_b_px,ellipse_angle_deg";

/// Header of `stickers.csv`.
pub const STICKER_HEADER: &str = "frame,sphere,sticker,group,dir_x,dir_y,dir_z,visible_fraction,centroid_x_px,centroid_y_px,center_x_px,center_y_px";

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.6}")).unwrap_or_default()
}

impl SphereTruth {
    /// Image radius, pixels: the equal-area radius `sqrt(a·b)` of the outline.
    pub fn radius_px(&self) -> Option<f64> {
        self.outline.map(|o| o.equivalent_radius())
    }

    /// One `truth.csv` row (no newline).
    pub fn csv_row(&self) -> String {
        let o = self.outline;
        let q = self.camera_from_body;
        format!(
            "{},{},{:.9},{:.9},{},{},{},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.6},{:.6},{:.6},{},{},{},{},{}",
            self.frame,
            self.sphere,
            self.frame_time_s,
            self.time_s,
            opt(o.map(|o| o.center.x)),
            opt(o.map(|o| o.center.y)),
            opt(self.radius_px()),
            self.omega.x,
            self.omega.y,
            self.omega.z,
            self.omega.length(),
            q.w,
            q.x,
            q.y,
            q.z,
            self.center_mm.x,
            self.center_mm.y,
            self.center_mm.z,
            opt(self.projected_center_px.map(|p| p.x)),
            opt(self.projected_center_px.map(|p| p.y)),
            opt(o.map(|o| o.semi_major)),
            opt(o.map(|o| o.semi_minor)),
            opt(o.map(|o| o.angle.to_degrees())),
        )
    }
}

impl StickerTruth {
    /// One `stickers.csv` row (no newline).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{:.9},{:.9},{:.9},{:.4},{},{},{},{}",
            self.frame,
            self.sphere,
            self.sticker,
            self.group,
            self.direction.x,
            self.direction.y,
            self.direction.z,
            self.visible_fraction,
            opt(self.centroid_px.map(|p| p.x)),
            opt(self.centroid_px.map(|p| p.y)),
            opt(self.center_px.map(|p| p.x)),
            opt(self.center_px.map(|p| p.y)),
        )
    }
}

/// Whether the segment from camera-frame point `p` toward the camera is
/// blocked by sphere (`c`, `r`).
fn blocks(cam: &Camera, p: DVec3, c: DVec3, r: f64) -> bool {
    let (o, d, tmax) = match cam.spec.projection {
        Projection::Orthographic { .. } => (p, DVec3::Z, f64::INFINITY),
        Projection::Perspective { .. } => {
            let len = p.length();
            (p, -p / len, len)
        }
    };
    let oc = o - c;
    let b = oc.dot(d);
    let l = oc - d * b;
    let disc = r * r - l.length_squared();
    if disc <= 0.0 {
        return false;
    }
    let t = -b - disc.sqrt();
    t > 1e-9 && t < tmax
}

/// Ground truth of the spheres alone in frame `index` (no sticker
/// integration; what the sweep's comparison needs).
pub fn sphere_truth(scene: &Scene, cam: &Camera, index: u32) -> Vec<SphereTruth> {
    let t = scene.camera.frame_time_s(index);
    let rot = scene.camera.camera_from_world;
    scene
        .spheres
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let c = cam.camera_from_world_point(s.motion.position(t));
            SphereTruth {
                frame: index,
                sphere: i,
                time_s: t,
                frame_time_s: scene.camera.frame_start_s(index),
                outline: cam.outline(c, s.radius_mm),
                center_mm: c,
                projected_center_px: cam.project(c),
                omega: scene.omega_camera(i, t),
                camera_from_body: (rot * s.motion.orientation(t)).normalize(),
            }
        })
        .collect()
}

/// Ground truth of frame `index`.
pub fn frame_truth(
    scene: &Scene,
    cam: &Camera,
    index: u32,
) -> (Vec<SphereTruth>, Vec<StickerTruth>) {
    let spheres = sphere_truth(scene, cam, index);
    let centers: Vec<DVec3> = spheres.iter().map(|s| s.center_mm).collect();
    let mut stickers = Vec::new();
    let (w, h) = (scene.camera.width as f64, scene.camera.height as f64);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for (i, s) in scene.spheres.iter().enumerate() {
        let c = centers[i];
        let camera_from_body = spheres[i].camera_from_body;
        for (k, st) in s.stickers.iter().enumerate() {
            let dir = camera_from_body * st.direction;
            // An orthonormal frame (e1, e2, dir) around the cap centre.
            let e1 = dir.any_orthonormal_vector();
            let e2 = dir.cross(e1);
            let cos_b = st.angular_radius.cos();
            let (mut seen, mut wsum, mut acc) = (0usize, 0.0, DVec2::ZERO);
            for j in 0..CAP_SAMPLES {
                let ca = 1.0 - (1.0 - cos_b) * (j as f64 + 0.5) / CAP_SAMPLES as f64;
                let sa = (1.0 - ca * ca).max(0.0).sqrt();
                let phi = golden * j as f64;
                let n = dir * ca + (e1 * phi.cos() + e2 * phi.sin()) * sa;
                let p = c + n * s.radius_mm;
                let to_cam = cam.toward_camera(p);
                let facing = n.dot(to_cam);
                if facing <= 0.0 {
                    continue;
                }
                if (0..centers.len())
                    .any(|o| o != i && blocks(cam, p, centers[o], scene.spheres[o].radius_mm))
                {
                    continue;
                }
                let Some(uv) = cam.project(p) else { continue };
                if uv.x < -0.5 || uv.y < -0.5 || uv.x > w - 0.5 || uv.y > h - 0.5 {
                    continue;
                }
                let weight = match scene.camera.projection {
                    Projection::Orthographic { .. } => facing,
                    Projection::Perspective { .. } => {
                        let cos_phi = to_cam.z.abs().max(1e-9);
                        facing / (p.length_squared() * cos_phi.powi(3))
                    }
                };
                seen += 1;
                wsum += weight;
                acc += uv * weight;
            }
            let centre_point = c + dir * s.radius_mm;
            let centre_visible = dir.dot(cam.toward_camera(centre_point)) > 0.0
                && !(0..centers.len()).any(|o| {
                    o != i && blocks(cam, centre_point, centers[o], scene.spheres[o].radius_mm)
                });
            stickers.push(StickerTruth {
                frame: index,
                sphere: i,
                sticker: k,
                group: st.group,
                direction: dir,
                visible_fraction: seen as f64 / CAP_SAMPLES as f64,
                centroid_px: (wsum > 0.0).then(|| acc / wsum),
                center_px: if centre_visible {
                    cam.project(centre_point)
                } else {
                    None
                },
            });
        }
    }
    (spheres, stickers)
}

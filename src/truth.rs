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
pub(crate) const CAP_SAMPLES: usize = 512;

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

/// One `truth.csv` row (one struct, one header: [`TRUTH_HEADER`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthRow {
    /// Frame number.
    pub frame: u32,
    /// Scene sphere.
    pub sphere: usize,
    /// The frame's time, frame / fps, s.
    pub time_s: f64,
    /// When the values hold: the middle of the exposure, s.
    pub mid_exposure_s: f64,
    /// Outline centre, px: the x component.
    pub center_x_px: Option<f64>,
    /// Outline centre, px: the y component.
    pub center_y_px: Option<f64>,
    /// Equal-area radius of the outline, px.
    pub radius_px: Option<f64>,
    /// ω, rad/s, camera frame: the x component.
    pub omega_x: f64,
    /// ω, rad/s, camera frame: the y component.
    pub omega_y: f64,
    /// ω, rad/s, camera frame: the z component.
    pub omega_z: f64,
    /// |ω|, rad/s.
    pub omega_rad_s: f64,
    /// `camera_from_body`, scalar first: the quaternion's w (scalar) part.
    pub qw: f64,
    /// `camera_from_body`, scalar first: the quaternion's x part.
    pub qx: f64,
    /// `camera_from_body`, scalar first: the quaternion's y part.
    pub qy: f64,
    /// `camera_from_body`, scalar first: the quaternion's z part.
    pub qz: f64,
    /// Centre, camera frame, mm: the x component.
    pub center_x_mm: f64,
    /// Centre, camera frame, mm: the y component.
    pub center_y_mm: f64,
    /// Centre, camera frame, mm: the z component.
    pub center_z_mm: f64,
    /// Projection of the centre point, px: the x component.
    pub proj_center_x_px: Option<f64>,
    /// Projection of the centre point, px: the y component.
    pub proj_center_y_px: Option<f64>,
    /// Outline semi-axes, px, and the major axis's angle, degrees.
    pub ellipse_a_px: Option<f64>,
    /// Outline semi-minor axis, px.
    pub ellipse_b_px: Option<f64>,
    /// Angle of the outline's major axis from the image x axis, degrees.
    pub ellipse_angle_deg: Option<f64>,
}

/// One `stickers.csv` row ([`STICKER_HEADER`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StickerRow {
    /// Frame number.
    pub frame: u32,
    /// Scene sphere.
    pub sphere: usize,
    /// Sticker on that sphere.
    pub sticker: usize,
    /// Its `[[spheres.stickers]]` group.
    pub group: usize,
    /// Direction of its centre, camera frame: the x component.
    pub dir_x: f64,
    /// Direction of its centre, camera frame: the y component.
    pub dir_y: f64,
    /// Direction of its centre, camera frame: the z component.
    pub dir_z: f64,
    /// Share of its area visible, 0–1.
    pub visible_fraction: f64,
    /// Centroid of its visible image, px: the x component.
    pub centroid_x_px: Option<f64>,
    /// Centroid of its visible image, px: the y component.
    pub centroid_y_px: Option<f64>,
    /// Projection of its centre when visible, px: the x component.
    pub center_x_px: Option<f64>,
    /// Projection of its centre when visible, px: the y component.
    pub center_y_px: Option<f64>,
}

fn round(x: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (x * k).round() / k
}

/// A row of a serde struct as one CSV line (no newline).
fn line<T: serde::Serialize>(row: &T) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let _ = w.serialize(row);
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default())
        .trim_end()
        .to_string()
}

impl SphereTruth {
    /// Image radius, pixels: the equal-area radius `sqrt(a·b)` of the outline.
    pub fn radius_px(&self) -> Option<f64> {
        self.outline.map(|o| o.equivalent_radius())
    }

    /// The `truth.csv` row.
    pub fn row(&self) -> TruthRow {
        let o = self.outline;
        let q = self.camera_from_body;
        let (r6, r9) = (|x: f64| round(x, 6), |x: f64| round(x, 9));
        TruthRow {
            frame: self.frame,
            sphere: self.sphere,
            time_s: r9(self.frame_time_s),
            mid_exposure_s: r9(self.time_s),
            center_x_px: o.map(|o| r6(o.center.x)),
            center_y_px: o.map(|o| r6(o.center.y)),
            radius_px: self.radius_px().map(r6),
            omega_x: r9(self.omega.x),
            omega_y: r9(self.omega.y),
            omega_z: r9(self.omega.z),
            omega_rad_s: r9(self.omega.length()),
            qw: r9(q.w),
            qx: r9(q.x),
            qy: r9(q.y),
            qz: r9(q.z),
            center_x_mm: r6(self.center_mm.x),
            center_y_mm: r6(self.center_mm.y),
            center_z_mm: r6(self.center_mm.z),
            proj_center_x_px: self.projected_center_px.map(|p| r6(p.x)),
            proj_center_y_px: self.projected_center_px.map(|p| r6(p.y)),
            ellipse_a_px: o.map(|o| r6(o.semi_major)),
            ellipse_b_px: o.map(|o| r6(o.semi_minor)),
            ellipse_angle_deg: o.map(|o| r6(o.angle.to_degrees())),
        }
    }

    /// One `truth.csv` line (no newline).
    pub fn csv_row(&self) -> String {
        line(&self.row())
    }
}

impl StickerTruth {
    /// The `stickers.csv` row.
    pub fn row(&self) -> StickerRow {
        let r6 = |x: f64| round(x, 6);
        StickerRow {
            frame: self.frame,
            sphere: self.sphere,
            sticker: self.sticker,
            group: self.group,
            dir_x: round(self.direction.x, 9),
            dir_y: round(self.direction.y, 9),
            dir_z: round(self.direction.z, 9),
            visible_fraction: round(self.visible_fraction, 4),
            centroid_x_px: self.centroid_px.map(|p| r6(p.x)),
            centroid_y_px: self.centroid_px.map(|p| r6(p.y)),
            center_x_px: self.center_px.map(|p| r6(p.x)),
            center_y_px: self.center_px.map(|p| r6(p.y)),
        }
    }

    /// One `stickers.csv` line (no newline).
    pub fn csv_row(&self) -> String {
        line(&self.row())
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
pub(crate) fn sphere_truth(scene: &Scene, cam: &Camera, index: u32) -> Vec<SphereTruth> {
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

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::{STICKER_HEADER, SphereTruth, StickerTruth, TRUTH_HEADER};

    #[test]
    fn headers_are_the_row_structs() {
        let header = |row: &dyn Fn(&mut csv::Writer<Vec<u8>>)| {
            let mut w = csv::Writer::from_writer(Vec::new());
            row(&mut w);
            String::from_utf8(w.into_inner().unwrap())
                .unwrap()
                .lines()
                .next()
                .unwrap()
                .to_string()
        };
        let t = SphereTruth {
            frame: 3,
            sphere: 0,
            time_s: 0.0035,
            frame_time_s: 0.003,
            outline: None,
            center_mm: DVec3::ZERO,
            projected_center_px: None,
            omega: DVec3::Z,
            camera_from_body: DQuat::IDENTITY,
        };
        assert_eq!(header(&|w| w.serialize(t.row()).unwrap()), TRUTH_HEADER);
        // Integers stay integers; missing values are empty.
        assert!(
            t.csv_row()
                .starts_with("3,0,0.003,0.0035,,,,0.0,0.0,1.0,1.0,1.0,"),
            "{}",
            t.csv_row()
        );
        let k = StickerTruth {
            frame: 3,
            sphere: 0,
            sticker: 2,
            group: 0,
            direction: DVec3::X,
            visible_fraction: 0.5,
            centroid_px: None,
            center_px: None,
        };
        assert_eq!(header(&|w| w.serialize(k.row()).unwrap()), STICKER_HEADER);
    }
}

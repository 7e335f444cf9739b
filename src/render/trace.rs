//! Ray tracing one frame into linear radiance.
//!
//! Takes a scene and a frame index, gives a `width × height` buffer of
//! linear RGB radiance (before the sensor). Per frame, every sphere's pose is
//! evaluated once per time sample (camera frame, f32); each pixel then
//! traces `n × n` stratified, jittered sub-pixel rays for each time sample
//! (motion blur is just sampling over time, as in pbrt) against the spheres
//! whose screen bounding box covers it. Stickers are spherical caps on the
//! surface, so their foreshortening near the limb comes from the geometry.
//!
//! Sampling is adaptive by default (`sensor.adaptive_sampling`): a pixel
//! whose footprint lies wholly inside one surface region — no limb, no
//! sticker edge, no other sphere's outline, and a texture coarser than the
//! footprint — is shaded once at its centre, since the mean of smooth
//! shading over the pixel equals its centre value to second order; every
//! other pixel gets all `n × n` stratified samples. The classification is
//! conservative (footprint = the pixel's half-diagonal, grown by the
//! surface's tilt), and a test bounds the difference from full sampling.
//! Rows are traced in parallel; every random number comes from a hash of
//! (seed, frame, pixel, sample), so any thread count gives the same bytes.

use glam::{Mat3A, Vec3A};
use rayon::prelude::*;

use crate::geom::Intrinsics;
use crate::scene::{Scene, Texture};

use super::bumps::BumpField;
use super::camera::Camera;
use super::shading::{CamLight, Surface, shade, texture_factor};

/// One sphere at one time sample, camera frame.
#[derive(Debug, Clone, Copy)]
struct Pose {
    center: Vec3A,
    body_from_camera: Mat3A,
}

/// Per-sphere data that does not change within a frame.
#[derive(Debug, Clone)]
struct SphereKit {
    radius: f32,
    r2: f32,
    albedo: Vec3A,
    texture: Texture,
    specular: f32,
    shininess: f32,
    /// Normal field of a bumpy surface.
    bumps: Option<BumpField>,
    /// (direction body frame, cos of angular radius, colour).
    stickers: Vec<(Vec3A, f32, Vec3A)>,
    /// (cos, sin) of each sticker's angular radius, for edge tests.
    sticker_cs: Vec<(f32, f32)>,
    /// Screen box [u0, u1] × [v0, v1] (inclusive pixel indices) over the exposure.
    bbox: Option<(u32, u32, u32, u32)>,
    poses: Vec<Pose>,
}

/// The camera's [`Intrinsics`] in f32 for the per-pixel loop: the same
/// formulas as [`Intrinsics::ray`] (kept apart because the tracer works in
/// f32 and a round trip through f64 per sample would cost time and change
/// every rendered byte). A test holds the two to 1e-5 of a pixel.
#[derive(Debug, Clone, Copy)]
enum Lens {
    Orthographic { mm_per_px: f32 },
    Pinhole { focal: f32, pitch: f32 },
}

/// Everything the per-pixel loop needs for one frame (see [`prepare`]).
pub struct FrameKit {
    width: u32,
    lens: Lens,
    cx: f32,
    cy: f32,
    spheres: Vec<SphereKit>,
    lights: Vec<CamLight>,
    ambient: Vec3A,
    background: Vec3A,
    /// Wall: point, normal, albedo, texture (camera frame).
    wall: Option<(Vec3A, Vec3A, Vec3A, Texture)>,
    n: u32,
    adaptive: bool,
    time_samples: u32,
    seed: u64,
    frame: u32,
}

/// Time of sample `j` of `m` within frame `index`'s exposure, s: the centres
/// of `m` equal strata, so one sample sits at mid-exposure.
pub(crate) fn sample_time(scene: &Scene, index: u32, j: u32, m: u32) -> f64 {
    scene.camera.frame_start_s(index) + scene.camera.exposure_s * (j as f64 + 0.5) / m as f64
}

/// Evaluates every sphere's pose at each time sample of frame `index` and
/// gathers what tracing its rows needs.
pub fn prepare(scene: &Scene, cam: &Camera, index: u32) -> FrameKit {
    let m = scene.sensor.time_samples;
    let rot = scene.camera.camera_from_world;
    let spheres = scene
        .spheres
        .iter()
        .map(|s| sphere_kit(scene, cam, s, index))
        .collect();
    let lens = match cam.intrinsics {
        Intrinsics::Orthographic { mm_per_px, .. } => Lens::Orthographic {
            mm_per_px: mm_per_px as f32,
        },
        Intrinsics::Pinhole(p) => Lens::Pinhole {
            focal: p.focal as f32,
            pitch: p.pitch as f32,
        },
    };
    let principal = cam.principal();
    let wall = scene.background.wall.as_ref().map(|wl| {
        (
            Vec3A::from(cam.camera_from_world_point(wl.point_mm).as_vec3()),
            Vec3A::from((rot * wl.normal).as_vec3()),
            Vec3A::from(wl.color.as_vec3()),
            wl.texture,
        )
    });
    FrameKit {
        width: scene.camera.width,
        lens,
        cx: principal.x as f32,
        cy: principal.y as f32,
        spheres,
        lights: scene
            .lighting
            .lights
            .iter()
            .map(|l| CamLight::new(l, cam))
            .collect(),
        ambient: Vec3A::from(scene.lighting.ambient.as_vec3()),
        background: Vec3A::from(scene.background.color.as_vec3()),
        wall,
        n: scene.sensor.supersampling,
        adaptive: scene.sensor.adaptive_sampling,
        time_samples: m,
        seed: scene.sensor.seed,
        frame: index,
    }
}

/// One sphere's poses at the frame's time samples, the pixel box its
/// outlines cover, and its material and stickers in tracing form.
fn sphere_kit(scene: &Scene, cam: &Camera, s: &crate::scene::Sphere, index: u32) -> SphereKit {
    let m = scene.sensor.time_samples;
    let rot = scene.camera.camera_from_world;
    let mut poses = Vec::with_capacity(m as usize);
    let mut bbox: Option<(f64, f64, f64, f64)> = None;
    let mut whole = false;
    for j in 0..m {
        let t = sample_time(scene, index, j, m);
        let c = cam.camera_from_world_point(s.motion.position(t));
        let camera_from_body = rot * s.motion.orientation(t);
        poses.push(Pose {
            center: Vec3A::from(c.as_vec3()),
            body_from_camera: Mat3A::from_quat(camera_from_body.inverse().as_quat()),
        });
        match cam.outline(c, s.radius_mm) {
            Some(o) => {
                let b = (
                    o.center.x - o.half_width - 1.0,
                    o.center.x + o.half_width + 1.0,
                    o.center.y - o.half_height - 1.0,
                    o.center.y + o.half_height + 1.0,
                );
                bbox = Some(match bbox {
                    None => b,
                    Some(a) => (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)),
                });
            }
            // Too close to (or behind) a perspective camera for an outline:
            // trace it everywhere if any of it can be in front.
            None => whole |= c.z - s.radius_mm < 0.0,
        }
    }
    let (w, h) = (scene.camera.width, scene.camera.height);
    let clip = |lo: f64, hi: f64, n: u32| -> Option<(u32, u32)> {
        let lo = lo.floor().max(0.0);
        let hi = hi.ceil().min(n as f64 - 1.0);
        (lo <= hi).then_some((lo as u32, hi as u32))
    };
    let bbox = if whole {
        Some((0, w - 1, 0, h - 1))
    } else {
        bbox.and_then(|b| {
            let (u0, u1) = clip(b.0, b.1, w)?;
            let (v0, v1) = clip(b.2, b.3, h)?;
            Some((u0, u1, v0, v1))
        })
    };
    SphereKit {
        radius: s.radius_mm as f32,
        r2: (s.radius_mm * s.radius_mm) as f32,
        albedo: Vec3A::from(s.material.albedo.as_vec3()),
        texture: s.material.texture,
        specular: s.material.specular as f32,
        shininess: s.material.shininess as f32,
        bumps: s.material.bumps.as_ref().map(BumpField::new),
        stickers: s
            .stickers
            .iter()
            .map(|k| {
                (
                    Vec3A::from(k.direction.as_vec3()),
                    k.angular_radius.cos() as f32,
                    Vec3A::from(k.color.as_vec3()),
                )
            })
            .collect(),
        sticker_cs: s
            .stickers
            .iter()
            .map(|k| (k.angular_radius.cos() as f32, k.angular_radius.sin() as f32))
            .collect(),
        bbox,
        poses,
    }
}

/// A 64-bit mix (SplitMix64 finaliser) used for per-sample jitter.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl FrameKit {
    #[inline]
    fn ray(&self, u: f32, v: f32) -> (Vec3A, Vec3A) {
        match self.lens {
            Lens::Orthographic { mm_per_px: s } => (
                Vec3A::new((u - self.cx) * s, (self.cy - v) * s, 0.0),
                Vec3A::NEG_Z,
            ),
            Lens::Pinhole { focal, pitch } => (
                Vec3A::ZERO,
                Vec3A::new((u - self.cx) * pitch, (self.cy - v) * pitch, -focal).normalize(),
            ),
        }
    }

    /// Half-diagonal of a pixel's footprint, mm, at distance `dist` mm.
    #[inline]
    fn footprint(&self, dist: f32) -> f32 {
        match self.lens {
            Lens::Orthographic { mm_per_px } => 0.7072 * mm_per_px,
            Lens::Pinhole { focal, pitch } => 0.7072 * pitch / focal * dist,
        }
    }

    /// The radiance of the ray through the pixel centre when that one ray
    /// stands for the whole pixel at time sample `j` (see the module doc);
    /// `None` when the pixel needs all its samples.
    fn smooth_pixel(&self, o: Vec3A, d: Vec3A, j: usize, cands: &[usize]) -> Option<Vec3A> {
        let mut inside: Option<usize> = None;
        for &i in cands {
            let s = &self.spheres[i];
            let oc = o - s.poses[j].center;
            let fp = self.footprint(oc.length());
            let dist = (oc - d * oc.dot(d)).length();
            if dist > s.radius + fp {
                continue;
            }
            if dist > s.radius - fp || inside.is_some() {
                return None; // a limb, or two spheres, inside the footprint
            }
            inside = Some(i);
        }
        let Some(i) = inside else {
            // Background only: flat colour, or a wall without sharp texture.
            let smooth = match &self.wall {
                None => true,
                Some((_, _, _, Texture::None)) => true,
                Some((p0, _, _, Texture::Grain { scale_mm, .. })) => {
                    (*scale_mm as f32) > 3.0 * self.footprint((*p0 - o).length())
                }
                Some(_) => false,
            };
            return smooth.then(|| self.miss(o, d));
        };
        let s = &self.spheres[i];
        let pose = &s.poses[j];
        let oc = o - pose.center;
        let b = oc.dot(d);
        let l = oc - d * b;
        let sq = (s.r2 - l.length_squared()).max(0.0).sqrt();
        let n = (l - d * sq) / s.radius;
        let facing = (-d).dot(n);
        let fp = self.footprint(oc.length());
        if facing < 0.05 {
            return None;
        }
        if let Texture::Grain { scale_mm, .. } | Texture::Checker { scale_mm } = s.texture
            && (scale_mm as f32) * facing < 3.0 * fp
        {
            return None;
        }
        // Bumps finer than three footprints vary within the pixel: sample it.
        if let Some(b) = &s.bumps
            && b.scale_rad * s.radius * facing < 3.0 * fp
        {
            return None;
        }
        // Angular size of the footprint on the surface, seen from the centre.
        let delta = fp / (s.radius * facing);
        if delta > 0.3 {
            return None;
        }
        // cos δ and sin δ by series, rounded toward a wider band (δ ≤ 0.3).
        let (cd, sd) = (1.0 - 0.5 * delta * delta, delta);
        let nb = pose.body_from_camera * n;
        let mut sticker = None;
        for (k, ((dir, _, _), &(cb, sb))) in s.stickers.iter().zip(&s.sticker_cs).enumerate() {
            let c = nb.dot(*dir);
            // Edge band: angle to the cap centre within [β − δ, β + δ].
            let outer = cb * cd - sb * sd;
            let inner = if sb > sd { cb * cd + sb * sd } else { 1.0 };
            if c >= outer && c <= inner {
                return None;
            }
            if sticker.is_none() && c > inner {
                sticker = Some(k);
            }
        }
        Some(self.shade_sphere(i, j, n, nb, sticker, d))
    }

    fn miss(&self, o: Vec3A, d: Vec3A) -> Vec3A {
        if let Some((p0, n, albedo, tex)) = &self.wall {
            let dn = d.dot(*n);
            if dn < -1e-6 {
                let t = (*p0 - o).dot(*n) / dn;
                if t > 0.0 {
                    let p = o + d * t;
                    let s = Surface {
                        albedo: *albedo * texture_factor(tex, p),
                        specular: 0.0,
                        shininess: 1.0,
                    };
                    return shade(&s, p, *n, -d, self.ambient, &self.lights);
                }
            }
        }
        self.background
    }

    /// Radiance along one ray at time sample `j`, against candidate spheres.
    #[inline]
    fn trace(&self, o: Vec3A, d: Vec3A, j: usize, cands: &[usize]) -> Vec3A {
        let mut best = f32::INFINITY;
        let mut hit: Option<(usize, Vec3A)> = None;
        for &i in cands {
            let s = &self.spheres[i];
            let oc = o - s.poses[j].center;
            let b = oc.dot(d);
            // Perpendicular offset from the centre: stable near the limb.
            let l = oc - d * b;
            let disc = s.r2 - l.length_squared();
            if disc < 0.0 {
                continue;
            }
            let sq = disc.sqrt();
            let t = -b - sq;
            if t > 0.0 && t < best {
                best = t;
                hit = Some((i, (l - d * sq) / s.radius));
            }
        }
        let Some((i, n)) = hit else {
            return self.miss(o, d);
        };
        let nb = self.spheres[i].poses[j].body_from_camera * n;
        let sticker = self.spheres[i]
            .stickers
            .iter()
            .position(|(dir, cos_r, _)| nb.dot(*dir) > *cos_r);
        self.shade_sphere(i, j, n, nb, sticker, d)
    }

    /// Radiance of sphere `i` at time sample `j` where its unit normal is `n`
    /// (camera frame; `nb` in the body frame), on sticker `sticker` if any.
    #[inline]
    fn shade_sphere(
        &self,
        i: usize,
        j: usize,
        n: Vec3A,
        nb: Vec3A,
        sticker: Option<usize>,
        d: Vec3A,
    ) -> Vec3A {
        let s = &self.spheres[i];
        let albedo = match sticker {
            Some(k) => s.stickers[k].2,
            None => s.albedo * texture_factor(&s.texture, nb * s.radius),
        };
        let surf = Surface {
            albedo,
            specular: s.specular,
            shininess: s.shininess,
        };
        let pose = &s.poses[j];
        let p = pose.center + n * s.radius;
        let n = match &s.bumps {
            // The tilt is found in the body frame and rotated back.
            Some(b) => (n - pose.body_from_camera.transpose() * b.tilt(nb)).normalize(),
            None => n,
        };
        shade(&surf, p, n, -d, self.ambient, &self.lights)
    }

    /// Traces row `v` into linear radiance, one `[r, g, b]` per pixel.
    pub fn row(&self, v: u32, out: &mut [[f32; 3]]) {
        let active: Vec<usize> = (0..self.spheres.len())
            .filter(|&i| matches!(self.spheres[i].bbox, Some((_, _, v0, v1)) if v >= v0 && v <= v1))
            .collect();
        let n = self.n;
        let per_pixel = (n * n * self.time_samples) as f32;
        let mut cands = Vec::with_capacity(active.len());
        for (u, px) in out.iter_mut().enumerate() {
            let u = u as u32;
            cands.clear();
            cands.extend(active.iter().copied().filter(
                |&i| matches!(self.spheres[i].bbox, Some((u0, u1, _, _)) if u >= u0 && u <= u1),
            ));
            if cands.is_empty() && self.wall.is_none() {
                *px = self.background.to_array();
                continue;
            }
            let mut acc = Vec3A::ZERO;
            let base =
                mix(self.seed ^ mix(((self.frame as u64) << 40) ^ ((v as u64) << 20) ^ u as u64));
            let mut k = 0u64;
            for j in 0..self.time_samples as usize {
                if self.adaptive {
                    let (o, d) = self.ray(u as f32, v as f32);
                    if let Some(radiance) = self.smooth_pixel(o, d, j, &cands) {
                        acc += radiance * (n * n) as f32;
                        continue;
                    }
                }
                for sy in 0..n {
                    for sx in 0..n {
                        // Stratified jitter: one uniform point in each of n × n cells.
                        let h = mix(base.wrapping_add(k));
                        k += 1;
                        let jx = (h >> 40) as f32 * (1.0 / 16_777_216.0);
                        let jy = ((h >> 16) & 0xFF_FFFF) as f32 * (1.0 / 16_777_216.0);
                        let fu = u as f32 - 0.5 + (sx as f32 + jx) / n as f32;
                        let fv = v as f32 - 0.5 + (sy as f32 + jy) / n as f32;
                        let (o, d) = self.ray(fu, fv);
                        acc += self.trace(o, d, j, &cands);
                    }
                }
            }
            *px = (acc / per_pixel).to_array();
        }
    }
}

/// Traces frame `index` of `scene` into linear radiance, row-major
/// `width × height`, channels RGB.
pub fn radiance(scene: &Scene, cam: &Camera, index: u32) -> Vec<[f32; 3]> {
    let k = prepare(scene, cam, index);
    let w = k.width as usize;
    let mut buf = vec![[0.0f32; 3]; w * scene.camera.height as usize];
    buf.par_chunks_mut(w)
        .enumerate()
        .for_each(|(v, row)| k.row(v as u32, row));
    buf
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use crate::render::camera::Camera;
    use crate::scene::Scene;

    use super::prepare;

    fn scene(camera: &str) -> Scene {
        let text = format!(
            "[camera]\n{camera}\nwidth = 640\nheight = 480\nfps = 100\nframes = 1\n\
             [[spheres]]\ndiameter_mm = 5\nposition_mm = [0, 0, 0]\n"
        );
        Scene::from_toml(&text, None).unwrap()
    }

    /// The f32 lens casts the rays of the shared f64 intrinsics, to well
    /// under a pixel (f32 rounding of pixel coordinates near 640 is about
    /// 3e-5 px, so 1e-4 px is the bound).
    #[test]
    fn the_f32_lens_casts_the_rays_of_the_intrinsics() {
        for camera in [
            "kind = \"orthographic\"\nmm_per_px = 0.05",
            "kind = \"perspective\"\nfocal_length_mm = 50\npixel_pitch_mm = 0.02",
        ] {
            let s = scene(camera);
            let cam = Camera::new(&s.camera);
            let kit = prepare(&s, &cam, 0);
            for (u, v) in [(0.0, 0.0), (320.25, 100.5), (639.0, 479.0)] {
                let (o32, d32) = kit.ray(u as f32, v as f32);
                let (o, d) = cam.ray(u, v);
                let (o32, d32) = (
                    DVec3::from(o32.to_array().map(f64::from)),
                    DVec3::from(d32.to_array().map(f64::from)),
                );
                // A point 1000 mm down each ray, back in pixels.
                let a = cam.project(o32 + d32 * 1000.0).unwrap();
                let b = cam.project(o + d * 1000.0).unwrap();
                assert!(
                    (a - b).length() < 1e-4,
                    "{camera} at ({u}, {v}): {a} vs {b}"
                );
            }
        }
    }
}

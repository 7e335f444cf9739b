//! Surface appearance: procedural textures and Lambert + Blinn–Phong shading.
//!
//! Takes a surface point, its normal and the view direction (camera frame,
//! f32 for speed), gives linear RGB radiance. No cast shadows are traced:
//! the rigs we model are lit by broad lights where shadows between beads
//! are soft; the limb darkening of Lambert shading is kept.

use glam::Vec3A;

use crate::scene::{Light, Texture};

/// A light in the camera frame, f32.
#[derive(Debug, Clone, Copy)]
pub enum CamLight {
    /// Unit direction toward the light, irradiance.
    Directional(Vec3A, Vec3A),
    /// Position (mm), irradiance at 100 mm.
    Point(Vec3A, Vec3A),
}

impl CamLight {
    /// Converts a world light with the camera rotation and position.
    pub fn new(light: &Light, camera: &crate::render::camera::Camera) -> CamLight {
        let rot = camera.spec.camera_from_world;
        match light {
            Light::Directional {
                direction,
                intensity,
            } => CamLight::Directional(
                Vec3A::from((rot * *direction).as_vec3()),
                Vec3A::from(intensity.as_vec3()),
            ),
            Light::Point {
                position_mm,
                intensity,
            } => CamLight::Point(
                Vec3A::from(camera.camera_from_world_point(*position_mm).as_vec3()),
                Vec3A::from(intensity.as_vec3()),
            ),
        }
    }
}

/// Material parameters in f32.
#[derive(Debug, Clone, Copy)]
pub struct Surface {
    /// Albedo after texture.
    pub albedo: Vec3A,
    /// Blinn–Phong strength.
    pub specular: f32,
    /// Blinn–Phong exponent.
    pub shininess: f32,
}

/// Radiance leaving `point` with unit `normal` toward unit `to_eye`.
pub fn shade(
    s: &Surface,
    point: Vec3A,
    normal: Vec3A,
    to_eye: Vec3A,
    ambient: Vec3A,
    lights: &[CamLight],
) -> Vec3A {
    let mut diffuse = ambient;
    let mut spec = Vec3A::ZERO;
    for l in lights {
        let (dir, e) = match *l {
            CamLight::Directional(d, e) => (d, e),
            CamLight::Point(p, e) => {
                let v = p - point;
                let d2 = v.length_squared().max(1e-6);
                (v / d2.sqrt(), e * (1.0e4 / d2))
            }
        };
        let ndl = normal.dot(dir);
        if ndl <= 0.0 {
            continue;
        }
        diffuse += e * ndl;
        if s.specular > 0.0 {
            let h = (dir + to_eye).normalize_or_zero();
            let ndh = normal.dot(h).max(0.0);
            spec += e * (s.specular * ndh.powf(s.shininess));
        }
    }
    s.albedo * diffuse + spec
}

/// Integer lattice hash → [0, 1).
#[inline]
fn lattice(x: i32, y: i32, z: i32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Trilinear value noise with smoothstep weights, in [0, 1).
pub fn value_noise(p: Vec3A) -> f32 {
    let f = p.floor();
    let t = p - f;
    let w = t * t * (Vec3A::splat(3.0) - 2.0 * t);
    let (x, y, z) = (f.x as i32, f.y as i32, f.z as i32);
    let mut acc = 0.0;
    for dz in 0..2 {
        let wz = if dz == 0 { 1.0 - w.z } else { w.z };
        for dy in 0..2 {
            let wy = if dy == 0 { 1.0 - w.y } else { w.y };
            let a = lattice(x, y + dy, z + dz);
            let b = lattice(x + 1, y + dy, z + dz);
            acc += wz * wy * (a + (b - a) * w.x);
        }
    }
    acc
}

/// Albedo multiplier of a texture at `p` (mm, in the frame the texture is
/// fixed to).
pub fn texture_factor(t: &Texture, p: Vec3A) -> f32 {
    match *t {
        Texture::None => 1.0,
        Texture::Checker { scale_mm } => {
            let q = (p / scale_mm as f32).floor();
            let parity = (q.x as i64 + q.y as i64 + q.z as i64).rem_euclid(2);
            if parity == 0 { 1.0 } else { 0.55 }
        }
        Texture::Grain {
            scale_mm,
            amplitude,
        } => {
            let n = value_noise(p / scale_mm as f32);
            1.0 + amplitude as f32 * (2.0 * n - 1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambert_follows_cosine_and_ambient_adds() {
        let s = Surface {
            albedo: Vec3A::splat(0.5),
            specular: 0.0,
            shininess: 1.0,
        };
        let l = [CamLight::Directional(Vec3A::Z, Vec3A::ONE)];
        let n = Vec3A::new(0.6, 0.0, 0.8);
        let r = shade(&s, Vec3A::ZERO, n, Vec3A::Z, Vec3A::splat(0.1), &l);
        assert!((r.x - 0.5 * (0.1 + 0.8)).abs() < 1e-6);
    }

    #[test]
    fn specular_peaks_at_mirror_direction() {
        let s = Surface {
            albedo: Vec3A::ZERO,
            specular: 1.0,
            shininess: 50.0,
        };
        let l = [CamLight::Directional(Vec3A::Z, Vec3A::ONE)];
        let at = shade(&s, Vec3A::ZERO, Vec3A::Z, Vec3A::Z, Vec3A::ZERO, &l);
        let off = shade(
            &s,
            Vec3A::ZERO,
            Vec3A::new(0.3, 0.0, 0.954).normalize(),
            Vec3A::Z,
            Vec3A::ZERO,
            &l,
        );
        assert!((at.x - 1.0).abs() < 1e-5 && off.x < 0.2 * at.x);
    }

    #[test]
    fn grain_stays_within_amplitude_and_varies() {
        let t = Texture::Grain {
            scale_mm: 1.0,
            amplitude: 0.2,
        };
        let v: Vec<f32> = (0..200)
            .map(|i| texture_factor(&t, Vec3A::new(i as f32 * 0.37, i as f32 * 0.11, -3.0)))
            .collect();
        assert!(v.iter().all(|&x| (0.8..=1.2).contains(&x)));
        let spread =
            v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min);
        assert!(spread > 0.1, "spread {spread}");
    }
}

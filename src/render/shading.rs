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

/// Ken Perlin's permutation of 0..256, doubled so lookups need no wrap.
const PERM: [u8; 512] = {
    const P: [u8; 256] = [
        151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30,
        69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94,
        252, 219, 203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171,
        168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60,
        211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1,
        216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86,
        164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118,
        126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170,
        213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39,
        253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34,
        242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49,
        192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
        138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
    ];
    let mut out = [0u8; 512];
    let mut i = 0;
    while i < 512 {
        out[i] = P[i % 256];
        i += 1;
    }
    out
};

/// `floor` as an integer without a libm call (baseline x86-64 has no SSE4.1
/// `roundps`); exact for |x| < 2³¹.
#[inline]
fn floor_i32(x: f32) -> i32 {
    let i = x as i32;
    i - ((x < i as f32) as i32)
}

/// Trilinear value noise with smoothstep weights, in [0, 1); lattice values
/// come from Perlin's permutation table (period 256 cells).
pub(crate) fn value_noise(p: Vec3A) -> f32 {
    let (fx, fy, fz) = (floor_i32(p.x), floor_i32(p.y), floor_i32(p.z));
    let t = p - Vec3A::new(fx as f32, fy as f32, fz as f32);
    let w = t * t * (Vec3A::splat(3.0) - 2.0 * t);
    let (x, y, z) = (
        (fx & 255) as usize,
        (fy & 255) as usize,
        (fz & 255) as usize,
    );
    let h = |a: usize, b: usize, c: usize| PERM[PERM[PERM[a] as usize + b] as usize + c] as f32;
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let (x1, y1, z1) = (x + 1, y + 1, z + 1);
    let c00 = lerp(h(x, y, z), h(x1, y, z), w.x);
    let c10 = lerp(h(x, y1, z), h(x1, y1, z), w.x);
    let c01 = lerp(h(x, y, z1), h(x1, y, z1), w.x);
    let c11 = lerp(h(x, y1, z1), h(x1, y1, z1), w.x);
    lerp(lerp(c00, c10, w.y), lerp(c01, c11, w.y), w.z) * (1.0 / 256.0)
}

/// Albedo multiplier of a texture at `p` (mm, in the frame the texture is
/// fixed to).
pub(crate) fn texture_factor(t: &Texture, p: Vec3A) -> f32 {
    match *t {
        Texture::None => 1.0,
        Texture::Checker { scale_mm } => {
            let q = p / scale_mm as f32;
            let parity = (floor_i32(q.x) as i64 + floor_i32(q.y) as i64 + floor_i32(q.z) as i64)
                .rem_euclid(2);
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
    use glam::Vec3A;

    use crate::scene::Texture;

    use super::{CamLight, Surface, shade, texture_factor};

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

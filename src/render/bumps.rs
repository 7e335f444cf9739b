//! A bumpy surface: the shading normal tilted by a smooth random height
//! field fixed to the body.
//!
//! Takes a [`Bumps`] spec, gives a field of `WAVES` plane waves
//! `h(p) = Σ a cos(k_i · p + φ_i)` over body-frame unit vectors `p`, with
//! random directions and phases from the spec's seed and `|k| = π / s` for a
//! bump of angular size `s` (half a wavelength). The normal is tilted by
//! the tangential part of `∇h`; `a` is set so that the rms tilt is the
//! spec's. Only shading changes (real beads are not perfect spheres in the
//! light: moulding marks, dimples, wear); the outline stays geometric.

use glam::Vec3A;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::scene::Bumps;

/// Number of plane waves: enough for an irregular field without a visible
/// single direction, few enough to cost little per shaded sample.
const WAVES: usize = 8;

/// The field, ready to perturb normals.
#[derive(Debug, Clone)]
pub(crate) struct BumpField {
    /// Wave vectors (body frame) and phases.
    waves: [(Vec3A, f32); WAVES],
    /// Amplitude `a` of each wave.
    amplitude: f32,
    /// Smallest feature on the surface, rad (for the sampler).
    pub scale_rad: f32,
}

impl BumpField {
    /// The field of `b`, seeded by `b.seed`.
    pub fn new(b: &Bumps) -> BumpField {
        let mut rng = Pcg64Mcg::seed_from_u64(b.seed);
        let k = std::f64::consts::PI / b.scale_rad;
        let waves = std::array::from_fn(|_| {
            // Uniform direction on the sphere.
            let z: f64 = rng.gen_range(-1.0..1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let r = (1.0 - z * z).sqrt();
            let dir = Vec3A::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
            let phase: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            (dir * k as f32, phase as f32)
        });
        // Each wave's gradient a k sin(.) has mean square a² k² / 2; its
        // tangential part keeps 2/3 of that on average over directions: the
        // rms tilt of the sum is a k sqrt(WAVES / 3).
        let amplitude = b.tilt_rad / (k * (WAVES as f64 / 3.0).sqrt());
        BumpField {
            waves,
            amplitude: amplitude as f32,
            scale_rad: b.scale_rad as f32,
        }
    }

    /// The tangential gradient of the height at body-frame unit `p`: the
    /// tilted normal is `normalize(p − tilt(p))`.
    #[inline]
    pub fn tilt(&self, p: Vec3A) -> Vec3A {
        let mut g = Vec3A::ZERO;
        for &(k, phase) in &self.waves {
            g -= k * fast_sin(k.dot(p) + phase);
        }
        let g = g * self.amplitude;
        g - p * g.dot(p)
    }
}

/// A smooth sine-like wave (the parabolic approximation, within 0.06 of
/// `sin`, continuous slope): the field only needs to be smooth and random,
/// and this costs a fraction of a `sin` in the shading loop (the sweep
/// shades millions of samples).
#[inline]
fn fast_sin(x: f32) -> f32 {
    use std::f32::consts::{FRAC_1_PI, TAU};
    // floor by truncation (no libm call; |x| stays far below i32's range).
    let y = x * (0.5 * FRAC_1_PI) + 0.5;
    let t = y as i32 as f32;
    let x = x - TAU * if t > y { t - 1.0 } else { t };
    let a = 4.0 * FRAC_1_PI;
    a * x - a * FRAC_1_PI * x * x.abs()
}

#[cfg(test)]
mod tests {
    use glam::Vec3A;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use crate::scene::Bumps;

    use super::BumpField;

    #[test]
    fn rms_tilt_is_the_specified_one() {
        let b = Bumps {
            tilt_rad: 3f64.to_radians(),
            scale_rad: 15f64.to_radians(),
            seed: 7,
        };
        // Average over several fields: one field of 8 waves is itself random.
        let (mut sum, mut n) = (0.0f64, 0usize);
        for seed in 0..20 {
            let f = BumpField::new(&Bumps { seed, ..b });
            let mut rng = Pcg64Mcg::seed_from_u64(seed + 100);
            for _ in 0..2000 {
                let z: f32 = rng.gen_range(-1.0..1.0);
                let phi: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
                let r = (1.0 - z * z).sqrt();
                let p = Vec3A::new(r * phi.cos(), r * phi.sin(), z);
                let t = f.tilt(p);
                assert!(t.dot(p).abs() < 1e-5, "tilt is tangential");
                sum += (t.length() as f64).powi(2);
                n += 1;
            }
        }
        let rms = (sum / n as f64).sqrt().to_degrees();
        // 40 000 samples of 20 fields: the rms is within 10 % of 3 deg.
        assert!((rms - 3.0).abs() < 0.3, "rms tilt {rms} deg");
    }
}

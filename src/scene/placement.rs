//! Sticker layouts: where on a sphere the sticker centres are glued.
//!
//! Takes a count (and a seed) and gives unit body-frame directions.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// Near-uniform directions on the Fibonacci (golden-angle) spiral.
///
/// Point i of n sits at height `z = 1 − (2i + 1)/n` and azimuth `i·φ_golden`.
pub fn fibonacci(count: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Random directions no two closer than 0.6 × the even spacing
/// `sqrt(4π / count)` (rad): stickers glued by hand with care, spread over
/// the ball and never touching (the spacing a designed layout keeps too).
/// Each direction is drawn uniformly and kept when far enough from those
/// kept; after 200 refusals in a row the separation is relaxed by 5 %, so
/// any count is reached.
pub fn spread(count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut sep = 0.6 * (4.0 * std::f64::consts::PI / count.max(1) as f64).sqrt();
    let mut out: Vec<DVec3> = Vec::with_capacity(count);
    let mut refused = 0;
    while out.len() < count {
        let d = uniform_direction(&mut rng);
        if out.iter().all(|e| e.dot(d) < sep.cos()) {
            out.push(d);
            refused = 0;
        } else {
            refused += 1;
            if refused >= 200 {
                sep *= 0.95;
                refused = 0;
            }
        }
    }
    out
}

/// Independent uniform random directions drawn from `seed`.
pub fn random(count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..count).map(|_| uniform_direction(&mut rng)).collect()
}

/// A pen stroke through `center` (unit): the centres of the round dots,
/// `step` rad apart, that draw an arc of `length` rad along a great circle
/// turned at a seeded angle about `center`, bent sideways by a seeded
/// wobble of the hand (one or two half-waves of up to `wobble` rad). Its
/// dots overlap (`step` is a quarter of the pen's width) into one mark, as
/// a line drawn with a pen on a ball is (our addition: real balls carry
/// hand-drawn lines, PiTrac's golf balls among them).
pub fn stroke(center: DVec3, length: f64, step: f64, wobble: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let (e1, e2) = center.any_orthonormal_pair();
    let turn: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let along = e1 * turn.cos() + e2 * turn.sin();
    let side = center.cross(along);
    let bend = wobble * rng.gen_range(0.0..=1.0);
    let waves = f64::from(rng.gen_range(1u8..=2));
    let phase: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let n = (length / step).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            let s = length * (i as f64 / n as f64 - 0.5);
            let off = bend * (std::f64::consts::PI * waves * (s / length + 0.5) + phase).sin();
            (center * s.cos() + along * s.sin() + side * off).normalize()
        })
        .collect()
}

/// One direction uniform on the unit sphere (Archimedes: z uniform in [−1, 1]).
pub(crate) fn uniform_direction<R: Rng>(rng: &mut R) -> DVec3 {
    let z: f64 = rng.gen_range(-1.0..=1.0);
    let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A uniform random rotation (Shoemake's method) drawn from `rng`.
pub(crate) fn uniform_rotation<R: Rng>(rng: &mut R) -> glam::DQuat {
    let (u1, u2, u3): (f64, f64, f64) = (rng.r#gen(), rng.r#gen(), rng.r#gen());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    glam::DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
    .normalize()
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::{fibonacci, random, spread, stroke};

    #[test]
    fn spread_stickers_keep_their_distance() {
        for n in [4, 10, 30, 200] {
            let d = spread(n, 5);
            assert_eq!(d.len(), n);
            let even = (4.0 * std::f64::consts::PI / n as f64).sqrt();
            let closest = (0..n)
                .flat_map(|i| (0..i).map(move |j| (i, j)))
                .map(|(i, j)| d[i].angle_between(d[j]))
                .fold(f64::INFINITY, f64::min);
            // (Relaxed at most a few times: measured 0.6 down to 0.49 at 200.)
            assert!(closest > 0.45 * even, "{n}: {closest} of {even}");
            assert_eq!(d, spread(n, 5), "seeded");
        }
    }

    #[test]
    fn fibonacci_is_unit_and_balanced() {
        let d = fibonacci(40);
        assert_eq!(d.len(), 40);
        let mean: DVec3 = d.iter().copied().sum::<DVec3>() / 40.0;
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-12));
        assert!(mean.length() < 0.03, "mean {mean:?}");
    }

    /// A stroke's dots run `length` end to end (the wobble bends it by at
    /// most `wobble`), no two neighbours farther apart than `step`, its
    /// middle on the centre, all unit; seeded.
    #[test]
    fn strokes_draw_a_line_of_overlapping_dots() {
        let c = DVec3::new(0.2, -0.5, 0.8).normalize();
        let (len, step, wobble) = (40f64.to_radians(), 0.02, 0.04);
        for seed in 0..20 {
            let d = stroke(c, len, step, wobble, seed);
            assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-12));
            let ends = d[0].angle_between(d[d.len() - 1]);
            assert!((ends - len).abs() < 0.01, "{seed}: {ends} of {len}");
            assert!(d.windows(2).all(|w| w[0].angle_between(w[1]) <= step * 1.1));
            assert!(d[d.len() / 2].angle_between(c) <= wobble + 1e-9);
            assert_eq!(d, stroke(c, len, step, wobble, seed), "seeded");
        }
        assert_ne!(
            stroke(c, len, step, wobble, 1),
            stroke(c, len, step, wobble, 2)
        );
    }

    #[test]
    fn random_is_reproducible_and_seed_dependent() {
        assert_eq!(random(5, 9), random(5, 9));
        assert_ne!(random(5, 9), random(5, 10));
    }
}

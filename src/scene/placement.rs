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

    use super::{fibonacci, random, spread};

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

    #[test]
    fn random_is_reproducible_and_seed_dependent() {
        assert_eq!(random(5, 9), random(5, 9));
        assert_ne!(random(5, 9), random(5, 10));
    }
}

//! One constant ω fitted to every frame of a window at once (our addition,
//! beside the paper's plane fit).
//!
//! [`rigid_omega`](super::rigid_omega) averages the rotations between
//! consecutive frames; their sum telescopes, so the middle frames' noise
//! cancels and with it their information: in effect it compares the first
//! and the last frame. Here the model is the motion itself: sticker `i`
//! has a body direction `aᵢ`, and at time `t` it is seen at
//! `exp(ω (t − t̄)) aᵢ`. ω and the `aᵢ` minimise the summed squared
//! distance to every observed direction (Gauss–Newton on ω with a
//! numerical Jacobian, alternating with the closed-form `aᵢ`: the
//! normalised mean of the observations rotated back). For 5 equally spaced
//! frames that is the least-squares slope instead of the end-point
//! difference: about 10 % less scatter, and every frame counts when a
//! sticker is missed in one.

use glam::{DQuat, DVec3};
use nalgebra::{Matrix3, Vector3};

use super::Track;

/// Refines `start` (rad/s) to the constant ω that best explains all
/// `tracks` (each at least two directions); returns it with the RMS angle
/// (rad) between the model and the observations. `None` if the tracks
/// hold fewer than two stickers seen twice or the normal equations are
/// singular (then keep `start`).
pub(crate) fn refine(tracks: &[Track], start: DVec3) -> Option<(DVec3, f64)> {
    let tracks: Vec<&Track> = tracks.iter().filter(|t| t.len() >= 2).collect();
    if tracks.len() < 2 {
        return None;
    }
    let (sum, n) = tracks
        .iter()
        .flat_map(|t| t.iter())
        .fold((0.0, 0usize), |(s, n), (t, _)| (s + t, n + 1));
    let t_mid = sum / n as f64;
    let bodies = |w: DVec3| -> Vec<DVec3> {
        tracks
            .iter()
            .map(|t| {
                t.iter()
                    .map(|(time, d)| DQuat::from_scaled_axis(-w * (time - t_mid)) * *d)
                    .sum::<DVec3>()
                    .normalize_or_zero()
            })
            .collect()
    };
    // Residual vectors (model − observation), stacked.
    let residuals = |w: DVec3, a: &[DVec3]| -> Vec<DVec3> {
        tracks
            .iter()
            .zip(a)
            .flat_map(|(t, ai)| {
                t.iter()
                    .map(move |(time, d)| DQuat::from_scaled_axis(w * (time - t_mid)) * *ai - *d)
            })
            .collect()
    };
    let mut w = start;
    let mut a = bodies(w);
    for _ in 0..8 {
        let r0 = residuals(w, &a);
        // Central differences; the step is far below any measurable ω and
        // far above rounding for rotations of up to tens of rad.
        let h = 1e-6 * w.length().max(1.0);
        let cols: Vec<Vec<DVec3>> = (0..3)
            .map(|k| {
                let e = DVec3::AXES[k] * h;
                let (p, m) = (residuals(w + e, &a), residuals(w - e, &a));
                p.iter()
                    .zip(&m)
                    .map(|(p, m)| (*p - *m) / (2.0 * h))
                    .collect()
            })
            .collect();
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for (i, r) in r0.iter().enumerate() {
            let j = [cols[0][i], cols[1][i], cols[2][i]];
            for p in 0..3 {
                jtr[p] += j[p].dot(*r);
                for q in 0..3 {
                    jtj[(p, q)] += j[p].dot(j[q]);
                }
            }
        }
        let step = jtj.lu().solve(&(-jtr))?;
        let step = DVec3::new(step[0], step[1], step[2]);
        w += step;
        a = bodies(w);
        if step.length() <= 1e-9 * w.length().max(1e-9) {
            break;
        }
    }
    if !w.is_finite() {
        return None;
    }
    let r = residuals(w, &a);
    // Chord lengths to angles.
    let ss: f64 = r
        .iter()
        .map(|v| (2.0 * (0.5 * v.length()).min(1.0).asin()).powi(2))
        .sum();
    Some((w, (ss / r.len() as f64).sqrt()))
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use crate::measure::estimators::Track;

    use super::refine;

    fn tracks(w: DVec3, noise: f64, seed: u64) -> Vec<Track> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let body = [
            DVec3::new(0.3, 0.2, 0.93),
            DVec3::new(-0.5, 0.1, 0.86),
            DVec3::new(0.1, -0.6, 0.79),
        ];
        body.iter()
            .map(|b| {
                (0..5)
                    .map(|k| {
                        let t = k as f64 * 1e-3;
                        let jitter = DVec3::new(
                            rng.gen_range(-1.0..1.0),
                            rng.gen_range(-1.0..1.0),
                            rng.gen_range(-1.0..1.0),
                        ) * noise;
                        (
                            t,
                            (DQuat::from_scaled_axis(w * t) * b.normalize() + jitter).normalize(),
                        )
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn recovers_a_constant_rotation_exactly_without_noise() {
        let w = DVec3::new(20.0, -35.0, 60.0);
        let (got, rms) = refine(&tracks(w, 0.0, 1), w * 1.1 + DVec3::X).unwrap();
        assert!((got - w).length() < 1e-6 * w.length(), "{got:?}");
        assert!(rms < 1e-9, "{rms}");
    }

    #[test]
    fn scatters_less_than_the_consecutive_frame_average() {
        // 200 noisy windows (0.2° per direction): the joint fit's RMS error
        // in ω must be below the telescoping average's.
        let w = DVec3::new(20.0, -35.0, 60.0);
        let (mut joint, mut pairs) = (0.0, 0.0);
        for seed in 0..200 {
            let t = tracks(w, 0.0035, seed);
            let (start, _) = super::super::rigid_omega(&t).unwrap();
            let (got, _) = refine(&t, start).unwrap();
            joint += (got - w).length_squared();
            pairs += (start - w).length_squared();
        }
        eprintln!(
            "rms error: joint {:.3}, pairs {:.3} rad/s",
            (joint / 200.0).sqrt(),
            (pairs / 200.0).sqrt()
        );
        assert!(joint < 0.9 * pairs, "joint {joint}, pairs {pairs}");
    }
}

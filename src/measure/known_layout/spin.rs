//! A window's ω from its frames' orientations, through aliasing.
//!
//! Between frames `k` and `k+1` the relative rotation `ΔR_k = q_{k+1}
//! q_k⁻¹` is known only modulo full turns: a spin of θ per frame about `u`
//! looks the same as θ + 2πn about `u`, or 2πn − θ about −`u`. One constant
//! ω predicts `ΔR_k = exp(ω Δt_k)` for every step; with equal steps every
//! alias predicts every step equally well, so only a stated top speed can
//! choose (the candidates under it are listed when more than one is
//! left). Steps that are not whole multiples of one another (an uneven
//! strobe, timestamps of a free-running camera) separate them; a dropped
//! frame does not (over two frame periods the aliases differ by whole
//! turns again).

use std::f64::consts::{PI, TAU};

use glam::{DQuat, DVec3};

/// Why a window's orientations gave no ω.
#[derive(Debug, Clone, PartialEq)]
pub enum SpinError {
    /// Fewer than two oriented frames.
    TooFewFrames(usize),
    /// Several speeds under the top speed fit the window as well: their
    /// |ω|, rad/s, best first.
    Ambiguous(Vec<f64>),
}

/// The rotation vector of `q` (angle in [0, π]).
fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    q.to_scaled_axis()
}

/// The representation of rotation `v` (a rotation vector) nearest `target`
/// among its aliases `v + 2πn v̂`.
fn unwrap_near(v: DVec3, target: DVec3) -> DVec3 {
    let phi = v.length();
    let u = if phi > 1e-12 {
        v / phi
    } else if target.length() > 1e-12 {
        target.normalize()
    } else {
        return v;
    };
    // Along ±u the candidates are u (φ + 2πn) for any integer n (negative
    // n gives the flipped ones, −u (2π|n| − φ)).
    let along = target.dot(u);
    let n = ((along - phi) / TAU).round();
    [n - 1.0, n, n + 1.0]
        .iter()
        .map(|k| u * (phi + TAU * k))
        .min_by(|a, b| (*a - target).length().total_cmp(&(*b - target).length()))
        .unwrap_or(v)
}

/// The constant ω that best explains the orientations `frames` (time s,
/// camera_from_body), with its RMS misfit per step, rad; `max_speed` (rad/s)
/// bounds the aliases considered (none: the smallest rotation per step,
/// at most half a turn).
///
/// # Errors
/// [`SpinError`] with fewer than two frames, or aliases that cannot be told
/// apart under `max_speed`.
pub fn spin(frames: &[(f64, DQuat)], max_speed: Option<f64>) -> Result<(DVec3, f64), SpinError> {
    let (fits, top) = fitted(frames, max_speed)?;
    let (best, res) = fits[0];
    if best.length() > top * (1.0 + 1e-6) && max_speed.is_some() {
        return Err(SpinError::Ambiguous(Vec::new()));
    }
    // Rivals: aliases under the top speed that fit as well, within the
    // noise (three times the best misfit, at least 0.5°: a frame's
    // orientation scatters by a few tenths of a degree).
    let floor = (3.0 * res).max(0.5f64.to_radians());
    let rivals: Vec<f64> = fits
        .iter()
        .filter(|(w, r)| *r <= floor && w.length() <= top * (1.0 + 1e-6))
        .map(|(w, _)| w.length())
        .collect();
    if rivals.len() > 1 {
        return Err(SpinError::Ambiguous(rivals));
    }
    Ok((best, res))
}

/// How well one constant ω (any alias under `max_speed`) explains the
/// orientations: the best RMS misfit per step, rad (infinite for fewer than
/// two frames). Tells a consistent chain of orientations from one that
/// mixes the branches of a symmetric layout, aliases or not.
pub fn misfit(frames: &[(f64, DQuat)], max_speed: Option<f64>) -> f64 {
    fitted(frames, max_speed).map_or(f64::INFINITY, |(f, _)| f[0].1)
}

/// Every alias under the top speed refined over all steps, best first, and
/// the top speed used.
fn fitted(
    frames: &[(f64, DQuat)],
    max_speed: Option<f64>,
) -> Result<(Vec<(DVec3, f64)>, f64), SpinError> {
    if frames.len() < 2 {
        return Err(SpinError::TooFewFrames(frames.len()));
    }
    let steps: Vec<(f64, DVec3)> = frames
        .windows(2)
        .filter(|w| w[1].0 > w[0].0)
        .map(|w| (w[1].0 - w[0].0, log(w[1].1 * w[0].1.inverse())))
        .collect();
    // Candidates from the shortest step (the fewest aliases under the top
    // speed), each refined over every step by least squares.
    let Some(&(dt0, v0)) = steps.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
        return Err(SpinError::TooFewFrames(1));
    };
    let phi = v0.length();
    let top = max_speed.unwrap_or((PI / dt0) * (1.0 + 1e-9));
    let mut cands: Vec<DVec3> = Vec::new();
    let u = if phi > 1e-12 { v0 / phi } else { DVec3::Z };
    for k in 0.. {
        let (a, b) = (phi + TAU * k as f64, TAU * (k + 1) as f64 - phi);
        if a / dt0 > top && b / dt0 > top {
            break;
        }
        if a / dt0 <= top {
            cands.push(u * a / dt0);
        }
        if b / dt0 <= top && b > 1e-12 {
            cands.push(-u * b / dt0);
        }
        if k > 10_000 {
            break;
        }
    }
    if cands.is_empty() {
        cands.push(u * phi / dt0);
    }
    let fit = |w: DVec3| -> (DVec3, f64) {
        let unwrapped: Vec<(f64, DVec3)> = steps
            .iter()
            .map(|&(dt, v)| (dt, unwrap_near(v, w * dt)))
            .collect();
        let den: f64 = unwrapped.iter().map(|(dt, _)| dt * dt).sum();
        let w = unwrapped.iter().map(|(dt, v)| *v * *dt).sum::<DVec3>() / den;
        let rms = (steps
            .iter()
            .map(|&(dt, v)| {
                let pred = DQuat::from_scaled_axis(w * dt);
                let obs = DQuat::from_scaled_axis(v);
                pred.angle_between(obs).powi(2)
            })
            .sum::<f64>()
            / steps.len() as f64)
            .sqrt();
        (w, rms)
    };
    let mut fits: Vec<(DVec3, f64)> = cands.iter().map(|c| fit(*c)).collect();
    fits.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok((fits, top))
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::{SpinError, spin};

    fn frames(w: DVec3, times: &[f64]) -> Vec<(f64, DQuat)> {
        let q0 = DQuat::from_scaled_axis(DVec3::new(0.3, -0.2, 0.9));
        times
            .iter()
            .map(|&t| (t, DQuat::from_scaled_axis(w * t) * q0))
            .collect()
    }

    #[test]
    fn a_bounded_top_speed_resolves_fast_spin_and_equal_steps_stay_ambiguous() {
        let fps = 400.0;
        let axis = DVec3::new(0.2, 0.5, 0.8).normalize();
        // 60 and 150 deg per frame, and 250, which looks like -110 per frame.
        for deg in [60.0f64, 150.0, 250.0] {
            let w = axis * deg.to_radians() * fps;
            let t: Vec<f64> = (0..5).map(|k| k as f64 / fps).collect();
            let f = frames(w, &t);
            let top = 300f64.to_radians() * fps;
            match spin(&f, Some(top)) {
                Ok((got, _)) => {
                    // Equal steps: only one alias below the top speed when
                    // the others exceed it.
                    assert!(
                        (got - w).length() < 1e-6 * w.length(),
                        "{deg}: {got} vs {w}"
                    );
                }
                Err(SpinError::Ambiguous(c)) => {
                    assert!(c.len() > 1);
                    assert!(
                        c.iter().any(|s| (s - w.length()).abs() < 1e-6 * w.length()),
                        "{deg}: {c:?}"
                    );
                }
                Err(e) => panic!("{e:?}"),
            }
        }
        // An uneven strobe (a step of 1.5 periods) tells the aliases apart.
        let w = axis * 250f64.to_radians() * fps;
        let t: Vec<f64> = [0.0, 1.0, 2.5, 3.5, 4.5].iter().map(|k| k / fps).collect();
        let (got, res) = spin(&frames(w, &t), Some(300f64.to_radians() * fps)).unwrap();
        assert!((got - w).length() < 1e-6 * w.length(), "{got} vs {w}");
        assert!(res < 1e-9);
        // No top speed: the smallest rotation per step.
        let slow = axis * 20f64.to_radians() * fps;
        let t: Vec<f64> = (0..5).map(|k| k as f64 / fps).collect();
        let (got, _) = spin(&frames(slow, &t), None).unwrap();
        assert!((got - slow).length() < 1e-9 * slow.length());
        assert_eq!(
            spin(&frames(slow, &t[..1]), None),
            Err(SpinError::TooFewFrames(1))
        );
    }
}

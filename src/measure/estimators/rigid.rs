//! Rigid rotations between consecutive frames (Kabsch), averaged over the
//! window (our addition; needs only two frames).

use glam::DVec3;
use nalgebra::{Matrix3, Vector3};

use super::{FitError, RANK_TOL, Track};

/// One time step of [`rigid_omega`]: times t0 and t1 and the directions of
/// the stickers seen at both.
type Step = (f64, f64, Vec<(DVec3, DVec3)>);

/// Kabsch: the rotation `R` minimising Σ |R a − b|² over the pairs
/// `(a, b)`, and the singular values of their cross-covariance (largest
/// first; a small second one means the pairs do not fix a rotation).
pub(crate) fn kabsch(pairs: &[(DVec3, DVec3)]) -> Option<(glam::DMat3, [f64; 3])> {
    let mut h = Matrix3::zeros();
    for (a, b) in pairs {
        h += Vector3::new(a.x, a.y, a.z) * Vector3::new(b.x, b.y, b.z).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let mut sv = [
        svd.singular_values[0],
        svd.singular_values[1],
        svd.singular_values[2],
    ];
    sv.sort_by(|a, b| b.total_cmp(a));
    Some((
        glam::DMat3::from_cols_array(&[
            r[(0, 0)],
            r[(1, 0)],
            r[(2, 0)],
            r[(0, 1)],
            r[(1, 1)],
            r[(2, 1)],
            r[(0, 2)],
            r[(1, 2)],
            r[(2, 2)],
        ]),
        sv,
    ))
}

/// Angular velocity (rad/s) from rigid rotations between consecutive frames,
/// and the RMS misfit of the rotated directions (rad).
///
/// For every pair of consecutive frames with ≥ 2 stickers seen in both, the
/// best rotation (Kabsch) is found; ω is the time-weighted mean rotation
/// vector per unit time.
///
/// # Errors
/// [`FitError::TooFewPoints`] when no frame pair has 2 common stickers,
/// [`FitError::Degenerate`] when the stickers are (anti)parallel.
pub fn rigid_omega(tracks: &[Track]) -> Result<(DVec3, f64), FitError> {
    // Collect, per time step (t0, t1), the pairs of directions.
    let mut steps: Vec<Step> = Vec::new();
    for t in tracks {
        for w in t.windows(2) {
            let key = (w[0].0, w[1].0);
            match steps
                .iter_mut()
                .find(|s| (s.0 - key.0).abs() < 1e-12 && (s.1 - key.1).abs() < 1e-12)
            {
                Some(s) => s.2.push((w[0].1, w[1].1)),
                None => steps.push((key.0, key.1, vec![(w[0].1, w[1].1)])),
            }
        }
    }
    let mut sum_rotvec = DVec3::ZERO;
    let mut sum_dt = 0.0;
    let (mut ss, mut n) = (0.0, 0usize);
    let mut best_got = 0;
    let mut degenerate = false;
    for (t0, t1, pairs) in &steps {
        best_got = best_got.max(pairs.len());
        if pairs.len() < 2 {
            continue;
        }
        // Kabsch: H = Σ a bᵀ; R = V diag(1, 1, det) Uᵀ maps a → b.
        let Some((m, sv)) = kabsch(pairs) else {
            degenerate = true;
            continue;
        };
        if sv[1] < RANK_TOL * sv[0] {
            degenerate = true;
            continue;
        }
        let q = glam::DQuat::from_mat3(&m).normalize();
        let (axis, angle) = q.to_axis_angle();
        sum_rotvec += axis * angle;
        sum_dt += t1 - t0;
        for (a, b) in pairs {
            let ra = q * *a;
            ss += ra.cross(*b).length().atan2(ra.dot(*b)).powi(2);
            n += 1;
        }
    }
    if sum_dt <= 0.0 {
        return Err(if degenerate {
            FitError::Degenerate { rank: 1 }
        } else {
            FitError::TooFewPoints {
                got: best_got,
                need: 2,
            }
        });
    }
    Ok((sum_rotvec / sum_dt, (ss / n.max(1) as f64).sqrt()))
}

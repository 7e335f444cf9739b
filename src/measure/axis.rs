//! Rotation axis and angular velocity from tracked sticker directions.
//!
//! Takes sticker tracks over a window (unit vectors from the sphere centre,
//! camera frame, with their times), gives ω or a typed failure.
//! - [`paper_axis`]: Lin & Yang §2.2 — least squares on `z' = A x' + B y' + C`
//!   for one sticker's positions over the window, by the normal equations
//!   (2a–c) of the residual (1a,b); the axis is `(A, B, −1)` normalised,
//!   through the sphere centre. That form cannot represent a plane that
//!   contains the optical axis, so an axis near the image plane is a failure.
//! - [`tls_axis`]: one normal shared by all tracks, each with its own offset:
//!   the smallest right singular vector of the stacked, per-track-centred
//!   positions. Valid for any axis orientation.
//! - [`rigid_omega`]: the rotation between consecutive frames from two or
//!   more stickers (Kabsch, via SVD of the cross-covariance), averaged over
//!   the window; needs only two frames. The `rigid` method then refines it
//!   to one constant ω through all frames ([`super::constant_rate`]).
//! - [`speed`]: the angle each sticker sweeps about a given axis between
//!   consecutive frames (`atan2` of the projected vectors), cumulated, and a
//!   least-squares slope over the window, giving |ω| and its sign.
//!
//! The axis sign follows the right-hand rule with the direction of travel.

use crate::stats::middle;
use glam::DVec3;
use nalgebra::{Matrix3, Vector3};

/// One sticker's positions over a window: `(time s, unit direction)`, in
/// time order, at least one entry.
pub(crate) type Track = Vec<(f64, DVec3)>;

/// Why an estimator could not produce ω.
#[derive(Debug, Clone, PartialEq)]
pub enum FitError {
    /// Occurs when there are fewer usable positions or tracks than the method needs.
    TooFewPoints {
        /// Positions (or tracks, for rigid) available.
        got: usize,
        /// Needed.
        need: usize,
    },
    /// Occurs when the positions are nearly coincident or collinear, so the
    /// plane (or rotation) is not determined; carries the numerical rank.
    Degenerate {
        /// Numerical rank of the design (of 3 needed... 2 for tls).
        rank: usize,
    },
    /// Occurs when the paper's plane form `z' = A x' + B y' + C` meets an
    /// axis within `limit_deg` of the image plane.
    AxisInImagePlane {
        /// Fitted axis angle from the optical axis, degrees.
        polar_deg: f64,
        /// Limit, degrees.
        limit_deg: f64,
    },
}

impl std::fmt::Display for FitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitError::TooFewPoints { got, need } => {
                write!(f, "too few positions ({got}, need {need})")
            }
            FitError::Degenerate { rank } => write!(f, "degenerate fit (rank {rank})"),
            FitError::AxisInImagePlane {
                polar_deg,
                limit_deg,
            } => write!(
                f,
                "axis {polar_deg:.1} deg from the optical axis, beyond the paper form's limit {limit_deg:.1} deg"
            ),
        }
    }
}

impl std::error::Error for FitError {}

/// Relative singular-value threshold below which a direction counts as missing.
const RANK_TOL: f64 = 1e-3;

/// Largest accepted angular uncertainty of a `tls` normal, rad (tan 5°):
/// short arcs of few stickers whose curvature is lost in the noise are
/// reported as degenerate instead of giving an arbitrary axis.
const MAX_AXIS_UNCERTAINTY: f64 = 0.0875;

/// Orients `axis` by the right-hand rule with the tracks' travel: the summed
/// `p_k × p_{k+1}` must point along it.
fn orient(axis: DVec3, tracks: &[Track]) -> DVec3 {
    let s: DVec3 = tracks
        .iter()
        .flat_map(|t| t.windows(2).map(|w| w[0].1.cross(w[1].1)))
        .sum();
    if s.dot(axis) < 0.0 { -axis } else { axis }
}

/// The paper's plane fit, eq. (1)–(2), on one track.
///
/// # Errors
/// [`FitError::TooFewPoints`] (< 3 positions), [`FitError::Degenerate`]
/// (collinear in the image), [`FitError::AxisInImagePlane`].
pub fn paper_axis(track: &Track, limit_deg: f64) -> Result<DVec3, FitError> {
    if track.len() < 3 {
        return Err(FitError::TooFewPoints {
            got: track.len(),
            need: 3,
        });
    }
    // Normal equations (2a–c): ∂S/∂A = ∂S/∂B = ∂S/∂C = 0 for
    // S = Σ (z' − A x' − B y' − C)², eq. (1a,b). Solved on data centred on
    // its mean, which decouples C and keeps the 2 × 2 system well scaled;
    // C = z̄ − A x̄ − B ȳ is not needed for the axis.
    let n_pts = track.len() as f64;
    let mean = track.iter().map(|(_, p)| *p).sum::<DVec3>() / n_pts;
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (_, p) in track {
        let d = *p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
        sxz += d.x * d.z;
        syz += d.y * d.z;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    // Eigenvalues of the 2 × 2 scatter: rank < 2 means collinear in the image.
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l_max, l_min) = (tr / 2.0 + disc, tr / 2.0 - disc);
    if l_max <= 0.0 {
        return Err(FitError::Degenerate { rank: 1 });
    }
    if l_min < RANK_TOL * RANK_TOL * l_max {
        return Err(FitError::Degenerate { rank: 2 });
    }
    let sol = [(sxz * syy - syz * sxy) / det, (syz * sxx - sxz * sxy) / det];
    let n = DVec3::new(sol[0], sol[1], -1.0).normalize();
    let polar = n.z.abs().acos().to_degrees();
    if polar > limit_deg || !n.is_finite() {
        return Err(FitError::AxisInImagePlane {
            polar_deg: polar,
            limit_deg,
        });
    }
    Ok(orient(n, std::slice::from_ref(track)))
}

/// One normal shared by all tracks (total least squares).
///
/// Robust to one bad track (a wrong link, a blob that merged or lost pixels):
/// a track whose out-of-plane RMS exceeds 3× the median of the others (and
/// 0.002 rad) is dropped and the plane refitted, up to twice.
///
/// # Errors
/// [`FitError::TooFewPoints`] when fewer than 3 centred positions exist,
/// [`FitError::Degenerate`] when they do not span a plane, or span it too
/// thinly to resolve its normal to 5°.
pub fn tls_axis(tracks: &[Track]) -> Result<DVec3, FitError> {
    tls_fit(tracks, 0.0).map(|(n, _)| n)
}

/// [`tls_axis`], also returning the indices of the tracks kept.
/// `noise_floor` is the smallest credible error of one position (unit-vector
/// units, e.g. 0.05 px / R): centroid errors are partly systematic and
/// smooth, so the scatter about the plane underestimates them, and a short
/// single arc would otherwise pass as well resolved.
///
/// # Errors
/// As [`tls_axis`].
pub(crate) fn tls_fit(tracks: &[Track], noise_floor: f64) -> Result<(DVec3, Vec<usize>), FitError> {
    let mut ids: Vec<usize> = (0..tracks.len())
        .filter(|&i| tracks[i].len() >= 2)
        .collect();
    let mut kept: Vec<&Track> = ids.iter().map(|&i| &tracks[i]).collect();
    for _ in 0..2 {
        // Provisional normal without the uncertainty check: a bad track is
        // what makes the plane look thick.
        let n = tls_normal(&kept, f64::INFINITY, 0.0)?;
        if kept.len() < 3 {
            break;
        }
        let rms: Vec<f64> = kept
            .iter()
            .map(|t| {
                let mean = t.iter().map(|(_, p)| *p).sum::<DVec3>() / t.len() as f64;
                (t.iter()
                    .map(|(_, p)| (*p - mean).dot(n).powi(2))
                    .sum::<f64>()
                    / t.len() as f64)
                    .sqrt()
            })
            .collect();
        let med = middle(&mut rms.clone()).unwrap_or(0.0);
        let (worst, &wr) = rms
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        if wr > 3.0 * med && wr > 0.002 {
            kept.remove(worst);
            ids.remove(worst);
        } else {
            break;
        }
    }
    let kept_owned: Vec<Track> = kept.iter().map(|t| (*t).clone()).collect();
    Ok((
        orient(
            tls_normal(&kept, MAX_AXIS_UNCERTAINTY, noise_floor)?,
            &kept_owned,
        ),
        ids,
    ))
}

/// Smallest-eigenvector normal of the per-track-centred positions; fails
/// when the normal's angular uncertainty exceeds `max_uncertainty` (rad).
fn tls_normal(
    tracks: &[&Track],
    max_uncertainty: f64,
    noise_floor: f64,
) -> Result<DVec3, FitError> {
    let mut rows: Vec<DVec3> = Vec::new();
    for t in tracks {
        let mean = t.iter().map(|(_, p)| *p).sum::<DVec3>() / t.len() as f64;
        rows.extend(t.iter().map(|(_, p)| *p - mean));
    }
    if rows.len() < 3 {
        return Err(FitError::TooFewPoints {
            got: rows.len(),
            need: 3,
        });
    }
    // Scatter matrix of the centred rows; its smallest eigenvector is the normal.
    let mut s = Matrix3::zeros();
    for r in &rows {
        let v = Vector3::new(r.x, r.y, r.z);
        s += v * v.transpose();
    }
    let eig = s.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let (l0, l1) = (eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]]);
    if l0 <= 0.0 || l1 < RANK_TOL * RANK_TOL * l0 * 100.0 {
        return Err(FitError::Degenerate {
            rank: if l0 > 0.0 { 1 } else { 0 },
        });
    }
    // The normal is resolved only if the scatter across the plane (the
    // smallest eigenvalue: noise) is small beside the plane's second extent:
    // sqrt(λ_min / λ_mid) approximates the normal's angular uncertainty.
    let l2 = eig.eigenvalues[idx[2]].max(0.0) + rows.len() as f64 * noise_floor * noise_floor;
    if (l2 / l1).sqrt() > max_uncertainty {
        return Err(FitError::Degenerate { rank: 2 });
    }
    let v = eig.eigenvectors.column(idx[2]);
    Ok(DVec3::new(v[0], v[1], v[2]).normalize())
}

/// Signed angular speed about `axis` (rad/s) by a least-squares slope of the
/// cumulated swept angle against time, every track with its own intercept
/// and weighted by its squared lever arm about the axis; also the RMS
/// residual as an arc on the unit sphere (each angle residual times its
/// track's lever arm: how far, in sphere radii, the stickers sit from the
/// fitted rotation, comparable with [`rigid_omega`]'s misfit).
///
/// # Errors
/// [`FitError::TooFewPoints`] when no track has two positions.
pub fn speed(axis: DVec3, tracks: &[Track]) -> Result<(f64, f64), FitError> {
    // Per track: (t, cumulative angle) samples, and its weight: the squared
    // lever arm |p − (p·n)n|², since a sticker's angle noise grows as it
    // nears the axis (position noise / lever arm).
    let mut series: Vec<(Vec<(f64, f64)>, f64)> = Vec::new();
    for t in tracks.iter().filter(|t| t.len() >= 2) {
        let mut phi = 0.0;
        let mut s = vec![(t[0].0, 0.0)];
        let mut arm = 0.0;
        for w in t.windows(2) {
            let a = w[0].1 - axis * w[0].1.dot(axis);
            let b = w[1].1 - axis * w[1].1.dot(axis);
            phi += a.cross(b).dot(axis).atan2(a.dot(b));
            arm += a.length_squared() * foreshortening_weight(w[0].1);
            s.push((w[1].0, phi));
        }
        series.push((s, arm / (t.len() - 1) as f64));
    }
    if series.is_empty() {
        return Err(FitError::TooFewPoints { got: 0, need: 2 });
    }
    // Weighted pooled slope: Σ w_k (t − t̄_k)(φ − φ̄_k) / Σ w_k (t − t̄_k)².
    let means: Vec<(f64, f64)> = series
        .iter()
        .map(|(s, _)| {
            let n = s.len() as f64;
            (
                s.iter().map(|x| x.0).sum::<f64>() / n,
                s.iter().map(|x| x.1).sum::<f64>() / n,
            )
        })
        .collect();
    let (mut num, mut den) = (0.0, 0.0);
    for ((s, wk), (tm, pm)) in series.iter().zip(&means) {
        for (t, p) in s {
            num += wk * (t - tm) * (p - pm);
            den += wk * (t - tm) * (t - tm);
        }
    }
    if den <= 0.0 {
        return Err(FitError::Degenerate { rank: 0 });
    }
    let w = num / den;
    let (mut ss, mut n) = (0.0, 0usize);
    for ((s, wk), (tm, pm)) in series.iter().zip(&means) {
        for (t, p) in s {
            ss += wk * (p - pm - w * (t - tm)).powi(2);
            n += 1;
        }
    }
    Ok((w, (ss / n as f64).sqrt()))
}

/// The precision of a lifted direction relative to one facing the camera:
/// a centroid's pixel error moves the direction by error / R along the
/// limb but error / (R cos θ) across it (θ the view angle, `d.z` its
/// cosine), and an error in the radius moves it by (δR / R) tan θ, so a
/// sticker near the limb is both noisier and biased. Inverse variance of
/// the isotropic part: 2 cos²θ / (1 + cos²θ) (1 facing, 0.4 at 60°).
fn foreshortening_weight(d: DVec3) -> f64 {
    let c2 = d.z.clamp(0.0, 1.0).powi(2);
    2.0 * c2 / (1.0 + c2)
}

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

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::{FitError, Track, paper_axis, rigid_omega, speed, tls_axis};

    /// A sticker seen near the limb weighs less in the speed than one
    /// facing the camera with the same lever arm: two tracks about the
    /// y axis, one at view angle 10° turning at the true rate, one at 75°
    /// turning 10 % fast (what a radius read 2 % short does to it): the
    /// pooled speed sits within 2.5 % of the true rate (unweighted: 5 %).
    #[test]
    fn speed_weighs_stickers_near_the_limb_less() {
        let axis = DVec3::Y;
        let turn = |view_deg: f64, rate: f64| -> Track {
            let v = view_deg.to_radians();
            let start = DVec3::new(v.sin(), 0.0, v.cos());
            (0..5)
                .map(|k| {
                    let t = k as f64 * 0.001;
                    // Turning away from the limb, toward +z then past it.
                    (t, DQuat::from_axis_angle(axis, -rate * t) * start)
                })
                .collect()
        };
        let (w, _) = speed(axis, &[turn(10.0, 100.0), turn(75.0, 110.0)]).unwrap();
        assert!((w.abs() / 100.0 - 1.0).abs() < 0.025, "{w}");
        assert!(w.abs() > 100.0, "{w}");
    }

    fn tracks(omega: DVec3, starts: &[DVec3], frames: usize, dt: f64) -> Vec<Track> {
        starts
            .iter()
            .map(|s| {
                (0..frames)
                    .map(|k| {
                        let t = k as f64 * dt;
                        (t, DQuat::from_scaled_axis(omega * t) * s.normalize())
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn paper_plane_fit_recovers_a_tilted_axis() {
        let w = DVec3::new(0.3, -0.2, 1.0).normalize() * 20.0;
        let t = tracks(w, &[DVec3::new(1.0, 0.4, 0.6)], 5, 0.002);
        let axis = paper_axis(&t[0], 85.0).unwrap();
        assert!(crate::geom::angle_between(axis, w) < 1e-9, "{axis:?}");
    }

    #[test]
    fn paper_form_fails_for_an_axis_in_the_image_plane() {
        let w = DVec3::new(1.0, 0.5, 0.0).normalize() * 20.0;
        let t = tracks(w, &[DVec3::new(0.2, 0.4, 0.9)], 5, 0.002);
        assert!(matches!(
            paper_axis(&t[0], 85.0),
            Err(FitError::AxisInImagePlane { .. }) | Err(FitError::Degenerate { .. })
        ));
    }

    #[test]
    fn tls_and_rigid_handle_an_axis_in_the_image_plane() {
        let w = DVec3::new(1.0, 0.5, 0.0).normalize() * 20.0;
        let t = tracks(
            w,
            &[DVec3::new(0.2, 0.4, 0.9), DVec3::new(-0.5, 0.1, 0.8)],
            5,
            0.002,
        );
        let axis = tls_axis(&t).unwrap();
        assert!(crate::geom::angle_between(axis, w) < 1e-9);
        let (speed, res) = speed(axis, &t).unwrap();
        assert!((speed - 20.0).abs() < 1e-9 && res < 1e-12);
        let (omega, res) = rigid_omega(&t).unwrap();
        assert!((omega - w).length() < 1e-9 && res < 1e-9, "{omega:?}");
    }

    #[test]
    fn collinear_positions_are_degenerate() {
        // In the image, collinear through the centre: the paper's design has rank 2.
        let t: Track = (0..4)
            .map(|k| (k as f64, DVec3::new(0.1 * k as f64, 0.0, 1.0).normalize()))
            .collect();
        assert!(matches!(
            paper_axis(&t, 85.0),
            Err(FitError::Degenerate { rank: 2 })
        ));
        // Collinear in 3D: no plane at all.
        let line: Track = (0..4)
            .map(|k| (k as f64, DVec3::new(0.1 * k as f64, 0.05 * k as f64, 1.0)))
            .collect();
        assert!(matches!(
            tls_axis(&[line]),
            Err(FitError::Degenerate { .. })
        ));
    }
}

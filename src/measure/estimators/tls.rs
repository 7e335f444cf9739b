//! Total least squares: one plane normal shared by every track of the
//! window, each track with its own offset (our addition; valid for any
//! axis orientation).

use glam::DVec3;
use nalgebra::{Matrix3, Vector3};

use super::{FitError, RANK_TOL, Track, orient};
use crate::stats::middle;

/// Largest accepted angular uncertainty of a `tls` normal, rad (tan 5°):
/// short arcs of few stickers whose curvature is lost in the noise are
/// reported as degenerate instead of giving an arbitrary axis.
const MAX_AXIS_UNCERTAINTY: f64 = 0.0875;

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

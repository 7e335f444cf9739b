//! The paper's estimator: Lin & Yang's plane fit, eq. (1)–(2), on one track.

use glam::DVec3;

use super::{FitError, RANK_TOL, Track, orient};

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

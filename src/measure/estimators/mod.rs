//! The estimators: rotation axis and angular velocity from tracked
//! sticker directions, one room each.
//!
//! Takes sticker tracks over a window (unit vectors from the sphere centre,
//! camera frame, with their times), gives ω or a typed failure.
//! - [`paper_axis`] (`paper.rs`): Lin & Yang §2.2 — least squares on `z' = A x' + B y' + C`
//!   for one sticker's positions over the window, by the normal equations
//!   (2a–c) of the residual (1a,b); the axis is `(A, B, −1)` normalised,
//!   through the sphere centre. That form cannot represent a plane that
//!   contains the optical axis, so an axis near the image plane is a failure.
//! - [`tls_axis`] (`tls.rs`): one normal shared by all tracks, each with its own offset:
//!   the smallest right singular vector of the stacked, per-track-centred
//!   positions. Valid for any axis orientation.
//! - [`rigid_omega`] (`rigid.rs`): the rotation between consecutive frames from two or
//!   more stickers (Kabsch, via SVD of the cross-covariance), averaged over
//!   the window; needs only two frames. The `rigid` method then refines it
//!   to one constant ω through all frames ([`constant_rate`]).
//! - [`speed`] (`speed.rs`): the angle each sticker sweeps about a given axis between
//!   consecutive frames (`atan2` of the projected vectors), cumulated, and a
//!   least-squares slope over the window, giving |ω| and its sign.
//!
//! The axis sign follows the right-hand rule with the direction of travel.

mod constant_rate;
mod paper;
mod rigid;
mod speed;
mod tls;

use glam::DVec3;

pub(crate) use constant_rate::refine;
pub use paper::paper_axis;
pub(crate) use rigid::kabsch;
pub use rigid::rigid_omega;
pub use speed::speed;
pub use tls::tls_axis;
pub(crate) use tls::tls_fit;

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
pub(super) const RANK_TOL: f64 = 1e-3;

/// Orients `axis` by the right-hand rule with the tracks' travel: the summed
/// `p_k × p_{k+1}` must point along it.
pub(super) fn orient(axis: DVec3, tracks: &[Track]) -> DVec3 {
    let s: DVec3 = tracks
        .iter()
        .flat_map(|t| t.windows(2).map(|w| w[0].1.cross(w[1].1)))
        .sum();
    if s.dot(axis) < 0.0 { -axis } else { axis }
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::{FitError, Track, paper_axis, rigid_omega, speed, tls_axis};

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

//! The limb points an outline fit leans on, with their weights.

use glam::DVec2;

/// Limb points with their weights in the outline fits, each point's
/// inverse variance up to a common factor. Against a textured wall a
/// reading's scatter is the wall's variation over the step's height `d`
/// (see `scatter::edge_sigma`; measured on light beads on a dark grain
/// wall: RMS 0.1 px where the lit limb steps by 55 DN, 0.5-0.9 px where
/// the shaded side's faint limb, 10 DN, is read on the terminator 1-4 px
/// inside, as 1.5 σ / d predicts with the wall's σ of 3.5 DN), so there
/// the weight is `d²` (those beads' radii: 0.8 px short at the median and
/// 1.5 px at worst unweighted, 0.3 and 0.7 px weighted). On a plain
/// background the scatter is the sampling's, about the same on every ray
/// (measured 0.13 px on a calibration ball whose steps predict 0.04-0.08
/// px), and the weights are equal: `d²` there moved the ball's radius by
/// 0.02 px and nothing else.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct LimbPoints {
    pub(crate) pts: Vec<DVec2>,
    pub(crate) weight: Vec<f64>,
}

impl LimbPoints {
    /// The points of `pts` (weights `w`) whose `keep` is set.
    pub(super) fn kept(pts: &[DVec2], w: &[f64], keep: &[bool]) -> LimbPoints {
        let (pts, weight) = pts
            .iter()
            .zip(w)
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|((p, w), _)| (*p, *w))
            .unzip();
        LimbPoints { pts, weight }
    }
}

/// The fits' weight of each point (see [`LimbPoints`]): on a textured
/// background its step's height squared, else 1.
pub(super) fn weights(contrast: &[f32], textured: bool) -> Vec<f64> {
    if textured {
        contrast.iter().map(|&d| f64::from(d).powi(2)).collect()
    } else {
        vec![1.0; contrast.len()]
    }
}

//! The outline moved out to the limb's outermost consistent arc, where
//! what misreads a limb (a faint shaded side, marks on it) has read it
//! inside.

use glam::DVec2;

use crate::stats::middle;

use super::fit::fit_circle_from;
use super::points::LimbPoints;

/// The noise of limb readings about a fit, px: the unshared part of the
/// inliers' residuals in ray order (the median of neighbouring rays'
/// squared differences: an arc read inside as a whole, or a mark on the
/// limb, moves it only at its ends).
fn unshared_sigma(pts: &[DVec2], keep: &[bool], residual: impl Fn(DVec2) -> f64) -> Option<f64> {
    let res: Vec<f64> = pts
        .iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| residual(*p))
        .collect();
    let mut d2: Vec<f64> = res.windows(2).map(|d| (d[1] - d[0]).powi(2)).collect();
    // A difference of two N(0, σ²) has median square 0.455 x 2σ².
    middle(&mut d2).map(|m| (m / 0.91).sqrt())
}

/// The free circle through `pts` from `from` (for [`outermost`]).
pub(super) fn free_refit(pts: &[DVec2], w: &[f64], from: &(DVec2, f64)) -> Option<(DVec2, f64)> {
    fit_circle_from(pts, w, Some(from))
}

/// The share of its inliers an outline must keep in its outermost arc:
/// one the scatter limit takes for a limb, and one past it (see
/// [`outermost`]). Measured: a lumpy outline (r 40 ± 1 px in 7 lobes)
/// keeps 0.5-0.6 of its points; a blue bead's lit cap with the limb's
/// top (r 12 px on a bead of 24, an avalanche test's) was taken for a
/// bead in its first frames below 0.5; the small-bead rig's trials within
/// 2 % and 2 deg were 76.0 % at 0, 75.9 % at 0.5.
const SHARE: [f64; 2] = [0.5, 0.6];

/// The fit of `start` moved out to the limb's outermost consistent arc.
/// What misreads a limb reads it inside: a shaded side as faint as the
/// floor, read on its terminator or the shading's fall 1-2.5 px in (a
/// bead of the floor's level at its limb), a dark mark's inner edge, a
/// sticker on the limb; seldom outside, on a plain floor (a grain wall's
/// edges read outside too, so `fit_outline` moves plain floors' outlines
/// only: on a grain wall a foreign rolling bead's axis went 0.80 -> 1.10
/// deg off with it). A fit through all of them is pulled in along that
/// side and shrinks, and a trim symmetric about it keeps the misread arc
/// (a quarter of the rays read 1.5-2.5 px inside left a bead of r 20 px
/// 0.8 px short, its centre 1 px off). So readings more than 2.5 σ of the
/// noise inside are dropped and those up to 4 σ outside kept (σ
/// [`unshared_sigma`]; the bounds held to 0.3-0.8 and 0.5-1.5 px), and the
/// circle refitted until that stops changing; then the same about the
/// arc's fit within 2.5 σ on either side.
/// Measured on the small-bead map's best rig at r 20 px (900 trials):
/// within 2 % and 2 deg 74.9 %, against 73.3 % with the whole fit (2 or 3
/// σ inside, 0.5 or 1.2 px at most, 3 or 6 σ outside came within 1.5
/// points of each other); on the default sweep the radii at r 20 px read
/// 0.018 px short at the median and 0.15 px at the tenth percentile,
/// against 0.024 and 0.21 px.
/// `fit_outline` counts half the distance the arc moved the outline in
/// the outline's error: which of the two the limb is the points do not
/// say for certain (default sweep: confidently wrong 22 without it, 19 at
/// half, 14 whole, where the random rigs' axis intervals held 98.05 %,
/// wider than the 98 % bound). The whole fit still judges an ellipse and
/// is the lens's evidence, and a centre refitted at the sequence's radius
/// is fitted to its points too (with the arc's inliers, closeups at 20
/// radii through an unknown lens read their axes 0.56 deg off at the
/// median, 0.24-0.46 deg with the whole fit's).
/// A lumpy outline's outer arc, or a short arc of the
/// limb with a shading edge, is as clean as a limb's, so the arc must keep
/// [`SHARE`] of the fit's inliers (`limb`: the whole fit's scatter is
/// within the limit). Each refit is `refit` from the last fit: the free
/// circle ([`free_refit`]), or the centre alone at a radius already known
/// (see `track::track_sized`).
pub(super) fn outermost(
    pts: &[DVec2],
    w: &[f64],
    start: ((DVec2, f64), Vec<bool>),
    min_pts: usize,
    limb: bool,
    residual: impl Fn(&(DVec2, f64), DVec2) -> f64 + Copy,
    refit: impl Fn(&[DVec2], &[f64], &(DVec2, f64)) -> Option<(DVec2, f64)>,
) -> ((DVec2, f64), Vec<bool>) {
    let share = if limb { SHARE[0] } else { SHARE[1] };
    let least = min_pts.max((share * start.1.iter().filter(|k| **k).count() as f64) as usize);
    let Some(sigma) = unshared_sigma(pts, &start.1, |p| residual(&start.0, p)) else {
        return start;
    };
    let (inside, outside) = ((2.5 * sigma).clamp(0.3, 0.8), (4.0 * sigma).clamp(0.5, 1.5));
    let settle = |(mut fit, mut keep): ((DVec2, f64), Vec<bool>), lo: f64, hi: f64| {
        for _ in 0..8 {
            let next: Vec<bool> = pts
                .iter()
                .map(|p| (lo..=hi).contains(&residual(&fit, *p)))
                .collect();
            if next.iter().filter(|k| **k).count() < least {
                return None;
            }
            if next == keep {
                break;
            }
            keep = next;
            let k = LimbPoints::kept(pts, w, &keep);
            fit = refit(&k.pts, &k.weight, &fit)?;
        }
        Some((fit, keep))
    };
    // The outer arc, then a cut symmetric about it: one-sided, the cut
    // would take the noise's inner tail alone (a clean limb of r 100 px
    // at σ 5 DN read 0.022 px wide).
    settle(start.clone(), -inside, outside)
        .and_then(|arc| settle(arc, -inside, inside))
        .unwrap_or(start)
}

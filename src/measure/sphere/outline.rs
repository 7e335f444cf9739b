//! The outline through a pass's limb points: a robust circle fit (an
//! ellipse where a wide-angle lens makes one), its inliers and scatter.

use glam::DVec2;

use crate::stats::middle;

use super::fit::{Ellipse, circle_through, fit_circle_from, fit_ellipse};
use super::outermost::{free_refit, outermost};
use super::points::{LimbPoints, weights};
use super::scatter::{arc_error, edge_sigma, offset_error, rms_of};
use super::{Circle, Pass, SphereOptions};

/// What a pass's outline fit is held to: the edge noise σ its scatter is
/// judged by, the rays cast, the fewest inliers, the options and the pass.
#[derive(Debug, Clone, Copy)]
pub(super) struct FitLimits<'a> {
    pub(super) sigma: f32,
    pub(super) rays: usize,
    pub(super) min_pts: usize,
    pub(super) opts: &'a SphereOptions,
    pub(super) pass: Pass,
    /// Whether the background around the limb is textured (its variation
    /// 3 px apart beyond 1.5 × the pixel noise's, see `limb::thresholds`).
    pub(super) textured: bool,
    /// The limb step's width read on the pass's rays (see
    /// [`Circle::edge_width`]).
    pub(super) edge_width: f64,
}

/// The outline through a ray's limb points: a circle, trimmed of outliers
/// (stickers at the limb, neighbours, highlights, rays where the limb has
/// no contrast against a textured wall) until the inlier set stops
/// changing; then, for a full-resolution pass whose circle scatters more
/// than the noise explains, an ellipse (a sphere off the axis of a
/// wide-angle lens images as one), kept when it explains the points and is
/// near round (a sphere 45° off the axis of a pinhole lens images with
/// axes in ratio 1/cos 45° ≈ 1.41; past 1.5 the "ellipse" is something
/// else: two touching beads, a shadow) and no arc of the limb fits a
/// circle more closely (see [`rather_ellipse`]). The ellipse's elongation widens
/// the next pass's band, so that its ends (up to 5 px off the mean circle
/// for a ball 40° off the axis of a 94° lens) stay inside the search.
/// A clean, well supported plain fit needs no consensus start (the common
/// case, and the cheap one); otherwise it starts from the consensus
/// (supported on 0.8 of its rays, past `BLUR_SUPPORT`: its width counts).
pub(super) fn fit_outline(
    pts: &[DVec2],
    contrast: &[f32],
    limits: &FitLimits,
) -> Option<(Circle, LimbPoints)> {
    let FitLimits {
        sigma,
        rays,
        min_pts,
        opts,
        pass,
        textured,
        edge_width,
    } = *limits;
    let precise = pass == Pass::Precise;
    let w = weights(contrast, textured);
    let residual = circle_residual;
    let (fit, keep) = start_fit(pts, &w, contrast, limits)?;
    // (The whole fit judges an ellipse and is the lens's evidence: see
    // `outermost`.)
    let whole = (
        rms_of(pts, &w, &keep, |p| residual(&fit, p)),
        edge_sigma(&keep, contrast, &w, sigma),
        keep.clone(),
    );
    let limb = whole.0 <= opts.rms_limit(whole.1, edge_width);
    let start = fit;
    // (Plain floors only: see `outermost`.)
    let (fit, keep) = match precise && !textured {
        true => outermost(pts, &w, (fit, keep), min_pts, limb, residual, free_refit),
        false => (fit, keep),
    };
    // (Half the arc's move counts in the error: see `outermost`.)
    let moved = 0.5 * (fit.0 - start.0).length().max((fit.1 - start.1).abs());
    let error_px = offset_error(pts, &w, &keep, |p| residual(&fit, p)).hypot(moved);
    let arc = precise.then(|| arc_error(pts, &w, &keep, fit)).flatten();
    let mut circle = Circle {
        center: fit.0,
        radius: fit.1,
        support: keep.iter().filter(|&&k| k).count() as f64 / rays as f64,
        rms: rms_of(pts, &w, &keep, |p| residual(&fit, p)),
        edge_sigma: edge_sigma(&keep, contrast, &w, sigma),
        error_px,
        radius_error_px: error_px.max(arc.unwrap_or(0.0)),
        edge_width,
        elongation: 0.0,
        axes: None,
    };
    let keep = whole.2;
    if precise && opts.axes && circle.support >= 0.5 {
        circle.axes = free_axes(&LimbPoints::kept(pts, &w, &keep));
    }
    let support = keep.iter().filter(|&&k| k).count() as f64 / rays as f64;
    let ellipse = (pass != Pass::Coarse)
        .then(|| {
            rather_ellipse(
                pts,
                &w,
                contrast,
                limits,
                (whole.0, whole.1, support),
                &circle,
            )
        })
        .flatten();
    Some(ellipse.unwrap_or((circle, LimbPoints::kept(pts, &w, &keep))))
}

/// The circle fit an outline starts from, with its inliers: the plain
/// trimmed fit where it is clean and well supported (or the pass is not
/// precise), else the trimmed fit from the consensus start (see
/// [`fit_outline`]).
fn start_fit(
    pts: &[DVec2],
    w: &[f64],
    contrast: &[f32],
    limits: &FitLimits,
) -> Option<((DVec2, f64), Vec<bool>)> {
    let plain = trimmed(
        pts,
        w,
        None,
        limits.min_pts,
        fit_circle_from,
        circle_residual,
    );
    let clean = plain.as_ref().is_some_and(|(f, k)| {
        let n = k.iter().filter(|&&x| x).count();
        let sigma = edge_sigma(k, contrast, w, limits.sigma);
        n as f64 >= 0.8 * limits.rays as f64
            && rms_of(pts, w, k, |p| circle_residual(f, p))
                <= limits.opts.rms_limit(sigma, limits.edge_width)
    });
    match plain {
        Some(p) if clean || limits.pass != Pass::Precise => Some(p),
        _ => trimmed(
            pts,
            w,
            consensus_circle(pts),
            limits.min_pts,
            fit_circle_from,
            circle_residual,
        ),
    }
}

/// A point's distance from a circle `(centre, radius)`: outside positive.
pub(super) fn circle_residual(fit: &(DVec2, f64), p: DVec2) -> f64 {
    (p - fit.0).length() - fit.1
}

/// The ellipse instead of the outline's circle `arc` (the outermost
/// arc's, or the whole fit's), where the whole circle fit scatters past
/// its limit (`whole`: its RMS, edge σ and support) and an ellipse fits
/// better ([`ellipse_instead`]): unless the arc's circle explains its
/// inliers and scatters less than the ellipse. A quarter of a light
/// bead's limb read 2.3 px inside on its shaded side scatters the whole
/// fit past the limit too, and an ellipse through all of it shrinks and
/// moves as that fit does, where the arc's circle is the limb (on the
/// small-bead map's best rig at r 20 px, 900 trials, within 2 % and 2
/// deg: 78.2 -> 79.7 %); a sphere off a lens's axis fits its ellipse
/// more closely than any arc of it fits a circle (closeups of 60 px at
/// 20 radii, 7 deg off the axis, read their axes 0.53 deg off at the
/// median with the arcs).
fn rather_ellipse(
    pts: &[DVec2],
    w: &[f64],
    contrast: &[f32],
    limits: &FitLimits,
    whole: (f64, f64, f64),
    arc: &Circle,
) -> Option<(Circle, LimbPoints)> {
    let past_limit = |rms: f64, sigma: f64| rms > limits.opts.rms_limit(sigma, arc.blur_width());
    if !past_limit(whole.0, whole.1) {
        return None;
    }
    let e = ellipse_instead(pts, w, contrast, limits, (whole.0, whole.2))?;
    let arc_clean = !past_limit(arc.rms, arc.edge_sigma);
    (!arc_clean || e.0.rms <= arc.rms).then_some(e)
}

/// The ellipse through the limb points where it fits them better than
/// the whole circle fit did (`whole`: its RMS and support), is no more
/// than 1.5 : 1 and keeps 0.9 of the circle's support: a sphere off the
/// axis of a wide-angle lens.
fn ellipse_instead(
    pts: &[DVec2],
    w: &[f64],
    contrast: &[f32],
    limits: &FitLimits,
    whole: (f64, f64),
) -> Option<(Circle, LimbPoints)> {
    let (e, ekeep) = trimmed(
        pts,
        w,
        None,
        limits.min_pts,
        |p, w, _| fit_ellipse(p, w),
        Ellipse::distance,
    )?;
    let erms = rms_of(pts, w, &ekeep, |p| e.distance(p));
    let support = ekeep.iter().filter(|&&k| k).count() as f64 / limits.rays as f64;
    if erms >= whole.0 || e.a > 1.5 * e.b || support < 0.9 * whole.1 {
        return None;
    }
    let error_px = offset_error(pts, w, &ekeep, |p| e.distance(p));
    let axes = limits.pass == Pass::Precise && limits.opts.axes && support >= 0.5;
    let circle = Circle {
        center: e.center,
        radius: (e.a * e.b).sqrt(),
        support,
        rms: erms,
        edge_sigma: edge_sigma(&ekeep, contrast, w, limits.sigma),
        error_px,
        radius_error_px: error_px,
        edge_width: limits.edge_width,
        elongation: 0.5 * (e.a - e.b),
        axes: axes.then(|| e.axes()),
    };
    Some((circle, LimbPoints::kept(pts, w, &ekeep)))
}

/// The free ellipse through an outline's inliers, as lens evidence (a
/// fit of a few hundred points: microseconds).
fn free_axes(inliers: &LimbPoints) -> Option<super::Axes> {
    fit_ellipse(&inliers.pts, &inliers.weight).map(|e| e.axes())
}

/// The points within 1 px of the circle through three of them that most
/// points agree with (64 triples spread around the ray order, so each spans
/// the visible arc): a start that strong edges inside the limb (bright
/// stickers on a dark limb, a neighbour) cannot drag, as they drag a least
/// squares fit of all points when half the limb has no contrast. `None` if
/// no triple gathers a third of the points.
pub(super) fn consensus_circle(pts: &[DVec2]) -> Option<Vec<bool>> {
    let n = pts.len();
    if n < 9 {
        return None;
    }
    let (mut best, mut best_count) = (None, n / 3);
    for k in 0..64usize {
        let a = (k * 7919) % n;
        let b = (a + n / 3 + k % 5) % n;
        let c = (a + 2 * n / 3 - k % 7) % n;
        let Some((center, r)) = circle_through(pts[a], pts[b], pts[c]) else {
            continue;
        };
        // Within 1 px of the circle, without a square root.
        let (lo, hi) = ((r - 1.0).max(0.0).powi(2), (r + 1.0).powi(2));
        let count = pts
            .iter()
            .filter(|p| (lo..=hi).contains(&(**p - center).length_squared()))
            .count();
        if count > best_count {
            best_count = count;
            best = Some((center, r));
        }
    }
    let (center, r) = best?;
    Some(
        pts.iter()
            .map(|p| ((*p - center).length() - r).abs() <= 1.0)
            .collect(),
    )
}

/// Robust fit: fit the points of `start` (all if `None`), then repeatedly
/// drop those farther than three robust σ (1.4826 × the median absolute
/// residual, at least 0.5 px) and refit, until the inlier set stops
/// changing (at most 6 rounds), each refit started from the last (`fit`'s
/// third argument: `None` for the first). Returns the model and which
/// points are inliers.
pub(super) fn trimmed<M>(
    pts: &[DVec2],
    w: &[f64],
    start: Option<Vec<bool>>,
    min_pts: usize,
    fit: impl Fn(&[DVec2], &[f64], Option<&M>) -> Option<M>,
    residual: impl Fn(&M, DVec2) -> f64,
) -> Option<(M, Vec<bool>)> {
    let mut keep = start.unwrap_or_else(|| vec![true; pts.len()]);
    let fit_kept = |keep: &[bool], from: Option<&M>| {
        let k = LimbPoints::kept(pts, w, keep);
        fit(&k.pts, &k.weight, from)
    };
    let mut model = fit_kept(&keep, None)?;
    for _ in 0..6 {
        let res: Vec<f64> = pts.iter().map(|p| residual(&model, *p)).collect();
        let mut abs: Vec<f64> = res
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(r, _)| r.abs())
            .collect();
        let mad = middle(&mut abs).unwrap_or(0.0);
        let cut = (3.0 * 1.4826 * mad).max(0.5);
        let next: Vec<bool> = res.iter().map(|r| r.abs() <= cut).collect();
        let n = next.iter().filter(|&&k| k).count();
        if n < min_pts {
            return None;
        }
        if next == keep {
            break;
        }
        keep = next;
        model = fit_kept(&keep, Some(&model))?;
    }
    Some((model, keep))
}

#[cfg(test)]
mod tests {
    use glam::DVec2;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    use super::super::scatter::{arc_error, offset_error, rms_of};

    /// 120 limb points on a circle of r 20 px about the origin, each read
    /// `off(angle)` px outward plus noise of σ `noise` (seeded).
    fn limb_points(off: impl Fn(f64) -> f64, noise: f64, seed: u64) -> Vec<DVec2> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let gauss = Normal::new(0.0, noise).unwrap();
        let n = 120;
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                DVec2::from_angle(a) * (20.0 + off(a) + gauss.sample(&mut rng))
            })
            .collect()
    }

    /// The offset error of [`limb_points`] about the true circle, and the
    /// RMS.
    fn errors(off: impl Fn(f64) -> f64, noise: f64) -> (f64, f64) {
        let pts = limb_points(off, noise, 4);
        let (w, keep) = (vec![1.0; pts.len()], vec![true; pts.len()]);
        let residual = |p: DVec2| p.length() - 20.0;
        (
            offset_error(&pts, &w, &keep, residual),
            rms_of(&pts, &w, &keep, residual),
        )
    }

    #[test]
    fn noise_on_every_ray_averages_over_the_outline() {
        // σ 0.3 px on 120 rays moves a fit by about 0.3 / √120 = 0.027 px.
        let (e, rms) = errors(|_| 0.0, 0.3);
        assert!((rms - 0.3).abs() < 0.05, "rms {rms}");
        assert!(e > 0.015 && e < 0.06, "offset error {e}");
    }

    #[test]
    fn a_misread_arc_counts_whole() {
        // A quarter of the limb read 1 px inside (a shaded side read on
        // its terminator), with σ 0.1 px noise: shared by neighbours, so
        // almost all of the RMS (0.5 px) stays.
        let arc = |a: f64| {
            if a < std::f64::consts::FRAC_PI_2 {
                -1.0
            } else {
                0.0
            }
        };
        let (e, rms) = errors(arc, 0.1);
        assert!((rms - 0.51).abs() < 0.03, "rms {rms}");
        assert!(e > 0.9 * rms && e <= rms, "offset error {e} of rms {rms}");
    }

    /// [`limb_points`] fitted: the fit's radius error, its offset error
    /// about itself, and the halves' spread.
    fn fitted(off: impl Fn(f64) -> f64, noise: f64, seed: u64) -> (f64, f64, f64) {
        let pts = limb_points(off, noise, seed);
        let (w, keep) = (vec![1.0; pts.len()], vec![true; pts.len()]);
        let (c, r) = super::super::fit::fit_circle_weighted(&pts, &w).unwrap();
        let residual = |p: DVec2| (p - c).length() - r;
        (
            r - 20.0,
            offset_error(&pts, &w, &keep, residual),
            arc_error(&pts, &w, &keep, (c, r)).unwrap(),
        )
    }

    #[test]
    fn the_outermost_arc_of_a_clean_limb_is_the_whole_fit() {
        // (The limb misread inside, which it mends, is a rendered bead's:
        // `tests/limb.rs`. On 120 points with σ 0.1 px noise it keeps the
        // plain fit: measured within 0.001 px of it on each seed.)
        let residual = |f: &(DVec2, f64), p: DVec2| (p - f.0).length() - f.1;
        for seed in 0..5 {
            let pts = limb_points(|_| 0.0, 0.1, seed);
            let w = vec![1.0; pts.len()];
            let plain =
                super::trimmed(&pts, &w, None, 30, super::fit_circle_from, residual).unwrap();
            let ((c, r), _) = super::outermost(
                &pts,
                &w,
                plain.clone(),
                30,
                true,
                residual,
                super::free_refit,
            );
            let ((c0, r0), _) = plain;
            assert!(
                (r - r0).abs() < 0.005 && (c - c0).length() < 0.005,
                "{r} {c} against {r0} {c0}"
            );
            assert!((r - 20.0).abs() < 0.02 && c.length() < 0.03, "{r} {c}");
        }
    }

    #[test]
    fn one_step_halves_match_converged_fits() {
        // Each half fitted to convergence on its own points, against the
        // one Gauss–Newton step from the whole fit, on a side read 1 px
        // inside and on noise alone.
        let side = |a: f64| if a.cos() < 0.0 { -1.0 } else { 0.0 };
        for (off, seed) in [(&side as &dyn Fn(f64) -> f64, 4), (&|_| 0.0, 1)] {
            let pts = limb_points(off, 0.1, seed);
            let (w, keep) = (vec![1.0; pts.len()], vec![true; pts.len()]);
            let (c, r) = super::super::fit::fit_circle_weighted(&pts, &w).unwrap();
            let radii: Vec<f64> = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y]
                .iter()
                .map(|f| {
                    let half: Vec<DVec2> = pts
                        .iter()
                        .copied()
                        .filter(|p| (*p - c).dot(*f) > 0.0)
                        .collect();
                    super::super::fit::fit_circle_weighted(&half, &vec![1.0; half.len()])
                        .unwrap()
                        .1
                })
                .collect();
            let mean = radii.iter().sum::<f64>() / 4.0;
            let sd = (radii.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
            let step = arc_error(&pts, &w, &keep, (c, r)).unwrap();
            // (Measured: 0.3546 / 0.3543 px on the side, 0.0435 / 0.0433
            // px on noise.)
            assert!(
                (step - sd).abs() < 0.002 + 0.01 * sd,
                "one step {step}, converged {sd}"
            );
        }
    }

    #[test]
    fn a_side_read_inside_parts_the_halves_fits() {
        // The left half read 1 px inside: the fit shrinks by about half a
        // pixel and moves toward the right, and absorbs the misread: its
        // residuals' offset error is well under the radius's error; the
        // halves' fits differ by about as much as it is off.
        let side = |a: f64| if a.cos() < 0.0 { -1.0 } else { 0.0 };
        // (Measured: -0.50 px off, offset error 0.19 px, halves 0.35 px.)
        let (dr, e, arc) = fitted(side, 0.1, 4);
        assert!(dr < -0.4, "radius error {dr}");
        assert!(e < 0.7 * dr.abs(), "offset error {e} against {dr}");
        assert!(arc > 0.6 * dr.abs(), "halves' error {arc} against {dr}");
        // Noise alone: the halves' error is of the noise's size on a
        // half-arc fit, a few hundredths of a pixel (measured 0.026-0.043
        // px, where the whole fit is off by 0.013 px at most: the halves
        // err wide, by about 3 x; the random rigs' intervals held 97.0 %
        // with the halves and without).
        for seed in 0..5 {
            let (dr, e, arc) = fitted(|_| 0.0, 0.1, seed);
            assert!(arc < 0.05, "halves' error {arc} (offset {e}, radius {dr})");
        }
    }
}

//! How limb points scatter about an outline fit: the weighted RMS, the
//! errors of the outline as a whole (its offset, its radius between the
//! limb's halves) and the edge noise the scatter is judged by.

use glam::DVec2;
use nalgebra::{Matrix3, Vector3};

/// Weighted RMS of `residual` over the inliers (weights `w`, see
/// [`LimbPoints`]): the scatter of the points the fit leans on.
pub(super) fn rms_of(
    pts: &[DVec2],
    w: &[f64],
    keep: &[bool],
    residual: impl Fn(DVec2) -> f64,
) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for ((p, w), _) in pts.iter().zip(w).zip(keep).filter(|(_, k)| **k) {
        s += w * residual(*p).powi(2);
        n += w;
    }
    if n > 0.0 { (s / n).sqrt() } else { 0.0 }
}

/// How far the outline may sit off the limb as a whole, pixels (see
/// [`Circle::error_px`]). The inliers' residuals, in ray order, hold a
/// part that neighbouring rays share (the limb read inside along an arc:
/// a shaded side read on its terminator, a rise taken for the step) and
/// a part they do not (each ray's noise). Half the mean square difference
/// of neighbours' residuals estimates the unshared part's variance `v`
/// (neighbours 1.5 px apart share some of their pixels' noise too, so it
/// errs small, and the error it leaves errs large); the shared part
/// `rms² − v` moves a fit of the whole outline with it, the unshared part
/// only by `v` over the inliers. Weighted as [`rms_of`] weighs them.
pub(super) fn offset_error(
    pts: &[DVec2],
    w: &[f64],
    keep: &[bool],
    residual: impl Fn(DVec2) -> f64,
) -> f64 {
    let kept: Vec<(f64, f64)> = pts
        .iter()
        .zip(w)
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|((p, w), _)| (residual(*p), *w))
        .collect();
    let n: f64 = kept.iter().map(|(_, w)| w).sum();
    if kept.len() < 3 || n <= 0.0 {
        return rms_of(pts, w, keep, residual);
    }
    let mean_square = kept.iter().map(|(r, w)| w * r * r).sum::<f64>() / n;
    let (mut d, mut m) = (0.0, 0.0);
    for (a, b) in kept.iter().zip(kept.iter().cycle().skip(1)) {
        let wab = a.1.min(b.1);
        d += wab * (a.0 - b.0).powi(2);
        m += wab;
    }
    let unshared = if m > 0.0 {
        (0.5 * d / m).min(mean_square)
    } else {
        mean_square
    };
    let effective = n * n / kept.iter().map(|(_, w)| w * w).sum::<f64>();
    (mean_square - unshared + unshared / effective)
        .max(0.0)
        .sqrt()
}

/// How far the outline's radius moves between fits to each half of the
/// limb in turn (the halves facing the four image directions from the
/// whole fit's centre): the four radii's standard deviation, pixels;
/// `None` where a half holds fewer than 8 inliers or under 0.4 of them:
/// the halves compare the limb's sides only where it is seen all round
/// (on a limb cut by a crop, each half's fit errs by its own arc's
/// geometry: SpinDOE's crops cut inside the ball went 151 -> 97 windows
/// `ok` without this bound). A limb misread inward along a whole side (a
/// light bead's shaded edge against a floor as bright as it, read on its
/// terminator) pulls the fitted circle toward it, and the fit absorbs
/// most of the misread: its residuals, and `offset_error`, show less than
/// the radius is off (measured on the default sweep: radii 0.7-1.0 px
/// short where the offset error gave 0.2-0.4 px). The half away from that
/// side fits the limb where it is, the half on it where it was misread,
/// and the fits differ by about the misread.
///
/// Each half's fit is one Gauss–Newton step from the whole `fit` (the
/// geometric fit's normal equations, as in `fit_circle_weighted`), all
/// four summed in one pass over the points: the halves sit within a
/// pixel or so of the whole fit, where one step leaves an error of order
/// δ² / r, under a thousandth of a pixel on a side read 1 px inside (in the
/// test).
pub(super) fn arc_error(pts: &[DVec2], w: &[f64], keep: &[bool], fit: (DVec2, f64)) -> Option<f64> {
    let (center, radius) = fit;
    // Per half (+X, +Y, -X, -Y): JᵀWJ's six sums, JᵀW r's three, count.
    let mut sums = [[0.0f64; 9]; 4];
    let mut count = [0usize; 4];
    for ((p, &wi), _) in pts.iter().zip(w).zip(keep).filter(|(_, k)| **k) {
        let d = *p - center;
        let len = d.length().max(1e-12);
        let (res, u) = (len - radius, d / len);
        let row = [
            u.x * u.x,
            u.x * u.y,
            u.y * u.y,
            u.x,
            u.y,
            1.0,
            u.x * res,
            u.y * res,
            res,
        ];
        let halves = [
            (d.x > 0.0).then_some(0),
            (d.y > 0.0).then_some(1),
            (d.x < 0.0).then_some(2),
            (d.y < 0.0).then_some(3),
        ];
        for h in halves.into_iter().flatten() {
            count[h] += 1;
            for (s, v) in sums[h].iter_mut().zip(row) {
                *s += wi * v;
            }
        }
    }
    let kept = keep.iter().filter(|k| **k).count() as f64;
    let mut radii = [0.0f64; 4];
    for ((r, s), &n) in radii.iter_mut().zip(&sums).zip(&count) {
        if n < 8 || (n as f64) < 0.4 * kept {
            return None;
        }
        // Residuals |p - c| - r with the Jacobian rows (-u.x, -u.y, -1).
        let [xx, xy, yy, x, y, one, xr, yr, r1] = *s;
        let jtj = Matrix3::new(xx, xy, x, xy, yy, y, x, y, one);
        let step = jtj.lu().solve(&Vector3::new(xr, yr, r1))?;
        *r = radius + step[2];
    }
    let mean = radii.iter().sum::<f64>() / 4.0;
    let var = radii.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / 3.0;
    var.is_finite().then(|| var.sqrt())
}

/// The limb points' scatter that the image noise alone predicts, pixels:
/// a crossing of a step of height `d` (per pixel) under noise σ lands
/// within about σ / d of the edge, and the two levels it is taken between
/// are each means of 4 noisy samples, which adds half as much again; RMS
/// over the inlier rays, weighted by `w` as [`rms_of`] weighs the
/// residuals.
pub(super) fn edge_sigma(keep: &[bool], contrast: &[f32], w: &[f64], sigma: f32) -> f64 {
    let (mut s, mut n) = (0.0f64, 0.0f64);
    for ((_, &d), &w) in keep.iter().zip(contrast).zip(w).filter(|((k, _), _)| **k) {
        s += w * (1.5 * f64::from(sigma) / f64::from(d.max(1e-3))).powi(2);
        n += w;
    }
    if n > 0.0 { (s / n).sqrt() } else { 0.0 }
}

//! Blob statistics: the paper's pixel mean, the sphere-surface centre,
//! whether the outline is cut, the local contrast of level marks.

use glam::{DVec2, DVec3};

use crate::measure::image::{Image, Luma};
use crate::measure::lift::SphereLift;
use crate::measure::sphere::{Circle, CoveredArc};

use super::labels::label_runs;
use super::soft::soft_corrections;
use super::{Blob, StickerOptions};
use crate::stats::middle;

/// A pixel whose centre lies within half a pixel of the fitted limb is a
/// pixel the limb crosses: a blob reaching it is cut (its visible part
/// moves on the body as it turns). A cut blob's outermost pixel can sit up
/// to a pixel inside along a row; such a blob is near the limb, and the
/// horizon test ([`HORIZON_MARGIN_DEG`]) or the view angle tells it cut.
const CUT_MARGIN_PX: f64 = 0.5;

/// How far short of the horizon a blob near the limb must end to count as
/// whole, degrees. A cap of angular radius ρ about θ from the view is whole
/// while θ + ρ ≤ 90°; the visible part of a cut one, read as a cap of its
/// area about its centre, reaches 91° or more once its centre has moved
/// by 1° (computed for caps of 7.5–30°). The blobs' own reach is read
/// about 0.4° short (cap radii from the surface area of rendered 7.5°
/// stickers: 7.15° median), hence 2° rather than 0.
const HORIZON_MARGIN_DEG: f64 = 2.0;

/// The blobs of one class's mask; a blob touching a `blind` pixel (too
/// dark to judge: the sticker may go on there unseen) counts as cut.
pub(super) fn class_blobs(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
    (u0, v0, w, h): (usize, usize, usize, usize),
    (m, blind): (&[bool], &[bool]),
    opts: &StickerOptions,
) -> Vec<Blob> {
    let (runs, n) = label_runs(m, w, h);
    let (img_w, img_h) = image.dims();
    let mut acc: Vec<Acc> = (0..n).map(|_| Acc::default()).collect();
    let near_r = circle.radius - opts.limb_margin_px;
    let limb_r = circle.radius - CUT_MARGIN_PX;
    for run in &runs {
        let a = &mut acc[run.label as usize - 1];
        let v = (v0 + run.v) as f64;
        for i in run.u0..run.u1 {
            let u = (u0 + i) as f64;
            a.n += 1;
            a.su += u;
            a.sv += v;
            let off = DVec2::new(u, v) - circle.center;
            if off.length_squared() > near_r * near_r {
                a.arc.widen(off.y.atan2(off.x));
            }
            let d = lift.direction(DVec2::new(u, v));
            // Each pixel covers surface area ∝ 1/z' (foreshortening); cap it at the limb.
            let weight = 1.0 / d.z.max(0.1);
            a.dir += d * weight;
            a.area += weight;
            a.lum_in += image.luma(u0 + i, v0 + run.v) as f64;
        }
        // The surface just beside the run (2-3 px past each end, outside
        // the blend ring of the mark's edge), where it is not the mask.
        let row = run.v * w;
        for i in [
            run.u0.wrapping_sub(3),
            run.u0.wrapping_sub(2),
            run.u1 + 1,
            run.u1 + 2,
        ] {
            if i < w && !m[row + i] && !blind[row + i] {
                a.lum_ring += image.luma(u0 + i, v0 + run.v) as f64;
                a.n_ring += 1;
            }
        }
        // A run's farthest pixels from the centre are its ends.
        let far = |i: usize| (DVec2::new((u0 + i) as f64, v) - circle.center).length();
        let (fu, fv) = (u0 + run.u0, v0 + run.v);
        let frame_edge = fu == 0 || u0 + run.u1 >= img_w || fv == 0 || fv + 1 >= img_h;
        // Blind pixels within 2 px of the run (a highlight's core sits past
        // the blend ring at the sticker's edge).
        let (c0, c1) = (run.u0.saturating_sub(2), (run.u1 + 2).min(w));
        let unseen = (run.v.saturating_sub(2)..(run.v + 3).min(h))
            .any(|j| blind[j * w + c0..j * w + c1].iter().any(|&b| b));
        let reach = far(run.u0).max(far(run.u1 - 1));
        if frame_edge || unseen || reach > limb_r {
            a.limb = true;
        }
        a.near |= reach > near_r;
    }
    // The surface centre with the edge pixels counted by their cover (see
    // `soft`); the paper's pixel mean stays binary.
    let soft = soft_corrections(
        image,
        (circle, lift),
        (u0, v0, w, h),
        (&runs, n, opts.min_area_px),
        (m, blind),
    );
    for (a, s) in acc.iter_mut().zip(soft) {
        if let Some(d) = s {
            a.dir += d;
        }
    }
    let mut blobs = blobs_of(acc, circle, lift, opts);
    mark_merged(&mut blobs);
    blobs
}

/// One blob's sums over its pixels (see [`class_blobs`]).
#[derive(Default)]
struct Acc {
    n: usize,
    su: f64,
    sv: f64,
    dir: DVec3,
    area: f64,
    limb: bool,
    near: bool,
    lum_in: f64,
    lum_ring: f64,
    n_ring: usize,
    arc: Span,
}

/// The angles about the sphere's centre that a blob's pixels within
/// `limb_margin_px` of the limb take: the first one's, and the least and
/// most of the others' offsets from it (within a half turn either way).
#[derive(Default)]
struct Span(Option<(f64, f64, f64)>);

impl Span {
    fn widen(&mut self, angle: f64) {
        use std::f64::consts::{PI, TAU};
        match &mut self.0 {
            None => self.0 = Some((angle, 0.0, 0.0)),
            Some((first, lo, hi)) => {
                let d = (angle - *first + PI).rem_euclid(TAU) - PI;
                (*lo, *hi) = (lo.min(d), hi.max(d));
            }
        }
    }

    /// The arc of the limb the pixels cover, widened by [`ARC_MARGIN_PX`]
    /// at either end on a limb of `radius` px.
    fn arc(&self, radius: f64) -> Option<CoveredArc> {
        let (first, lo, hi) = self.0?;
        let m = ARC_MARGIN_PX / radius;
        Some(CoveredArc {
            from: first + lo - m,
            to: first + hi + m,
        })
    }
}

/// How far past its outermost pixels' centres a mark covers the limb, px:
/// half a pixel for the pixel's own width, half for the blend of the
/// mark's edge (its mask takes the pixels it covers more than half).
const ARC_MARGIN_PX: f64 = 1.0;

/// The blobs of at least `opts.min_area_px` pixels from their sums.
fn blobs_of(acc: Vec<Acc>, circle: &Circle, lift: &SphereLift, opts: &StickerOptions) -> Vec<Blob> {
    let r2 = circle.radius * circle.radius;
    let view = lift.direction(circle.center);
    let cos_max_view = opts.max_view_angle_deg.to_radians().cos();
    let horizon = lift.horizon() - HORIZON_MARGIN_DEG.to_radians();
    acc.into_iter()
        .filter(|a| a.n >= opts.min_area_px)
        .map(|a| {
            let mean = DVec2::new(a.su / a.n as f64, a.sv / a.n as f64);
            let surface_dir = a.dir.normalize_or_zero();
            let mean_dir = lift.direction(mean);
            let too_far = surface_dir.dot(view) < cos_max_view;
            let surface_area = a.area / r2;
            // A cap whose visible part, as a cap of its area about its
            // centre, reaches past the horizon is cut there (asked only of
            // blobs near the limb).
            let reach = || {
                surface_dir.dot(view).clamp(-1.0, 1.0).acos()
                    + (1.0 - surface_area / std::f64::consts::TAU)
                        .clamp(-1.0, 1.0)
                        .acos()
            };
            let cut = a.limb || too_far || (a.near && reach() > horizon);
            Blob {
                area_px: a.n,
                mean_px: mean,
                surface_dir,
                mean_dir,
                at_limb: cut,
                near_limb: a.near && !cut,
                surface_area,
                limb_arc: a.arc.arc(circle.radius),
                merged: false,
                class: 0,
                local_ratio: (a.n_ring > 0 && a.lum_ring > 0.0)
                    .then(|| (a.lum_in / a.n as f64) / (a.lum_ring / a.n_ring as f64)),
            }
        })
        .collect()
}

/// Touching stickers merge into one blob whose centre is neither's: a
/// blob of more than 1.7 x the median whole blob's surface area is
/// marked merged (with at least 3 whole blobs to take a median of).
fn mark_merged(blobs: &mut [Blob]) {
    let mut whole: Vec<f64> = blobs
        .iter()
        .filter(|b| !b.at_limb && !b.near_limb)
        .map(|b| b.surface_area)
        .collect();
    if whole.len() >= 3 {
        let median = middle(&mut whole).unwrap_or(0.0);
        for b in blobs.iter_mut() {
            b.merged = b.surface_area > 1.7 * median;
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use super::{Acc, blobs_of};
    use crate::measure::lift::Lifter;
    use crate::measure::sphere::Circle;
    use crate::measure::stickers::StickerOptions;

    /// A blob near the limb (its pixels within the margin, none within
    /// half a pixel) whose surface centre is `theta_deg` from the view and
    /// whose surface area is a cap of `rho_deg`.
    fn near_blob(theta_deg: f64, rho_deg: f64) -> Acc {
        let (t, r) = (theta_deg.to_radians(), rho_deg.to_radians());
        let area = std::f64::consts::TAU * (1.0 - r.cos());
        Acc {
            n: 40,
            su: 40.0 * 100.0,
            sv: 40.0 * 60.0,
            dir: DVec3::new(t.sin(), 0.0, t.cos()),
            area: area * 1600.0,
            near: true,
            ..Acc::default()
        }
    }

    #[test]
    fn a_near_blob_reaching_past_the_horizon_is_cut() {
        // r 40 px, orthographic: the horizon is 90°, less the 2° margin.
        let c = Circle::given(DVec2::new(60.0, 60.0), 40.0);
        let lift = Lifter::Orthographic.for_circle(&c);
        let opts = StickerOptions::default();
        // Whole: a 15° cap about 65° (its edge at 80°); cut: the visible
        // part of a 25° cap about 70° (centre 68.7°, a cap of 24.3°).
        let b = blobs_of(
            vec![near_blob(65.0, 15.0), near_blob(68.7, 24.3)],
            &c,
            &lift,
            &opts,
        );
        assert!(b[0].near_limb && !b[0].at_limb, "{:?}", b[0]);
        assert!(b[1].at_limb && !b[1].near_limb, "{:?}", b[1]);
        // An 18° cap about 69° ends at 87°: whole; at 71°, past 88°: cut.
        let b = blobs_of(
            vec![near_blob(69.0, 18.0), near_blob(71.0, 18.0)],
            &c,
            &lift,
            &opts,
        );
        assert!(b[0].near_limb && !b[0].at_limb && b[1].at_limb, "{b:?}");
    }
}

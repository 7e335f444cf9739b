//! Blob statistics: the paper's pixel mean, the sphere-surface centre,
//! whether the outline is cut, the local contrast of level marks.

use glam::{DVec2, DVec3};

use crate::measure::image::{Image, Luma};
use crate::measure::lift::SphereLift;
use crate::measure::sphere::Circle;

use super::labels::label_runs;
use super::{Blob, StickerOptions};
use crate::stats::middle;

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
    let limb_r = circle.radius - opts.limb_margin_px;
    for run in &runs {
        let a = &mut acc[run.label as usize - 1];
        let v = (v0 + run.v) as f64;
        for i in run.u0..run.u1 {
            let u = (u0 + i) as f64;
            a.n += 1;
            a.su += u;
            a.sv += v;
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
        if frame_edge || unseen || far(run.u0).max(far(run.u1 - 1)) > limb_r {
            a.limb = true;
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
    lum_in: f64,
    lum_ring: f64,
    n_ring: usize,
}

/// The blobs of at least `opts.min_area_px` pixels from their sums.
fn blobs_of(acc: Vec<Acc>, circle: &Circle, lift: &SphereLift, opts: &StickerOptions) -> Vec<Blob> {
    let r2 = circle.radius * circle.radius;
    let view = lift.direction(circle.center);
    let cos_max_view = opts.max_view_angle_deg.to_radians().cos();
    acc.into_iter()
        .filter(|a| a.n >= opts.min_area_px)
        .map(|a| {
            let mean = DVec2::new(a.su / a.n as f64, a.sv / a.n as f64);
            let surface_dir = a.dir.normalize_or_zero();
            let mean_dir = lift.direction(mean);
            let too_far = surface_dir.dot(view) < cos_max_view;
            Blob {
                area_px: a.n,
                mean_px: mean,
                surface_dir,
                mean_dir,
                at_limb: a.limb || too_far,
                surface_area: a.area / r2,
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
        .filter(|b| !b.at_limb)
        .map(|b| b.surface_area)
        .collect();
    if whole.len() >= 3 {
        let median = middle(&mut whole).unwrap_or(0.0);
        for b in blobs.iter_mut() {
            b.merged = b.surface_area > 1.7 * median;
        }
    }
}

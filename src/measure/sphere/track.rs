//! Re-finding a sphere near its predicted circle without a Hough
//! transform, and holding its size when only part of the limb is seen.

use crate::measure::image::Luma;

use super::fit::fit_center_at_radius;
use super::limb::{limb_points, refine, refine_once};
use super::{Circle, Pass, SphereOptions};

/// Re-finds a sphere near its predicted circle without a Hough transform;
/// `None` if the refined circle lacks support or jumped in size.
pub fn track<L: Luma>(luma: &L, predicted: &Circle, opts: &SphereOptions) -> Option<Circle> {
    // A good prediction needs only narrow precise passes, each around the
    // last fit while it still moves (a prediction off by a few pixels
    // converges in two or three); otherwise the full two-band refinement.
    let mut quick: Option<Circle> = None;
    for _ in 0..4 {
        let from = quick.unwrap_or(*predicted);
        let Some(c) = refine_once(
            luma,
            from.center,
            from.radius,
            from.band(),
            Pass::Precise,
            opts,
        ) else {
            quick = None;
            break;
        };
        let moved = (c.center - from.center).length() + (c.radius - from.radius).abs();
        quick = Some(c);
        if moved < 0.5 {
            break;
        }
    }
    let quick = quick.filter(|c| {
        (c.center - predicted.center).length() < 0.25 * predicted.radius
            && c.rms <= opts.rms_limit(c.edge_sigma, c.blur_width())
    });
    let c = match quick {
        Some(c) => c,
        None => refine(luma, predicted.center, predicted.radius, opts)?,
    };
    let ok = c.support >= opts.min_support
        && (c.radius - predicted.radius).abs() < 0.15 * predicted.radius + 1.0
        && (c.center - predicted.center).length() < 0.5 * predicted.radius;
    ok.then_some(c)
}

/// [`track`], then, when only part of the limb is seen (support below
/// 0.9: a limb too dark against the background on one side, a neighbour,
/// the frame edge), the centre refitted with the radius held at
/// `radius_px`, the sphere's radius from earlier frames. On a partial arc
/// the centre and radius of a free fit trade off (measured on a half-seen
/// bead: the centre jittered by 0.5 px from frame to frame with the radius
/// by 0.6 px, in step); the sphere's size does not change between frames.
/// Returns the refined circle (radius `radius_px`, or the free fit when
/// the limb is well seen) and the free fit's radius.
pub(crate) fn track_sized<L: Luma>(
    luma: &L,
    predicted: &Circle,
    radius_px: Option<f64>,
    opts: &SphereOptions,
) -> Option<(Circle, f64)> {
    let c = track(luma, predicted, opts)?;
    let free = c.radius;
    let Some(r) = radius_px.filter(|r| (r - free).abs() < 0.1 * free + 1.0) else {
        return Some((c, free));
    };
    if c.support >= 0.9 {
        return Some((c, free));
    }
    let Some(limb) = limb_points(luma, &c, opts) else {
        return Some((c, free));
    };
    match fit_center_at_radius(&limb.pts, &limb.weight, r, c.center) {
        Some(center) => Some((
            Circle {
                center,
                radius: r,
                ..c
            },
            free,
        )),
        None => Some((c, free)),
    }
}

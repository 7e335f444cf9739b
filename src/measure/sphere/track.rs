//! Re-finding a sphere near its predicted circle without a Hough
//! transform, and holding its size when only part of the limb is seen.

use glam::DVec2;

use crate::measure::image::Luma;

use super::fit::fit_center_at_radius;
use super::limb::{MIN_TERMINATOR_PX, limb_points, refine, refine_once};
use super::outermost::outermost;
use super::outline::circle_residual;
use super::points::LimbPoints;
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
/// the limb is well seen) and the free fit's radius. The centre is
/// [`held_center`]'s: the least-squares one at the held radius, or that
/// of the limb's outermost consistent arc where an arc of it reads inside.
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
    let Some(center) = held_center(&limb, r, c.center) else {
        return Some((c, free));
    };
    let circle = Circle {
        center,
        radius: r,
        ..c
    };
    Some((circle, free))
}

/// The centre of the circle of radius `r` through the limb points, by
/// least squares from `start` (the free fit's centre), unless an arc of
/// them reads inside it as a terminator does ([`MISREAD_SHARE`] of the
/// points more than [`MIN_TERMINATOR_PX`] inside): then that of the
/// limb's outermost consistent arc ([`outermost`] with the radius held),
/// from `start`. Where only part of the limb is seen, what is seen of it
/// is often misread inside along an arc (a light bead's shaded side read
/// on its terminator, dark marks on the limb), and a least-squares centre
/// at the true radius moves toward that arc by half the misread or more;
/// at a held radius the arc cannot shrink to fit it, so dropping the
/// readings inside is mostly safe on a grain wall too (whose edges read outside:
/// the free outline does not move there). Measured on the small-bead
/// map's best rig at r 20 px (900 trials, within 2 % and 2 deg): 79.7 %
/// with the least-squares centre, 82.8 % with the arc started from it,
/// 84.9 % started from the free fit's centre, 83.6 % with the arc only
/// where the limb is misread (an arc of a closeup's limb, 60 px at 20
/// radii 7 deg off an unknown lens's axis, whose points scatter 0.3 px
/// about the held circle without reading inside, put its axes 0.53 deg
/// off at the median, against 0.22 deg).
fn held_center(limb: &LimbPoints, r: f64, start: DVec2) -> Option<DVec2> {
    let ls = fit_center_at_radius(&limb.pts, &limb.weight, r, start)?;
    let residual = circle_residual;
    let inside = (limb.pts.iter())
        .filter(|p| residual(&(ls, r), **p) < -MIN_TERMINATOR_PX)
        .count();
    if (inside as f64) < MISREAD_SHARE * limb.pts.len() as f64 {
        return Some(ls);
    }
    let at_radius = |p: &[DVec2], w: &[f64], f: &(DVec2, f64)| {
        fit_center_at_radius(p, w, r, f.0).map(|c| (c, r))
    };
    let start = ((start, r), vec![true; limb.pts.len()]);
    let (arc, _) = outermost(&limb.pts, &limb.weight, start, 6, true, residual, at_radius);
    Some(arc.0)
}

/// The share of a held outline's points that must read inside it for the
/// limb to count as misread (see [`held_center`]): 1 in 10. Measured at
/// shares of 0.05, 0.075 and 0.1: the small-bead rig there 84.4, 84.1 and
/// 83.6 % within 2 % and 2 deg (r 15 px: 67.2, 66.9, 66.3 %; 82.0 % at
/// r 20 px wherever the points scatter past the outline's limit, 84.6 %
/// past 2.5 σ of the edge noise); the real SpinDOE crops cut inside the
/// ball against its full frames, worst window 3.7, 3.4 and 2.6 % apart
/// in |ω| (2.1 % with the least-squares centre always); a foreign
/// rolling bead on a grain wall, whose edges read outside the limb too,
/// axis 0.95, 1.12 and 0.84 deg off (0.84 with it always); the closeups'
/// axes 0.29, -, 0.22 deg off (0.53 deg past 2.5 σ).
const MISREAD_SHARE: f64 = 0.1;

#[cfg(test)]
mod tests {
    use glam::DVec2;
    use rand::{Rng, SeedableRng};

    use super::super::fit::fit_center_at_radius;
    use super::super::points::LimbPoints;
    use super::held_center;

    /// Limb points of a circle of r 20 px at the origin over the 0.6 of
    /// the limb a partial outline sees (as on the small-bead map, support
    /// 0.6), with uniform noise of σ 0.2 px, the first third of them read 2.3 px
    /// inside (a light bead's shaded side read on its terminator, as
    /// measured on a rendered one).
    fn partial_limb(seed: u64) -> LimbPoints {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let n = 50;
        let pts: Vec<DVec2> = (0..n)
            .map(|i| {
                let a = 0.6 * std::f64::consts::TAU * i as f64 / n as f64;
                let misread = if i < n / 3 { -2.3 } else { 0.0 };
                let noise = rng.gen_range(-0.35..0.35);
                DVec2::from_angle(a) * (20.0 + misread + noise)
            })
            .collect();
        LimbPoints {
            weight: vec![1.0; pts.len()],
            pts,
        }
    }

    #[test]
    fn a_held_radius_centre_keeps_off_an_arc_read_inside() {
        for seed in 0..5 {
            let limb = partial_limb(seed);
            // The least-squares centre at the true radius moves toward the
            // misread arc; the outermost arc's stays on the limb (from a
            // start 0.5 px off, as a free fit's is).
            let ls = fit_center_at_radius(&limb.pts, &limb.weight, 20.0, DVec2::ZERO).unwrap();
            let held = held_center(&limb, 20.0, DVec2::new(0.3, -0.4)).unwrap();
            assert!(ls.length() > 0.4, "least squares {ls}");
            assert!(held.length() < 0.15, "held {held} (least squares {ls})");
        }
    }
}

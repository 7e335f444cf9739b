//! Re-finding a sphere near its predicted circle without a Hough
//! transform, and holding its size when only part of the limb is seen.

use glam::DVec2;

use crate::measure::image::Luma;

use super::fit::fit_center_at_radius;
use super::limb::{MIN_TERMINATOR_PX, Rays, limb_pass, limb_points, refine, refine_once};
use super::outermost::outermost;
use super::outline::circle_residual;
use super::points::LimbPoints;
use super::{Circle, CoveredArc, Pass, SphereOptions};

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

/// `circle` refitted without the limb's rays through marks (`covered`,
/// arcs of the limb that marks the frame's segmentation found reach),
/// where only part of the limb is seen and the rays there read the limb
/// inside the refitted circle, as a dark mark's inner edge does: a limb
/// ray that crosses a mark darker than the background reads its inner
/// edge, 1-3 px inside on small beads (on a grain wall, where the outline
/// does not move out to its outermost arc, they pull a bead's centre off
/// and shrink its radius). Returns the refitted circle, its radius held at
/// `radius_px` as [`track_sized`] holds it (centre by [`held_center`]),
/// and the free fit's radius; `None` where nothing is covered, the refit
/// fails or moves by a tenth of the radius, the uncovered limb is seen on
/// 0.9 of its rays or more (no radius to hold), or the covered rays did
/// not read inside (half of them or more by [`MIN_TERMINATOR_PX`]: a mark
/// on a bright floor, or a light one, leaves the limb's step where it is).
///
/// Measured (small-bead rig and the random rigs of the error bars' test,
/// see `measurer::observe::uncovered`): refitting whole limbs too read
/// the small-bead rig 0.2 points better, but the random rigs' axis
/// intervals then held the truth in 98.1 % (the honest bound is 98 %):
/// where the limb is all seen, its trim already drops most rays across
/// marks. Without the misread test the rig read 1.4 points better, but
/// real and foreign frames worse: a foreign bead rolling on a grain wall
/// had its axis 1.20 deg off (0.84 deg without the refit, and with it),
/// SpinDOE's worst window against the ball's turns went to -2.05 %
/// (+1.95 %), its crops' worst window against its full frames to 4.9 %
/// (2.6 %); with a third of the rays instead of half, 1.23 deg and 3.0 %.
pub(crate) fn refit_uncovered<L: Luma>(
    luma: &L,
    circle: &Circle,
    radius_px: Option<f64>,
    covered: &[CoveredArc],
    opts: &SphereOptions,
) -> Option<(Circle, f64)> {
    if covered.is_empty() || radius_px.is_none() {
        return None;
    }
    let pass = |c: &Circle, rays: Rays| {
        limb_pass(
            luma,
            c.center,
            c.radius,
            c.band(),
            Pass::Precise,
            opts,
            rays,
        )
    };
    // (A pass of the covered rays alone first: where the marks do not
    // read the limb inside the tracked circle, the refit would be
    // refused below, and those rays are a small share of a pass's cost.)
    if !misread(&pass(circle, Rays::Covered(covered)).1, circle) {
        return None;
    }
    // As `track` does: passes around the last fit while it still moves.
    let (mut free, mut under, mut limb) = (*circle, Vec::new(), LimbPoints::default());
    for _ in 0..4 {
        let from = free;
        let (Some((c, p)), u) = pass(&from, Rays::Uncovered(covered)) else {
            return None;
        };
        (free, under, limb) = (c, u, p);
        if (c.center - from.center).length() + (c.radius - from.radius).abs() < 0.5 {
            break;
        }
    }
    let near = (free.center - circle.center).length() < 0.1 * circle.radius
        && (free.radius - circle.radius).abs() < 0.1 * circle.radius;
    let clean = free.rms <= opts.rms_limit(free.edge_sigma, free.blur_width());
    if !near || !clean || free.support < opts.min_support {
        return None;
    }
    let r = radius_px
        .filter(|r| free.support < 0.9 && (r - free.radius).abs() < 0.1 * free.radius + 1.0)?;
    // (From the last pass's points: a pass around the free fit, as
    // `track_sized` makes, read the small-bead rig the same and cost 40 %
    // more.)
    let refit = match held_center(&limb, r, free.center) {
        Some(center) => Circle {
            center,
            radius: r,
            ..free
        },
        None => free,
    };
    misread(&under, &refit).then_some((refit, free.radius))
}

/// Whether half or more of the limb `readings` under marks lie more than
/// [`MIN_TERMINATOR_PX`] inside `circle`: the marks there read the limb
/// inside (see [`refit_uncovered`]).
fn misread(readings: &[DVec2], circle: &Circle) -> bool {
    2 * read_inside(readings, &(circle.center, circle.radius)) >= readings.len().max(1)
}

/// How many of `points` lie more than [`MIN_TERMINATOR_PX`] inside the
/// circle `fit` (centre, radius): a terminator's least depth.
fn read_inside(points: &[DVec2], fit: &(DVec2, f64)) -> usize {
    (points.iter())
        .filter(|p| circle_residual(fit, **p) < -MIN_TERMINATOR_PX)
        .count()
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
    let inside = read_inside(&limb.pts, &(ls, r));
    if (inside as f64) < MISREAD_SHARE * limb.pts.len() as f64 {
        return Some(ls);
    }
    let at_radius = |p: &[DVec2], w: &[f64], f: &(DVec2, f64)| {
        fit_center_at_radius(p, w, r, f.0).map(|c| (c, r))
    };
    let start = ((start, r), vec![true; limb.pts.len()]);
    let (arc, _) = outermost(
        &limb.pts,
        &limb.weight,
        start,
        6,
        true,
        circle_residual,
        at_radius,
    );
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
    use super::super::{Circle, CoveredArc, SphereOptions};
    use super::{held_center, refit_uncovered, track};
    use crate::measure::image::Plane;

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

    /// A light bead (180 DN) of r 20 px at (48.3, 47.6) on a grain wall
    /// (60 DN, 3 px blocks of +-15 DN, seeded; `partial`: as light as the
    /// bead 14 px above its centre and higher), with seven marks at `level`
    /// along half the limb, each reaching 2.4 px in from it (a cap seen at
    /// the limb), 4 x 4 samples a pixel; and
    /// the arcs of the limb they cover (their reach, 1 px more at either
    /// end, as `stickers` measures them).
    fn bead_with_marks(level: f32, seed: u64, partial: bool) -> (Plane, Vec<CoveredArc>) {
        let (w, h, c, r) = (96, 96, DVec2::new(48.3, 47.6), 20.0);
        let angles = [0.3, 0.7, 1.1, 1.5, 1.9, 2.3, 2.7];
        // (Seen at the limb, a cap is a sliver: 3 px along it, 1.2 across.)
        let marks = angles.map(|a| (c + DVec2::from_angle(a) * (r - 1.2), DVec2::from_angle(a)));
        let on_mark = |p: DVec2| {
            (marks.iter()).any(|(m, n)| {
                let q = p - *m;
                (q.dot(*n) / 1.2).powi(2) + (q.perp_dot(*n) / 3.0).powi(2) < 1.0
            })
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let grain: Vec<f32> = (0..(w / 3) * (h / 3))
            .map(|_| rng.gen_range(-15.0..15.0))
            .collect();
        let mut data = vec![0.0f32; w * h];
        for (i, d) in data.iter_mut().enumerate() {
            let (u, v) = (i % w, i / w);
            let mut sum = 0.0;
            for k in 0..16 {
                let p = DVec2::new(
                    u as f64 + (k % 4) as f64 / 4.0 - 0.375,
                    v as f64 + (k / 4) as f64 / 4.0 - 0.375,
                );
                sum += if partial && (p - c).length() > r && p.y < c.y - 14.0 {
                    // (Above the bead the wall is as light as the bead:
                    // a quarter of the limb shows no step.)
                    180.0
                } else if (p - c).length() > r {
                    60.0 + grain[(v / 3) * (w / 3) + u / 3]
                } else if on_mark(p) {
                    level
                } else {
                    180.0
                };
            }
            *d = sum / 16.0;
        }
        let half = (3.0 + 1.0) / r;
        let covered = angles
            .map(|a| CoveredArc {
                from: a - half,
                to: a + half,
            })
            .to_vec();
        (
            Plane {
                width: w,
                height: h,
                data,
            },
            covered,
        )
    }

    #[test]
    fn dark_marks_on_the_limb_are_left_out_of_the_refit() {
        let (truth, r) = (DVec2::new(48.3, 47.6), 20.0);
        let opts = SphereOptions::default();
        for seed in 0..3 {
            let (plane, covered) = bead_with_marks(20.0, seed, true);
            let tracked = track(&plane, &Circle::given(truth, r), &opts).unwrap();
            // (The whole limb seen, no radius is held and nothing refitted.)
            let (whole, _) = bead_with_marks(20.0, seed, false);
            let seen = track(&whole, &Circle::given(truth, r), &opts).unwrap();
            assert_eq!(
                refit_uncovered(&whole, &seen, Some(r), &covered, &opts),
                None
            );
            let (refit, free) = refit_uncovered(&plane, &tracked, Some(r), &covered, &opts)
                .unwrap_or_else(|| panic!("no refit of {tracked:?}"));
            eprintln!(
                "seed {seed}: tracked {:.3} px off, r {:.3}; refit {:.3} px off, r {:.3}",
                (tracked.center - truth).length(),
                tracked.radius,
                (refit.center - truth).length(),
                refit.radius
            );
            // (Measured: tracked 0.09-0.19 px off, refitted 0.035-0.045 px;
            // with the whole limb seen, tracked 1.3-1.4 px off, r 0.9 px
            // short, where a refit of it came within 0.01 px.)
            let off = (refit.center - truth).length();
            assert!(
                off < 0.06 && off < (tracked.center - truth).length(),
                "{refit:?}"
            );
            assert!(
                refit.radius == r && (free - r).abs() < 0.2,
                "{refit:?}, free r {free}"
            );
        }
    }

    #[test]
    fn light_marks_on_the_limb_leave_the_circle_as_tracked() {
        // A mark lighter than the bead leaves the limb's step at the limb:
        // the rays across it do not read inside, and nothing is refitted.
        let opts = SphereOptions::default();
        for seed in 0..3 {
            let (plane, covered) = bead_with_marks(250.0, seed, true);
            let tracked =
                track(&plane, &Circle::given(DVec2::new(48.3, 47.6), 20.0), &opts).unwrap();
            assert_eq!(
                refit_uncovered(&plane, &tracked, Some(20.0), &covered, &opts),
                None
            );
            assert_eq!(
                refit_uncovered(&plane, &tracked, Some(20.0), &[], &opts),
                None
            );
        }
    }

    #[test]
    fn a_covered_arc_may_wrap_past_a_half_turn() {
        use std::f64::consts::PI;
        let a = CoveredArc {
            from: PI - 0.1,
            to: -PI + 0.1,
        };
        assert!(a.covers(PI) && a.covers(-PI + 0.05) && a.covers(PI - 0.05));
        assert!(!a.covers(0.0) && !a.covers(PI - 0.15) && !a.covers(-PI + 0.15));
        let b = CoveredArc {
            from: -0.2,
            to: 0.3,
        };
        assert!(b.covers(0.0) && b.covers(std::f64::consts::TAU - 0.1) && !b.covers(0.4));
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

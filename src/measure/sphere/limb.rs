//! Sub-pixel refinement on the limb (our addition: the paper stops at the
//! Hough peak): radial profiles, the limb on each ray, a robust outline fit
//! and its acceptance limit from the noise.

use std::f64::consts::TAU;

use glam::DVec2;

use crate::measure::image::{Luma, RingPatch};
use crate::stats::middle;

use super::onset::onset;
use super::outline::{FitLimits, fit_outline};
use super::points::LimbPoints;
use super::profile::{crossing, may_be_terminator, outer_level, steepness, step_index, width};
use super::{Circle, CoveredArc, Pass, SphereOptions};

/// Refines a circle at full resolution from its approximate centre and
/// radius; `None` if too few limb rays find an edge.
pub fn refine<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    opts: &SphereOptions,
) -> Option<Circle> {
    refine_from(luma, center, radius, (0.25 * radius).clamp(3.0, 8.0), opts)
}

/// [`refine`] with the first pass searching `±band` px around the guess
/// (use a wide band when the guess comes from a coarse level).
pub(crate) fn refine_from<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    opts: &SphereOptions,
) -> Option<Circle> {
    let mut c = Circle {
        center,
        radius,
        support: 0.0,
        rms: f64::INFINITY,
        edge_sigma: 0.0,
        error_px: 0.0,
        radius_error_px: 0.0,
        edge_width: 0.0,
        elongation: 0.0,
        axes: None,
    };
    // Two passes: a wide search band, then a narrower one around the first
    // fit; the narrow one is repeated around its own fit while that still
    // moves and scatters (a guess off by more than the band, e.g. one whose
    // dark limb had no Hough edges, converges over two or three).
    c = refine_once(luma, c.center, c.radius, band, Pass::Wide, opts)?;
    let mut precise = None;
    for _ in 0..4 {
        let Some(next) = refine_once(luma, c.center, c.radius, c.band(), Pass::Precise, opts)
        else {
            break;
        };
        precise = Some(next);
        let moved = (next.center - c.center).length() + (next.radius - c.radius).abs();
        c = next;
        if moved < 0.1 {
            break;
        }
    }
    // (A wide pass alone is not a result.)
    precise?;
    Some(c)
}

pub(super) fn refine_once<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    pass: Pass,
    opts: &SphereOptions,
) -> Option<Circle> {
    limb_pass(luma, center, radius, band, pass, opts, Rays::All)
        .0
        .map(|(c, _)| c)
}

/// The limb points (inliers of the fit, pixels, with their weights) found
/// by a precise pass around `circle`: for fitting a perspective model to
/// the limb itself.
pub(crate) fn limb_points<L: Luma>(
    luma: &L,
    circle: &Circle,
    opts: &SphereOptions,
) -> Option<LimbPoints> {
    limb_pass(
        luma,
        circle.center,
        circle.radius,
        circle.band(),
        Pass::Precise,
        opts,
        Rays::All,
    )
    .0
    .map(|(_, p)| p)
}

/// One refinement pass: the fitted circle and its inlier limb points,
/// and where the rays through covered arcs read the limb (their steepest
/// step; those rays are left out of the fit, and out of its support's
/// count). `rays_cast` says which rays are cast and fitted.
pub(super) fn limb_pass<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    pass: Pass,
    opts: &SphereOptions,
    rays_cast: Rays,
) -> (Option<(Circle, LimbPoints)>, Vec<DVec2>) {
    let (covered, only_covered) = rays_cast.arcs();
    let (patch, rays, base, thr) = setup(luma, center, radius, band, pass, opts);
    let (precise, leave, step) = (base.precise, base.leave, base.step);
    let n = (2.0 * band / step) as usize + 1;
    // Two readings per ray (see `step_index`): the steepest step, and the
    // one that goes the way the profile left the background.
    let mut steepest = Readings::with_capacity(rays);
    let mut toward = Readings::with_capacity(rays);
    let mut prof = vec![0.0f32; n];
    // Ray directions by repeated rotation (no trigonometry per ray).
    let turn = DVec2::from_angle(TAU / rays as f64);
    let mut dir = DVec2::X;
    let (mut under_marks, mut covered_rays) = (Vec::new(), 0);
    for k in 0..rays {
        if k > 0 {
            dir = turn.rotate(dir);
        }
        let under_mark = (covered.iter()).any(|a| a.covers(TAU * k as f64 / rays as f64));
        covered_rays += usize::from(under_mark);
        if only_covered && !under_mark {
            continue;
        }
        let start = center + dir * (radius - band);
        if !patch.profile((start.x, start.y), (dir.x, dir.y), step, &mut prof) {
            continue;
        }
        let Some(steps) = step_index(&prof, pass, leave) else {
            continue;
        };
        let point = |at: f64| center + dir * (radius - band + at * step);
        // (Every 4th ray's width: its median is all that is used.)
        let how = Reading {
            width: k % 4 == 0,
            ..base
        };
        let read = |i: usize, ring: Option<f32>| {
            how.read(&prof, i, ring)
                .map(|(at, d, faint, w)| (point(at), d, faint, w))
                .filter(|(p, ..)| luma.shows(p.x, p.y))
        };
        if under_mark {
            under_marks.extend(read(steps.steepest, None).map(|(p, ..)| p));
            continue;
        }
        steepest.push(read(steps.steepest, None));
        // (Coarse and wide passes read the steepest step only.)
        if precise {
            toward.push(read(steps.toward, Some(steps.side)));
        }
    }
    if only_covered {
        return (None, under_marks);
    }
    // (The rays under marks count neither way.)
    let seen = (thr, leave > 1.5 * thr, rays - covered_rays);
    (
        outline_of((steepest, toward), seen, pass, opts),
        under_marks,
    )
}

/// A pass's ring of the image, its ray count (one ray per 1.5 px of
/// limb; coarse passes only need a rough circle), how its rays are read
/// (`width` left to each ray) and its step threshold.
fn setup<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    pass: Pass,
    opts: &SphereOptions,
) -> (RingPatch, usize, Reading, f32) {
    let precise = pass == Pass::Precise;
    let max_rays = if precise { 1440 } else { 160 };
    let rays = ((TAU * radius / 1.5) as usize).clamp(48, max_rays);
    let patch = RingPatch::new(luma, (center.x, center.y), radius - band, radius + band);
    let (thr, leave) = thresholds(&patch, center, radius + 0.8 * band, pass, opts);
    // The terminator trim and, on a small sphere, the model of a lit edge
    // (`onset`) take the background for a plain level: not on a textured
    // wall, whose grain (the lag-3 variation beyond 1.5 x the pixel
    // noise's) makes a real limb look faint.
    let plain = precise && leave <= 1.5 * thr;
    let reading = Reading {
        precise,
        plain,
        modelled: if plain { model_share(radius) } else { 0.0 },
        leave,
        // Quarter-pixel samples (coarser for very wide bands, at most 255
        // per ray).
        step: (2.0 * band / 254.0).max(0.25),
        min_contrast: opts.min_contrast,
        width: false,
    };
    (patch, rays, reading, thr)
}

/// Which of a pass's rays [`limb_pass`] casts and fits.
#[derive(Debug, Clone, Copy)]
pub(super) enum Rays<'a> {
    /// Every ray, all fitted.
    All,
    /// Every ray; those through the arcs (marks on the limb) read apart
    /// and not fitted.
    Uncovered(&'a [CoveredArc]),
    /// Only the rays through the arcs, read and not fitted (no outline).
    Covered(&'a [CoveredArc]),
}

impl<'a> Rays<'a> {
    /// The covered arcs, and whether only their rays are cast.
    fn arcs(self) -> (&'a [CoveredArc], bool) {
        match self {
            Rays::All => (&[], false),
            Rays::Uncovered(arcs) => (arcs, false),
            Rays::Covered(arcs) => (arcs, true),
        }
    }
}

/// A pass's outline from its two readings of the limb (see `limb_pass`):
/// the steepest steps' fit, or on a precise pass whose readings differ,
/// the less biased of the two fits; at least `min_support` of the `rays`
/// (and 6) kept. `thr` is the pass's step threshold, `textured` whether
/// the background is.
fn outline_of(
    (steepest, toward): (Readings, Readings),
    (thr, textured, rays): (f32, bool, usize),
    pass: Pass,
    opts: &SphereOptions,
) -> Option<(Circle, LimbPoints)> {
    let limits = FitLimits {
        sigma: thr / 4.0,
        rays,
        min_pts: (opts.min_support * rays as f64).max(6.0) as usize,
        opts,
        pass,
        textured,
        edge_width: 0.0,
    };
    let outline = |r: Readings| r.outline(&limits);
    if pass != Pass::Precise || toward.pts == steepest.pts {
        return outline(steepest);
    }
    less_biased(|| outline(steepest), outline(toward), opts)
}

/// How a pass reads the limb on one ray's profile.
#[derive(Debug, Clone, Copy)]
struct Reading {
    precise: bool,
    /// A plain background (see `limb_pass`), and the share of the limb's
    /// reading taken from the model of a lit edge ([`model_share`]).
    plain: bool,
    modelled: f64,
    /// The background's variation that counts as leaving it.
    leave: f32,
    /// The profile's sample spacing, px.
    step: f64,
    min_contrast: f32,
    /// Whether to read the step's width too (reading every ray's cost 7 %
    /// of a tracked frame).
    width: bool,
}

impl Reading {
    /// The limb about the step at sample `i` (see `crossing`; `ring` the
    /// side the profile left the background to): its position (samples),
    /// the step's height, whether it may be a terminator, and its width
    /// (px, NaN where not read).
    fn read(&self, prof: &[f32], i: usize, ring: Option<f32>) -> Option<(f64, f32, bool, f64)> {
        let d = steepness(prof, i);
        if d < self.min_contrast {
            return None;
        }
        let (at, inside) = crossing(prof, i, ring, self.leave, self.precise)?;
        let bg = outer_level(prof);
        let w = (self.width)
            .then(|| width(prof, at, inside, bg))
            .flatten()
            .map_or(f64::NAN, |w| w * self.step);
        let at = match self.modelled > 0.0 {
            true => {
                let m = onset(prof, at, self.step, bg).unwrap_or(at);
                at + self.modelled * (m - at)
            }
            false => at,
        };
        let faint = self.plain && may_be_terminator(prof, i, self.leave);
        Some((at, d, faint, w))
    }
}

/// The share of a limb reading taken from the model of a lit edge
/// (`onset`) rather than the half-way crossing, for a sphere of `radius`
/// px: all of it up to [`MODEL_RADIUS_PX`]'s first, none from its second,
/// and in between in proportion, so that a bead near the limit is read
/// alike in every frame (a real 60 px crop's ball measures 32.3-32.4 px).
fn model_share(radius: f64) -> f64 {
    let [full, none] = MODEL_RADIUS_PX;
    ((none - radius) / (none - full)).clamp(0.0, 1.0)
}

/// The radii, px, up to which the limb is read by the model of a lit
/// edge alone, and from which by the crossing alone (see
/// [`model_share`]): the radii it was measured to help. On the
/// small-bead map's best rig at r 20 px it lifted the trials within 2 %
/// and 2° from 69.9 to 74.0 % (900 trials); at r 30 px, where a light
/// bead's radius read 0.38 px short at the crossing on a floor of its
/// shaded edge's level, the best rig's fresh trials from 88 to 93 %
/// (120). At r 40 px a bead's unlit ring (a floor brighter than its
/// shaded surface) is 1-2 px wide, the crossing reads its outer edge, and
/// the model put one frame's centre 0.8 px off (the ring's regression
/// test); on a ball of r 100 px it moved the limb by 0.02 px and doubled
/// a tracked frame's time.
const MODEL_RADIUS_PX: [f64; 2] = [30.0, 36.0];

/// Of the outlines through the steepest steps and through the steps toward
/// the side each profile left the background: the latter are never
/// further inside on rays where both read the limb (an unlit ring read at
/// its outer edge, not at the lit interior's rise 1-2 px in), so their
/// outline is taken when the noise explains its scatter; else the one that
/// scatters less (a faint limb with dark marks just inside: their inner
/// edges, the steepest steps, are clear outliers the trim drops, their
/// outer edges subtle ones it keeps). The steepest steps' outline is only
/// fitted when the other is not taken outright (a fit is most of a pass's
/// cost).
fn less_biased(
    steepest: impl FnOnce() -> Option<(Circle, LimbPoints)>,
    toward: Option<(Circle, LimbPoints)>,
    opts: &SphereOptions,
) -> Option<(Circle, LimbPoints)> {
    let accepted =
        |b: &(Circle, LimbPoints)| b.0.rms <= opts.rms_limit(b.0.edge_sigma, b.0.blur_width());
    if toward.as_ref().is_some_and(accepted) {
        return toward;
    }
    match (steepest(), toward) {
        (Some(a), Some(b)) => Some(if b.0.rms < a.0.rms { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The limb points a pass read on its rays, with each point's step and
/// whether it may be a terminator (see `terminator_trim`).
struct Readings {
    pts: Vec<DVec2>,
    contrast: Vec<f32>,
    faint: Vec<bool>,
    /// Each reading's step width, pixels (NaN where not read).
    width: Vec<f64>,
}

impl Readings {
    fn with_capacity(n: usize) -> Readings {
        Readings {
            pts: Vec::with_capacity(n),
            contrast: Vec::with_capacity(n),
            faint: Vec::with_capacity(n),
            width: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, r: Option<(DVec2, f32, bool, f64)>) {
        if let Some((p, d, f, w)) = r {
            self.pts.push(p);
            self.contrast.push(d);
            self.faint.push(f);
            self.width.push(w);
        }
    }

    /// The median step width of the readings (0 where none was read).
    fn edge_width(&self) -> f64 {
        let mut w: Vec<f64> = self
            .width
            .iter()
            .copied()
            .filter(|w| w.is_finite())
            .collect();
        middle(&mut w).unwrap_or(0.0)
    }

    /// The fitted outline of these points, and its inliers.
    fn outline(self, limits: &FitLimits) -> Option<(Circle, LimbPoints)> {
        if self.pts.len() < limits.min_pts {
            return None;
        }
        let limits = &FitLimits {
            edge_width: self.edge_width(),
            ..*limits
        };
        let outline = |pts: &[DVec2], contrast: &[f32]| fit_outline(pts, contrast, limits);
        let fit = outline(&self.pts, &self.contrast)?;
        // (Circles only: an ellipse's own shape, a sphere off the axis of a
        // wide-angle lens, puts true limb points inside its mean circle.)
        if !self.faint.contains(&true) || fit.0.elongation > 0.0 {
            return Some(fit);
        }
        Some(terminator_trim(
            fit,
            (self.pts, self.contrast, self.faint),
            limits.min_pts,
            outline,
        ))
    }
}

/// A pass's step threshold (4 σ of the pixel noise on a ring of radius
/// `ring` outside the limb, at least `min_contrast`) and what "leaving the
/// background" means: beyond 4 σ of the background's own variation, which
/// on a textured wall (grain of a few pixels) is its texture, seen in
/// differences 3 px apart, not the pixel noise. (Full-resolution passes
/// only: a pyramid level has averaged the texture away.)
fn thresholds(
    patch: &RingPatch,
    center: DVec2,
    ring: f64,
    pass: Pass,
    opts: &SphereOptions,
) -> (f32, f32) {
    let thr = opts
        .min_contrast
        .max(4.0 * noise_sigma(patch, center, ring, 1));
    let leave = if pass != Pass::Coarse {
        thr.max(4.0 * noise_sigma(patch, center, ring, 3))
    } else {
        thr
    };
    (thr, leave)
}

/// How far inside the outline a faint or soft point must lie to be taken
/// for a terminator, at least, px. Terminators read 1-3 px inside the limb;
/// a floor of 0.3 px also trimmed noise-level points of a soft limb (a grey
/// ball's shaded edge on a dark floor, from another renderer), whose axis
/// then moved 0.3° from frame-to-frame jitter of the outline; at 0.75 px
/// it moved 0.1°, and the sweep's rescues stayed.
pub(super) const MIN_TERMINATOR_PX: f64 = 0.75;

/// Drops the points that may be a terminator (`faint`) and lie inside the
/// outline by more than three times its noise-predicted scatter (at least
/// [`MIN_TERMINATOR_PX`]), refitting with `outline`, up to 4 rounds (each
/// pass of a refinement repeats it). One-sided, and for those rays only: a
/// firm step inside the limb is a sticker, which the outline's symmetric
/// trim handles.
fn terminator_trim(
    mut fit: (Circle, LimbPoints),
    (mut pts, mut contrast, mut faint): (Vec<DVec2>, Vec<f32>, Vec<bool>),
    min_pts: usize,
    outline: impl Fn(&[DVec2], &[f32]) -> Option<(Circle, LimbPoints)>,
) -> (Circle, LimbPoints) {
    for _ in 0..4 {
        let c = fit.0;
        let cut = (3.0 * c.edge_sigma).max(MIN_TERMINATOR_PX);
        let n = pts.len();
        let mut next = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for ((p, d), f) in pts.iter().zip(&contrast).zip(&faint) {
            if !*f || (*p - c.center).length() - c.radius >= -cut {
                next.0.push(*p);
                next.1.push(*d);
                next.2.push(*f);
            }
        }
        if next.0.len() == n || next.0.len() < min_pts {
            break;
        }
        (pts, contrast, faint) = next;
        match outline(&pts, &contrast) {
            Some(f) => fit = f,
            None => break,
        }
    }
    fit
}

/// Robust σ of the image noise on a ring of radius `r` around `center`:
/// 1.4826 · median |I(u+`lag`, v) − I(u, v)| / √2 over up to 256 pixels
/// (lag 1: the pixel noise; a larger lag also sees texture of that scale).
pub(super) fn noise_sigma(patch: &RingPatch, center: DVec2, r: f64, lag: usize) -> f32 {
    let turn = DVec2::from_angle(std::f64::consts::TAU / 256.0);
    let mut dir = DVec2::X;
    let mut d: Vec<f32> = Vec::with_capacity(256);
    for _ in 0..256 {
        let q = center + r * dir;
        dir = turn.rotate(dir);
        if q.x >= 0.0 && q.y >= 0.0 {
            let (u, v) = (q.x as usize, q.y as usize);
            if let (Some(a), Some(b)) = (patch.luma(u, v), patch.luma(u + lag, v)) {
                d.push((b - a).abs());
            }
        }
    }
    if d.is_empty() {
        return 0.0;
    }
    1.4826 * middle(&mut d).unwrap_or(0.0) / std::f32::consts::SQRT_2
}

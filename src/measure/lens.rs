//! The lens from the recording itself: a pinhole camera's focal length in
//! pixels, estimated from how rigidly the marks move (our addition; the
//! paper assumes the orthographic lift of §2.2 throughout).
//!
//! Takes, per frame, a sphere's outline and the image positions of its
//! whole marks (their surface centres, with track ids); gives the focal
//! length whose lift makes the marks move most like points fixed on one
//! rigid sphere, with a 95 % interval, or says the frames do not pin it.
//!
//! Why it matters: a camera at distance D from a ball of radius R sees less
//! than a hemisphere and magnifies the disc's middle relative to its limb;
//! the orthographic lift then reads window speeds about R/D high (a real
//! table-tennis recording at D ≈ 14 R: 7 %), and off the optical axis it
//! also tilts the view direction. What pins the lens: under the wrong lift
//! the angles between marks change as they cross the disc, which no
//! rotation explains. Over a turn that misfit is pixels, against centroids
//! good to a tenth of one.
//!
//! How, for a candidate `u = 1/f` (`u = 0` is the orthographic lift):
//! 1. every mark is lifted through the pinhole about the principal point
//!    (the outline's tangent cone gives the sphere's direction and
//!    distance);
//! 2. the frames' orientations and the marks' body directions are fitted
//!    by alternating Kabsch rotations and averages (a bundle adjustment on
//!    the sphere; frames with fewer than 2 marks known from earlier frames
//!    start a new segment);
//! 3. the misfit is measured where the noise is: each fitted mark projected
//!    back into the image, in pixels.
//!
//! The misfit is searched on a grid of `u` and refined by a parabola. Its
//! interval comes from a jackknife over blocks of frames, not from the
//! curvature alone: a mark's centroid errors are correlated along its
//! track, so counting every sighting as independent would claim too much.

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::HashMap;

use glam::{DMat3, DVec2, DVec3};

use crate::geom::Pinhole;

use super::axis::kabsch;
use super::lift::{Lifter, SphereLift};
use super::sphere::Circle;

/// One frame of one sphere, as the lens estimate sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct LensFrame {
    /// The outline (centre, equal-area radius, elongation), pixels.
    pub circle: Circle,
    /// The whole marks: (track id, surface centre's image position in pixels).
    pub marks: Vec<(usize, DVec2)>,
}

/// What the frames said about the lens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensVerdict {
    /// The frames pin a finite focal length: the lift uses it.
    Pinned,
    /// The frames agree with a telecentric lens (or a camera so far away
    /// that the orthographic lift is within the interval's error).
    Telecentric,
    /// The frames cannot tell: too few marks, frames or turn.
    Unpinned,
}

impl LensVerdict {
    /// The word used in tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            LensVerdict::Pinned => "pinned",
            LensVerdict::Telecentric => "telecentric",
            LensVerdict::Unpinned => "unpinned",
        }
    }
}

/// What pinned the focal length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensEvidence {
    /// The marks' rigidity over the frames (this module).
    Rigidity,
    /// The outlines' stretch along the line to the principal point
    /// ([`estimate_from_outline`]).
    Outline,
    /// The marks' rigidity and the outlines' stretch, combined.
    RigidityAndOutline,
    /// The ball's turns (its image repeating, [`recurrence`](super::recurrence)):
    /// the focal length whose windows read the turns' |ω|.
    Recurrence,
}

impl LensEvidence {
    /// The word used in tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            LensEvidence::Rigidity => "rigidity",
            LensEvidence::Outline => "outline",
            LensEvidence::RigidityAndOutline => "rigidity+outline",
            LensEvidence::Recurrence => "recurrence",
        }
    }
}

/// A focal-length estimate with its interval and evidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocalEstimate {
    /// The verdict.
    pub verdict: LensVerdict,
    /// What the verdict rests on.
    pub evidence: LensEvidence,
    /// The best focal length, pixels (infinite for the orthographic lift).
    pub focal_px: f64,
    /// 95 % interval of the focal length, pixels: `(short, long)`; `long`
    /// is infinite when a telecentric lens is within it.
    pub interval_px: (f64, f64),
    /// Frames that gave evidence (2 or more marks linked).
    pub frames: usize,
    /// Mark sightings used.
    pub sightings: usize,
    /// Tracks used (each seen in 3 or more frames).
    pub tracks: usize,
    /// RMS reprojection misfit at the best focal length, pixels.
    pub rms_px: f64,
    /// The same for the orthographic lift, pixels.
    pub rms_orthographic_px: f64,
    /// How far |ω| from the orthographic lift may be off for a lens at the
    /// interval's short end (about R/D = r/f for the largest sphere, as a
    /// fraction): 0 when nothing could be said.
    pub orthographic_error: f64,
    /// What the marks' rigidity alone said.
    pub rigidity: Reading,
    /// What the outlines alone said ([`estimate_from_outline`]).
    pub outline: Reading,
}

/// What one kind of evidence said about the focal length by itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Its verdict.
    pub verdict: LensVerdict,
    /// Its focal length, pixels (infinite when not pinned).
    pub focal_px: f64,
    /// Its 95 % interval, pixels: `(short, long)`.
    pub interval_px: (f64, f64),
    /// Frames it used.
    pub frames: usize,
}

impl Reading {
    /// Nothing said.
    pub fn unpinned() -> Reading {
        Reading {
            verdict: LensVerdict::Unpinned,
            focal_px: f64::INFINITY,
            interval_px: (0.0, f64::INFINITY),
            frames: 0,
        }
    }
}

impl FocalEstimate {
    /// The lifter to measure with: the pinned pinhole, else orthographic.
    pub fn lifter(&self, principal: DVec2) -> Lifter {
        match self.verdict {
            LensVerdict::Pinned => {
                Lifter::Pinhole(Pinhole::from_focal_px(self.focal_px, principal))
            }
            _ => Lifter::Orthographic,
        }
    }
}

/// Options of the lens estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensOptions {
    /// The largest `r / f` considered (a sphere of image radius r seen
    /// through focal length f is about f / r radii away): 0.4, a camera 2.5
    /// radii from the ball.
    pub max_radius_over_focal: f64,
    /// Grid steps between 0 and that bound. Default 24.
    pub steps: usize,
    /// Blocks of frames for the jackknife. Default 6.
    pub blocks: usize,
}

impl Default for LensOptions {
    fn default() -> Self {
        LensOptions {
            max_radius_over_focal: 0.4,
            steps: 24,
            blocks: 6,
        }
    }
}

/// The lift of one frame for a candidate `u = 1/f` about `principal`: the
/// orthographic lift at `u = 0`, else the pinhole's, the sphere placed on
/// the tangent cone whose image has the outline's centre and equal-area
/// radius (see [`cone_of_outline`]).
pub fn lift_at(circle: &Circle, u: f64, principal: DVec2) -> SphereLift {
    let ortho = Lifter::Orthographic.for_circle(circle);
    if u <= 0.0 {
        return ortho;
    }
    let camera = Pinhole::from_focal_px(1.0 / u, principal);
    match cone_of_outline(&camera, circle.center, circle.radius) {
        Some((axis, half)) => SphereLift::Pinhole {
            camera,
            center: axis / half.sin(),
        },
        None => ortho,
    }
}

/// The tangent cone (unit axis from the camera centre, half-angle in
/// radians) of a sphere whose image through `camera` is an ellipse centred
/// at `center` with equal-area radius `g` pixels. With the axis at angle α
/// from the optical axis and half-angle β, the ellipse's radial extremes lie
/// at `f tan(α ± β)` from the principal point, so its centre is at
/// `f (tan(α+β) + tan(α−β)) / 2`, its semi-major axis `a = f (tan(α+β) −
/// tan(α−β)) / 2` and its semi-minor `b = f sin β / sqrt(cos²α − sin²β)`;
/// Newton's method solves centre and `sqrt(a b) = g` for α and β. A circle
/// fitted to the outline has the ellipse's centre and, to (a−b)²/8ab, its
/// equal-area radius, so this needs no ellipse fit.
pub fn cone_of_outline(camera: &Pinhole, center: DVec2, g: f64) -> Option<(DVec3, f64)> {
    let f = camera.focal_px();
    let off = center - camera.principal;
    let rho = off.length();
    let dir = off.try_normalize().unwrap_or(DVec2::X);
    let model = |al: f64, be: f64| -> Option<(f64, f64)> {
        let (tp, tm) = ((al + be).tan(), (al - be).tan());
        let q = al.cos().powi(2) - be.sin().powi(2);
        if !(q > 0.0 && al + be < std::f64::consts::FRAC_PI_2) {
            return None;
        }
        let a = 0.5 * f * (tp - tm);
        let b = f * be.sin() / q.sqrt();
        Some((0.5 * f * (tp + tm) - rho, (a * b).sqrt() - g))
    };
    let mut al = (rho / f).atan();
    let mut be = (g / f).atan() * al.cos();
    for _ in 0..12 {
        let (r1, r2) = model(al, be)?;
        let h = 1e-7;
        let (a1, a2) = model(al + h, be)?;
        let (b1, b2) = model(al, be + h)?;
        let j = [
            [(a1 - r1) / h, (b1 - r1) / h],
            [(a2 - r2) / h, (b2 - r2) / h],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !(det.abs() > 1e-12) {
            return None;
        }
        let da = (r1 * j[1][1] - r2 * j[0][1]) / det;
        let db = (j[0][0] * r2 - j[1][0] * r1) / det;
        al = (al - da).max(0.0);
        be -= db;
        if !(be > 0.0) {
            return None;
        }
        if da.abs() + db.abs() < 1e-13 {
            break;
        }
    }
    let axis = DVec3::new(dir.x * al.sin(), -dir.y * al.sin(), -al.cos());
    Some((axis, be))
}

/// Fewest frames with 2 or more marks for an estimate.
const MIN_FRAMES: usize = 8;

/// How far a limb may be read in or out, pixels (see [`estimate_focal`]).
const LIMB_BIAS_PX: f64 = 0.5;

/// The misfit of one candidate: sum of squared pixel residuals, sightings
/// used, degrees of freedom, frames oriented.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Misfit {
    sum_sq: f64,
    sightings: usize,
    dof: f64,
    frames: usize,
    tracks: usize,
}

/// The bundle adjustment at one candidate `u` over `frames` (each a list of
/// (sphere-local track key, pixel) with its outline).
fn misfit(frames: &[&LensFrame], u: f64, principal: DVec2) -> Misfit {
    let lifts: Vec<SphereLift> = frames
        .iter()
        .map(|f| lift_at(&f.circle, u, principal))
        .collect();
    let dirs: Vec<Vec<(usize, DVec3)>> = frames
        .iter()
        .zip(&lifts)
        .map(|(f, l)| f.marks.iter().map(|(t, p)| (*t, l.direction(*p))).collect())
        .collect();
    // Step 2: chain, then alternate. A mark's key is its (segment, track),
    // numbered densely as the chain meets it.
    let mut segment = 0usize;
    let mut key_of: HashMap<(usize, usize), usize> = HashMap::new();
    let mut sum: Vec<DVec3> = Vec::new();
    let mut rot: Vec<Option<DMat3>> = vec![None; frames.len()];
    let mut keyed: Vec<Vec<(usize, DVec3)>> = vec![Vec::new(); frames.len()];
    for (i, d) in dirs.iter().enumerate() {
        let pairs: Vec<(DVec3, DVec3)> = d
            .iter()
            .filter_map(|(t, x)| Some((sum[*key_of.get(&(segment, *t))?].normalize(), *x)))
            .collect();
        let r = if pairs.len() >= 2 {
            kabsch(&pairs).map(|(m, _)| m)
        } else if d.len() >= 2 {
            segment += 1;
            Some(DMat3::IDENTITY)
        } else {
            None
        };
        if let Some(r) = r {
            for (t, x) in d {
                let k = *key_of.entry((segment, *t)).or_insert_with(|| {
                    sum.push(DVec3::ZERO);
                    sum.len() - 1
                });
                sum[k] += r.transpose() * *x;
                keyed[i].push((k, *x));
            }
            rot[i] = Some(r);
        }
    }
    let mut body = vec![DVec3::ZERO; sum.len()];
    for _ in 0..12 {
        body.iter_mut().for_each(|b| *b = DVec3::ZERO);
        for (d, r) in keyed.iter().zip(&rot) {
            let Some(r) = r else { continue };
            for (k, x) in d {
                body[*k] += r.transpose() * *x;
            }
        }
        for b in body.iter_mut() {
            *b = b.normalize_or_zero();
        }
        let mut moved: f64 = 0.0;
        for (d, r) in keyed.iter().zip(rot.iter_mut()) {
            let Some(old) = *r else { continue };
            if d.len() < 2 {
                continue;
            }
            let pairs: Vec<(DVec3, DVec3)> = d.iter().map(|(k, x)| (body[*k], *x)).collect();
            if let Some((new, _)) = kabsch(&pairs) {
                moved = moved.max(
                    (new - old)
                        .abs()
                        .to_cols_array()
                        .iter()
                        .fold(0.0, |a, b| a.max(*b)),
                );
                *r = Some(new);
            }
        }
        if moved < 1e-7 {
            break;
        }
    }
    // Step 3: the misfit in pixels.
    let mut out = Misfit {
        sum_sq: 0.0,
        sightings: 0,
        dof: 0.0,
        frames: 0,
        tracks: body.len(),
    };
    for (((f, lift), r), d) in frames.iter().zip(&lifts).zip(&rot).zip(&keyed) {
        let Some(r) = r else { continue };
        out.frames += 1;
        for ((k, _), (_, p)) in d.iter().zip(&f.marks) {
            if let Some(q) = lift.project(*r * body[*k]) {
                out.sum_sq += (q - *p).length_squared();
                out.sightings += 1;
            }
        }
    }
    out.dof = 2.0 * out.sightings as f64 - 3.0 * out.frames as f64 - 2.0 * out.tracks as f64;
    out
}

/// The misfits of several spheres' frames at one candidate `u`, summed.
fn total(spheres: &[Vec<&LensFrame>], u: f64, principal: DVec2) -> Misfit {
    let mut m = Misfit {
        sum_sq: 0.0,
        sightings: 0,
        dof: 0.0,
        frames: 0,
        tracks: 0,
    };
    for s in spheres {
        let x = misfit(s, u, principal);
        m.sum_sq += x.sum_sq;
        m.sightings += x.sightings;
        m.dof += x.dof;
        m.frames += x.frames;
        m.tracks += x.tracks;
    }
    m
}

/// Keeps the marks of tracks seen in 3 or more frames (a track seen once
/// or twice fits itself and tells nothing about the lens).
fn useful(frames: &[LensFrame]) -> Vec<LensFrame> {
    let mut seen: HashMap<usize, usize> = HashMap::new();
    for f in frames {
        for (t, _) in &f.marks {
            *seen.entry(*t).or_default() += 1;
        }
    }
    frames
        .iter()
        .map(|f| LensFrame {
            circle: f.circle,
            marks: f
                .marks
                .iter()
                .copied()
                .filter(|(t, _)| seen[t] >= 3)
                .collect(),
        })
        .collect()
}

/// The vertex of the parabola through three equally spaced samples
/// `(x0 - h, y0), (x0, y1), (x0 + h, y2)`, and its curvature (y'').
fn parabola(x0: f64, h: f64, y: [f64; 3]) -> Option<(f64, f64)> {
    let curv = (y[0] - 2.0 * y[1] + y[2]) / (h * h);
    if !(curv > 0.0) {
        return None;
    }
    let slope = (y[2] - y[0]) / (2.0 * h);
    Some((x0 - slope / curv, curv))
}

/// The best `u` on the grid `u_i = i h` (i in `range`) and the parabola's
/// vertex about it: (vertex, curvature of the summed squares, the misfit at
/// the grid minimum). The vertex may be negative (a telecentric lens
/// measured with noise).
fn search(
    spheres: &[Vec<&LensFrame>],
    principal: DVec2,
    h: f64,
    range: std::ops::RangeInclusive<usize>,
) -> Option<(f64, f64, Misfit)> {
    // Beyond u = 0 the misfit is mirrored (a smooth minimum at 0).
    let eval = |i: isize| total(spheres, (i as f64 * h).abs(), principal);
    let (lo, hi) = (*range.start() as isize, *range.end() as isize);
    let values: Vec<(isize, Misfit)> = (lo..=hi).map(|i| (i, eval(i))).collect();
    let (best, at) = values
        .iter()
        .min_by(|a, b| a.1.sum_sq.total_cmp(&b.1.sum_sq))
        .copied()?;
    let get = |i: isize| {
        values
            .iter()
            .find(|(j, _)| *j == i)
            .map(|(_, m)| m.sum_sq)
            .unwrap_or_else(|| eval(i).sum_sq)
    };
    let y = [get(best - 1), at.sum_sq, get(best + 1)];
    let (vertex, curv) = parabola(best as f64 * h, h, y)?;
    Some((vertex, curv, at))
}

/// Estimates the focal length in pixels from spheres' frames (one list per
/// sphere, in frame order), the principal point given (pixels).
///
/// Returns `Unpinned` with no evidence when fewer than 8 frames carry 2 or
/// more linked marks, or the misfit has no minimum.
pub fn estimate_focal(
    spheres: &[Vec<LensFrame>],
    principal: DVec2,
    opts: &LensOptions,
) -> FocalEstimate {
    let kept: Vec<Vec<LensFrame>> = spheres.iter().map(|s| useful(s)).collect();
    let r_max = kept
        .iter()
        .flat_map(|s| s.iter().map(|f| f.circle.radius))
        .fold(0.0f64, f64::max);
    let mut unpinned = FocalEstimate {
        verdict: LensVerdict::Unpinned,
        evidence: LensEvidence::Rigidity,
        focal_px: f64::INFINITY,
        interval_px: (0.0, f64::INFINITY),
        frames: 0,
        sightings: 0,
        tracks: 0,
        rms_px: f64::NAN,
        rms_orthographic_px: f64::NAN,
        orthographic_error: opts.max_radius_over_focal,
        rigidity: Reading::unpinned(),
        outline: Reading::unpinned(),
    };
    // (Fewer than 8 frames with 2 marks cannot pin anything: said before
    // any search, which keeps short takes, a sweep's trials, cheap.)
    let evidence = kept.iter().flatten().filter(|f| f.marks.len() >= 2).count();
    if !(r_max > 0.0) || opts.steps < 3 || evidence < MIN_FRAMES {
        return unpinned;
    }
    let all: Vec<Vec<&LensFrame>> = kept.iter().map(|s| s.iter().collect()).collect();
    let h = opts.max_radius_over_focal / r_max / opts.steps as f64;
    let Some((vertex, curv, at)) = search(&all, principal, h, 0..=opts.steps) else {
        return unpinned;
    };
    let ortho = Some(total(&all, 0.0, principal));
    unpinned.frames = at.frames;
    unpinned.sightings = at.sightings;
    unpinned.tracks = at.tracks;
    unpinned.rms_px = (at.sum_sq / at.sightings.max(1) as f64).sqrt();
    unpinned.rms_orthographic_px =
        ortho.map_or(f64::NAN, |m| (m.sum_sq / m.sightings.max(1) as f64).sqrt());
    if at.frames < MIN_FRAMES || !(at.dof > 0.0) {
        return unpinned;
    }
    // The curvature's interval (each sighting independent), then the
    // jackknife's over blocks of frames; the wider stands.
    let sigma2 = at.sum_sq / at.dof;
    let sigma_curv = (2.0 * sigma2 / curv).sqrt();
    let best = (vertex / h).round().max(0.0) as usize;
    let reach = 1usize;
    let window = best.saturating_sub(reach)..=(best + reach).min(opts.steps);
    let k = opts.blocks.max(2);
    let mut leave: Vec<f64> = Vec::new();
    for b in 0..k {
        let part: Vec<Vec<&LensFrame>> = kept
            .iter()
            .map(|s| {
                let n = s.len();
                s.iter()
                    .enumerate()
                    .filter(|(i, _)| i * k / n.max(1) != b)
                    .map(|(_, f)| f)
                    .collect()
            })
            .collect();
        if let Some((v, _, _)) = search(&part, principal, h, window.clone()) {
            leave.push(v);
        }
    }
    let sigma_jack = if leave.len() >= 2 {
        let n = leave.len() as f64;
        let mean = leave.iter().sum::<f64>() / n;
        ((n - 1.0) / n * leave.iter().map(|v| (v - mean).powi(2)).sum::<f64>()).sqrt()
    } else {
        f64::INFINITY
    };
    let sigma = sigma_curv.max(sigma_jack);
    let (mut lo_u, mut hi_u) = (vertex - 1.96 * sigma, vertex + 1.96 * sigma);
    // A limb read half a pixel in or out (the bias of the limb on shaded,
    // blurred outlines in our limb tests: 0.4-0.9 px) trades against the
    // lens: the interval spans the estimates at both radii.
    // (Searched within 2 steps of the estimate, the jackknife's within 1:
    // a sample or a radius moves the vertex less; a vertex beyond the
    // window is found by the parabola about its edge, a step out at most.)
    let wide = best.saturating_sub(2 * reach)..=(best + 2 * reach).min(opts.steps);
    for dr in [-LIMB_BIAS_PX, LIMB_BIAS_PX] {
        let shifted: Vec<Vec<LensFrame>> = kept
            .iter()
            .map(|s| {
                s.iter()
                    .map(|f| LensFrame {
                        circle: Circle {
                            radius: f.circle.radius + dr,
                            ..f.circle
                        },
                        marks: f.marks.clone(),
                    })
                    .collect()
            })
            .collect();
        let refs: Vec<Vec<&LensFrame>> = shifted.iter().map(|s| s.iter().collect()).collect();
        match search(&refs, principal, h, wide.clone()) {
            Some((v, _, _)) => {
                lo_u = lo_u.min(v);
                hi_u = hi_u.max(v);
            }
            None => hi_u = f64::INFINITY,
        }
    }
    let u_max = opts.max_radius_over_focal / r_max;
    let mut e = unpinned;
    e.orthographic_error = (r_max * hi_u.max(0.0)).min(opts.max_radius_over_focal);
    if !sigma.is_finite() || hi_u > u_max {
        return e;
    }
    e.interval_px = (
        1.0 / hi_u,
        if lo_u > 0.0 {
            1.0 / lo_u
        } else {
            f64::INFINITY
        },
    );
    if lo_u > 0.0 {
        e.verdict = LensVerdict::Pinned;
        e.focal_px = 1.0 / vertex;
    } else {
        e.verdict = LensVerdict::Telecentric;
    }
    e.rigidity = Reading {
        verdict: e.verdict,
        focal_px: e.focal_px,
        interval_px: e.interval_px,
        frames: e.frames,
    };
    e
}

/// The marks' rigidity and the outlines' stretch together, for spheres
/// whose largest image radius is `r_max` pixels: each alone where the
/// other said nothing; else their inverse-variance mean in `u = 1/f`, its
/// interval theirs combined where they overlap, and where they do not
/// (something stretches the outlines or bends the marks that the pinhole
/// does not), both their intervals spanned.
pub fn with_outline(rigidity: FocalEstimate, outline: Reading, r_max: f64) -> FocalEstimate {
    let mut e = FocalEstimate {
        outline,
        ..rigidity
    };
    if outline.verdict == LensVerdict::Unpinned {
        return e;
    }
    // (u, u interval) of a reading.
    let in_u = |r: &Reading| {
        let (short, long) = r.interval_px;
        (r.focal_px.recip(), (long.recip(), short.recip()))
    };
    let (uo, io) = in_u(&outline);
    let (u, (lo, hi)) = if rigidity.verdict == LensVerdict::Unpinned {
        e.evidence = LensEvidence::Outline;
        (uo, io)
    } else {
        e.evidence = LensEvidence::RigidityAndOutline;
        let (ur, ir) = in_u(&rigidity.rigidity);
        let var = |i: (f64, f64)| ((i.1 - i.0) / 3.92).powi(2).max(1e-30);
        let (wr, wo) = (var(ir).recip(), var(io).recip());
        let u = (wr * ur + wo * uo) / (wr + wo);
        let sigma = (wr + wo).recip().sqrt();
        if ir.0 <= io.1 && io.0 <= ir.1 {
            (u, (u - 1.96 * sigma, u + 1.96 * sigma))
        } else {
            (u, (ir.0.min(io.0), ir.1.max(io.1)))
        }
    };
    e.verdict = if lo > 0.0 {
        LensVerdict::Pinned
    } else {
        LensVerdict::Telecentric
    };
    e.focal_px = if e.verdict == LensVerdict::Pinned {
        u.recip()
    } else {
        f64::INFINITY
    };
    e.interval_px = (
        hi.recip(),
        if lo > 0.0 { lo.recip() } else { f64::INFINITY },
    );
    e.orthographic_error = r_max * hi.max(0.0);
    e
}

/// Fewest frames with a free ellipse for an outline estimate.
const MIN_OUTLINES: usize = 8;

/// The least error of an outline's axes' difference, pixels (see
/// `sphere_outline`).
const STRETCH_FLOOR_PX: f64 = 0.05;

/// The ratio of the radial to the tangential semi-axis of the image of a
/// sphere whose outline has centre `center` and equal-area radius `g`,
/// through a pinhole `u = 1/f` about `principal` (1 for the orthographic
/// lift): `a / b` of [`cone_of_outline`]'s ellipse.
fn stretch_at(center: DVec2, g: f64, u: f64, principal: DVec2) -> Option<f64> {
    if u <= 0.0 {
        return Some(1.0);
    }
    let camera = Pinhole::from_focal_px(1.0 / u, principal);
    let (axis, be) = cone_of_outline(&camera, center, g)?;
    let al = (-axis.z).clamp(-1.0, 1.0).acos();
    let q = al.cos().powi(2) - be.sin().powi(2);
    (q > 0.0).then(|| 0.5 * ((al + be).tan() - (al - be).tan()) * q.sqrt() / be.sin())
}

/// One frame's outline as the outline estimate sees it.
#[derive(Debug, Clone, Copy)]
struct Stretch {
    /// Position in its sphere's frames, 0–1 (for the jackknife's blocks).
    at: f64,
    /// Distance of the centre from the principal point, pixels.
    rho: f64,
    /// Radial over tangential semi-axis.
    k: f64,
    /// The elongation across the radial line, as a fraction: the free
    /// ellipse's `(a − b)/b · sin 2d`, with `d` its major axis's angle
    /// from the radial line (no lens makes it).
    skew: f64,
    /// Equal-area radius, pixels.
    g: f64,
    /// Centre, pixels.
    center: DVec2,
}

/// Estimates the focal length in pixels from the outlines alone (our
/// addition): a sphere at angle α off the optical axis images as an
/// ellipse stretched along the line to the principal point by about
/// `1/cos α = sqrt(1 + ρ²/f²)` at `ρ` pixels off it, so each frame's free
/// ellipse ([`Circle::axes`]) gives `u² = 1/f² ≈ (k² − 1)/ρ²` from its
/// radial over tangential semi-axis `k`. Per sphere, frames are weighted
/// by `ρ⁴` (the inverse variance of `u²` for a stretch read equally well
/// in each), the exact cone model corrects the small-ball approximation,
/// and the standard error is the wider of a jackknife over 6 blocks of
/// frames (one frame's limb errors repeat in the next) and the stretch
/// across the radial line, which no lens makes: what else elongates
/// these outlines, taken to elongate them along the line as much. Spheres
/// combine by inverse variance.
///
/// Needs no marks and no turn, and no limb model: a limb read uniformly
/// in or out leaves the ratio. What it cannot see apart from a lens: a
/// light that shades the limb more along the radial line than across it
/// (the half-height crossing then sits further in there), and a lens's
/// radial distortion (which scales the radial axis); both stretch the
/// ellipse as a lens does, by tenths of a pixel.
pub fn estimate_from_outline(
    spheres: &[Vec<LensFrame>],
    principal: DVec2,
    opts: &LensOptions,
) -> Reading {
    let (mut sum, mut weight, mut frames) = (0.0, 0.0, 0usize);
    let mut r_max = 0.0f64;
    for s in spheres {
        let n = s.len().max(1) as f64;
        let obs: Vec<Stretch> = (s.iter().enumerate())
            .filter_map(|(i, f)| {
                let ax = f.circle.axes?;
                let off = f.circle.center - principal;
                let dir = off.try_normalize()?;
                let (radial, tangential) = ax.along(dir);
                let d = ax.major_dir.perp_dot(dir).asin();
                let o = Stretch {
                    at: i as f64 / n,
                    rho: off.length(),
                    k: radial / tangential,
                    skew: (ax.major / ax.minor - 1.0) * (2.0 * d).sin(),
                    g: (ax.major * ax.minor).sqrt(),
                    center: f.circle.center,
                };
                o.k.is_finite().then_some(o)
            })
            .collect();
        if obs.len() < MIN_OUTLINES {
            continue;
        }
        let g = obs.iter().map(|o| o.g).fold(0.0f64, f64::max);
        let u_max = opts.max_radius_over_focal / g;
        let Some((q, se)) = sphere_outline(&obs, principal, u_max, opts.blocks) else {
            continue;
        };
        r_max = r_max.max(g);
        sum += q / (se * se);
        weight += 1.0 / (se * se);
        frames += obs.len();
    }
    if !(weight > 0.0) {
        return Reading::unpinned();
    }
    let (q, se) = (sum / weight, weight.sqrt().recip());
    let (lo, hi) = (q - 1.96 * se, q + 1.96 * se);
    let u_max = opts.max_radius_over_focal / r_max;
    if hi > u_max * u_max {
        return Reading {
            frames,
            ..Reading::unpinned()
        };
    }
    Reading {
        verdict: if lo > 0.0 {
            LensVerdict::Pinned
        } else {
            LensVerdict::Telecentric
        },
        focal_px: if q > 0.0 {
            q.sqrt().recip()
        } else {
            f64::INFINITY
        },
        interval_px: (
            hi.sqrt().recip(),
            if lo > 0.0 {
                lo.sqrt().recip()
            } else {
                f64::INFINITY
            },
        ),
        frames,
    }
}

/// One sphere's `u²` from its outlines and its standard error (see
/// [`estimate_from_outline`]); `None` when the jackknife has too few blocks.
fn sphere_outline(
    obs: &[Stretch],
    principal: DVec2,
    u_max: f64,
    blocks: usize,
) -> Option<(f64, f64)> {
    let weighted = |keep: &dyn Fn(&Stretch) -> bool, value: &dyn Fn(&Stretch) -> Option<f64>| {
        let (mut sw, mut s) = (0.0, 0.0);
        for o in obs.iter().filter(|o| keep(o)) {
            if let Some(v) = value(o) {
                let w = o.rho.powi(4);
                sw += w;
                s += w * v;
            }
        }
        (sw > 0.0).then(|| s / sw)
    };
    let observed = |o: &Stretch| Some((o.k * o.k - 1.0) / (o.rho * o.rho));
    // The small-ball u², then the exact model's correction (a few per cent
    // of u² at 7 radii) by fixed point.
    let solve = |keep: &dyn Fn(&Stretch) -> bool| -> Option<f64> {
        let q = weighted(keep, &observed)?;
        if !(q > 0.0) {
            return Some(q);
        }
        let mut u = q.sqrt().min(u_max);
        for _ in 0..6 {
            let model = |o: &Stretch| {
                let k = stretch_at(o.center, o.g, u, principal)?;
                Some((k * k - 1.0) / (o.rho * o.rho))
            };
            let m = weighted(keep, &model)?;
            if !(m > 0.0) {
                break;
            }
            u = (u * (q / m).sqrt()).min(u_max);
        }
        Some(u * u)
    };
    let q = solve(&|_| true)?;
    let k = blocks.max(2);
    let leave: Vec<f64> = (0..k)
        .filter_map(|b| solve(&|o: &Stretch| (o.at * k as f64) as usize != b))
        .collect();
    if leave.len() < 2 {
        return None;
    }
    let n = leave.len() as f64;
    let mean = leave.iter().sum::<f64>() / n;
    let jack = ((n - 1.0) / n * leave.iter().map(|v| (v - mean).powi(2)).sum::<f64>()).sqrt();
    // The skew's weighted mean as a stretch error, in u² (d u² = 2 dk / ρ²).
    let skew = weighted(&|_| true, &|o: &Stretch| Some(o.skew))?.abs();
    let rho2 = weighted(&|_| true, &|o: &Stretch| Some(o.rho * o.rho))?;
    // (And a floor: the axes' difference read to 0.05 px, the stretch
    // error of our own sub-pixel limb fits on rendered close-ups, 0.02-
    // 0.03 px at 30 radii, doubled.)
    let g = weighted(&|_| true, &|o: &Stretch| Some(o.g))?;
    let dk = skew.max(STRETCH_FLOOR_PX / g);
    let se = jack.max(2.0 * dk / rho2);
    (se > 0.0 && se.is_finite()).then_some((q, se))
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use crate::geom::Pinhole;
    use crate::measure::sphere::Circle;

    use super::{
        FocalEstimate, LensEvidence, LensFrame, LensOptions, LensVerdict, Reading, estimate_focal,
        estimate_from_outline, with_outline,
    };

    /// Marks on a unit sphere turning about `axis`, seen through a pinhole
    /// of focal `f` px from `dist` radii, the sphere `offset` px off the
    /// principal point; image radius about `r_px`.
    fn frames(f: f64, dist: f64, offset: DVec2, noise: f64, n: usize) -> Vec<LensFrame> {
        let principal = DVec2::new(639.5, 511.5);
        let camera = Pinhole::from_focal_px(f, principal);
        // Sphere centre in camera frame (sphere radii), its centre's ray
        // through principal + offset.
        let ray = camera.ray(principal + offset);
        let center = ray * dist;
        let axis = DVec3::new(0.3, 0.9, 0.2).normalize();
        let marks: Vec<DVec3> = (0..16)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 16.0;
                let phi = i as f64 * 2.399963;
                let s = (1.0 - z * z).sqrt();
                DVec3::new(s * phi.cos(), s * phi.sin(), z)
            })
            .collect();
        let mut rng = 12345u64;
        let mut gauss = move || {
            // Box–Muller from a small LCG (deterministic).
            let mut uni = || {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (uni(), uni());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        (0..n)
            .map(|k| {
                let q = glam::DQuat::from_axis_angle(axis, 0.15 * k as f64);
                let mut visible = Vec::new();
                for (t, m) in marks.iter().enumerate() {
                    let d = q * *m;
                    // Whole and within 70 degrees of the view direction.
                    if d.dot(-ray) > 20f64.to_radians().sin() + 1.0 / dist
                        && let Some(p) = camera.project(center + d)
                    {
                        visible.push((t, p + DVec2::new(gauss(), gauss()) * noise));
                    }
                }
                // The outline: the exact cone's image, as its centre and radius.
                let half = (1.0 / dist).asin();
                let e1 = ray.any_orthonormal_vector();
                let e2 = ray.cross(e1);
                let limb: Vec<DVec2> = (0..1440)
                    .filter_map(|i| {
                        let a = i as f64 / 1440.0 * std::f64::consts::TAU;
                        let r = ray * half.cos() + (e1 * a.cos() + e2 * a.sin()) * half.sin();
                        camera.project(r)
                    })
                    .collect();
                // The ellipse: its major axis on the radial line.
                let radial = offset.try_normalize().unwrap_or(DVec2::X);
                let along = |p: &DVec2| (*p - principal).dot(radial);
                let s0 = limb.iter().map(along).fold(f64::INFINITY, f64::min);
                let s1 = limb.iter().map(along).fold(f64::NEG_INFINITY, f64::max);
                let c = principal + radial * 0.5 * (s0 + s1);
                let a = 0.5 * (s1 - s0);
                let b = limb
                    .iter()
                    .map(|p| (*p - c).perp_dot(radial).abs())
                    .fold(0.0, f64::max);
                LensFrame {
                    circle: Circle {
                        center: c,
                        radius: (a * b).sqrt(),
                        support: 1.0,
                        rms: 0.0,
                        edge_sigma: 0.0,
                        elongation: 0.5 * (a - b),
                        // The free ellipse, its axes read to 0.05 px.
                        axes: Some(crate::measure::sphere::Axes {
                            major: a + 0.05 * gauss(),
                            minor: b + 0.05 * gauss(),
                            major_dir: radial,
                        }),
                    },
                    marks: visible,
                }
            })
            .collect()
    }

    #[test]
    fn a_close_camera_is_pinned_near_its_focal_length() {
        // D = 14 radii, f = 1200 px (r about 86 px), 270 px off centre,
        // centroids good to 0.15 px: the recording the issue measured.
        let f = 1200.0;
        let fr = frames(f, 14.0, DVec2::new(230.0, 140.0), 0.15, 120);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_eq!(e.verdict, LensVerdict::Pinned, "{e:?}");
        assert!((e.focal_px / f - 1.0).abs() < 0.05, "{e:?}");
        assert!(e.interval_px.0 < f && f < e.interval_px.1, "{e:?}");
        assert!(
            e.rms_px < 0.5 && e.rms_orthographic_px > 3.0 * e.rms_px,
            "{e:?}"
        );
    }

    #[test]
    fn a_distant_camera_is_not_called_close() {
        // D = 400 radii: as good as telecentric.
        let fr = frames(40000.0, 400.0, DVec2::new(100.0, -80.0), 0.15, 120);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_ne!(e.verdict, LensVerdict::Pinned, "{e:?}");
        assert!(e.orthographic_error < 0.02, "{e:?}");
    }

    #[test]
    fn the_outlines_stretch_pins_a_close_camera_and_not_a_distant_one() {
        let principal = DVec2::new(639.5, 511.5);
        let opts = LensOptions::default();
        for (f, dist, off) in [
            (1200.0, 14.0, 270.0),
            (600.0, 8.0, 150.0),
            (2000.0, 30.0, 300.0),
        ] {
            let fr = frames(f, dist, DVec2::new(0.8, 0.6) * off, 0.15, 120);
            let r = estimate_from_outline(&[fr], principal, &opts);
            assert_eq!(r.verdict, LensVerdict::Pinned, "{f}: {r:?}");
            assert!((r.focal_px / f - 1.0).abs() < 0.03, "{f}: {r:?}");
            assert!(r.interval_px.0 < f && f < r.interval_px.1, "{f}: {r:?}");
        }
        // 400 radii: the stretch is 1e-6, far below what a limb shows.
        let fr = frames(40000.0, 400.0, DVec2::new(100.0, -80.0), 0.15, 120);
        let r = estimate_from_outline(&[fr], principal, &opts);
        assert_ne!(r.verdict, LensVerdict::Pinned, "{r:?}");
        // A ball on the axis has no stretch to read.
        let fr = frames(1200.0, 14.0, DVec2::new(0.5, 0.3), 0.15, 120);
        let r = estimate_from_outline(&[fr], principal, &opts);
        assert_ne!(r.verdict, LensVerdict::Pinned, "{r:?}");
    }

    #[test]
    fn rigidity_and_outline_that_disagree_span_both() {
        let fr = frames(1200.0, 14.0, DVec2::new(230.0, 140.0), 0.15, 120);
        let principal = DVec2::new(639.5, 511.5);
        let rigidity = estimate_focal(&[fr], principal, &LensOptions::default());
        let near = Reading {
            verdict: LensVerdict::Pinned,
            focal_px: 1190.0,
            interval_px: (1150.0, 1240.0),
            frames: 100,
        };
        let both = with_outline(rigidity, near, 86.0);
        assert_eq!(both.evidence, LensEvidence::RigidityAndOutline);
        let (lo, hi) = both.interval_px;
        assert!(lo > rigidity.interval_px.0.min(1150.0) - 1.0, "{both:?}");
        assert!(
            hi - lo < rigidity.interval_px.1 - rigidity.interval_px.0,
            "{both:?}"
        );
        let far = Reading {
            focal_px: 2000.0,
            interval_px: (1900.0, 2100.0),
            ..near
        };
        let both = with_outline(rigidity, far, 86.0);
        assert!(
            both.interval_px.0 <= rigidity.interval_px.0 && both.interval_px.1 >= 2100.0 - 1e-6,
            "{both:?}"
        );
        // The outline alone where the marks said nothing.
        let none = FocalEstimate {
            verdict: LensVerdict::Unpinned,
            ..rigidity
        };
        let alone = with_outline(none, near, 86.0);
        assert_eq!(alone.evidence, LensEvidence::Outline);
        assert!((alone.focal_px - 1190.0).abs() < 1e-6, "{alone:?}");
    }

    #[test]
    fn a_few_frames_do_not_pin_the_lens() {
        let fr = frames(1200.0, 14.0, DVec2::new(230.0, 140.0), 0.3, 6);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_eq!(e.verdict, LensVerdict::Unpinned, "{e:?}");
    }
}

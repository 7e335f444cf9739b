//! The lens estimated from the recording's first frames: while the
//! measurer estimates it, windows (and orientations, sightings) are held;
//! once decided, the held frames are lifted again through the estimated
//! pinhole, their windows measured again, and everything is released.

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::BTreeMap;

use glam::DVec2;

use super::windows::answers;
use super::{FrameObs, Measurer, OrientationRow, window_of};
use crate::frame::Frame;
use crate::measure::lens::{
    self, FocalEstimate, LensEvidence, LensFrame, LensOptions, LensVerdict,
};
use crate::measure::lift::Lifter;
use crate::measure::recurrence::{Turn, agreement};
use crate::measure::{LensUsed, MeasureOptions, WindowResult, estimate, known_layout};

/// Frames the lens is estimated from (or the whole recording, if shorter):
/// 240 frames hold a whole turn down to 1.5°/frame, and the held windows
/// stay small (a few hundred kB per sphere).
pub const LENS_FRAMES: usize = 240;

/// Where the lens estimate stands.
#[derive(Debug, Clone)]
pub(super) enum LensState {
    /// Given (a pinhole), not asked for, or not estimable (crops: the
    /// principal point is unknown).
    Given,
    /// Being estimated: what is held until it is decided.
    Estimating(Box<Pending>),
    /// Decided from the frames.
    Decided(FocalEstimate),
}

/// What the measurer holds while it estimates the lens.
#[derive(Debug, Clone, Default)]
pub(super) struct Pending {
    /// Windows not yet released, in the order they were made.
    windows: Vec<WindowResult>,
    /// Every frame's observation of each sphere (by id), in frame order.
    frames: BTreeMap<usize, Vec<FrameObs>>,
    /// Orientations and sightings not yet released.
    orientations: Vec<OrientationRow>,
    sightings: Vec<known_layout::Sighting>,
    /// The principal point: the first frame's centre.
    principal: Option<DVec2>,
}

impl LensState {
    /// The state a measurement with `opts` starts in.
    pub(super) fn new(opts: &MeasureOptions) -> LensState {
        let estimable = opts.estimate_focal && !opts.crops;
        match opts.lifter {
            Lifter::Orthographic if estimable => LensState::Estimating(Box::default()),
            _ => LensState::Given,
        }
    }
}

impl Measurer {
    /// The lens estimate, once decided (`None` while it is being estimated,
    /// and when the lens was given or cannot be estimated).
    pub fn focal_estimate(&self) -> Option<&FocalEstimate> {
        match &self.lens {
            LensState::Decided(e) => Some(e),
            _ => None,
        }
    }

    /// The lens windows are lifted through now (`None` while it is being
    /// estimated).
    pub fn lens_used(&self) -> Option<LensUsed> {
        let given = |source| LensUsed {
            focal_px: match self.opts.lifter {
                Lifter::Pinhole(c) => c.focal_px(),
                Lifter::Orthographic => f64::INFINITY,
            },
            interval_px: match self.opts.lifter {
                Lifter::Pinhole(c) => (c.focal_px(), c.focal_px()),
                Lifter::Orthographic => (f64::INFINITY, f64::INFINITY),
            },
            source,
        };
        match &self.lens {
            LensState::Estimating(_) => None,
            LensState::Given => Some(match self.opts.lifter {
                Lifter::Pinhole(_) => given("given"),
                Lifter::Orthographic => given("orthographic"),
            }),
            LensState::Decided(e) => Some(LensUsed {
                focal_px: match e.verdict {
                    LensVerdict::Pinned => e.focal_px,
                    _ => f64::INFINITY,
                },
                interval_px: e.interval_px,
                source: match e.verdict {
                    LensVerdict::Pinned => e.evidence.name(),
                    v => v.name(),
                },
            }),
        }
    }

    /// `windows` with the lens they were lifted through.
    pub(super) fn stamp(&self, mut windows: Vec<WindowResult>) -> Vec<WindowResult> {
        let lens = self.lens_used();
        for w in &mut windows {
            w.lens = lens;
            let span_s = f64::from(w.frame_end - w.frame_start) / self.opts.fps;
            w.uncertain = self.opts.tolerance.is_some_and(|t| w.beyond(&t, span_s));
        }
        windows
    }

    /// Decides the lens now, from the frames pushed so far, and returns
    /// the windows held for it (empty unless the lens was being
    /// estimated): for a caller that must stop early (a frame it cannot
    /// read) and keep what was measured.
    pub fn release(&mut self) -> Vec<WindowResult> {
        let held = self.decide_lens();
        let mut out = self.forward(held);
        out.extend(self.flush());
        self.stamp(out)
    }

    /// Holds this frame's windows (and orientations, sightings) while the
    /// lens is estimated; releases everything once it is decided.
    pub(super) fn hold_while_estimating(
        &mut self,
        frame: &Frame,
        out: Vec<WindowResult>,
    ) -> Vec<WindowResult> {
        let LensState::Estimating(held) = &mut self.lens else {
            return out;
        };
        held.principal.get_or_insert_with(|| {
            let (x, y) = crate::geom::principal_point(frame.width, frame.height);
            DVec2::new(x, y)
        });
        for s in &self.spheres {
            if let Some(obs) = s.history.back().filter(|o| o.index == frame.index) {
                held.frames.entry(s.id).or_default().push(obs.clone());
            }
        }
        held.windows.extend(out);
        held.orientations.append(&mut self.orientations);
        held.sightings.append(&mut self.sightings);
        if self.frames_seen >= LENS_FRAMES {
            return self.decide_lens();
        }
        Vec::new()
    }

    /// Decides the lens from the frames held; with a pinned pinhole, lifts
    /// them again and measures their windows again. Returns the windows
    /// held (empty unless estimating).
    pub(super) fn decide_lens(&mut self) -> Vec<WindowResult> {
        let state = std::mem::replace(&mut self.lens, LensState::Given);
        let LensState::Estimating(held) = state else {
            self.lens = state;
            return Vec::new();
        };
        self.opts.sphere.axes = false;
        let Pending {
            mut windows,
            frames,
            mut orientations,
            mut sightings,
            principal,
        } = *held;
        let principal = principal.unwrap_or(DVec2::ZERO);
        let evidence: Vec<Vec<LensFrame>> = frames.values().map(|f| lens_frames(f)).collect();
        let rigidity = lens::estimate_focal(&evidence, principal, &LensOptions::default());
        let outline = lens::estimate_from_outline(&evidence, principal, &LensOptions::default());
        let r_max = (evidence.iter().flatten())
            .map(|f| f.circle.radius)
            .fold(0.0f64, f64::max);
        let geometry = lens::with_outline(rigidity, outline, r_max);
        // The turns pin the lens that makes the windows read them; where
        // they see no misreading (a close lens can tilt the axis and leave
        // the speed), the marks' rigidity and the outlines decide.
        let est = self
            .pin_by_turns(&frames, &windows, principal, &geometry)
            .filter(|t| t.verdict == LensVerdict::Pinned)
            .unwrap_or(geometry);
        self.lens = LensState::Decided(est);
        if est.verdict == LensVerdict::Pinned {
            let u = 1.0 / est.focal_px;
            let mut lifted = frames;
            for f in lifted.values_mut() {
                relift_all(f, u, principal, &self.opts);
            }
            self.measure_again(&lifted, &mut windows);
            for o in &mut orientations {
                if let Some(f) = find(&lifted, o.sphere, o.frame) {
                    o.orientation = f.orientation.clone();
                }
            }
            for s in &mut sightings {
                if let Some(f) = find(&lifted, s.sphere, s.frame) {
                    s.stickers = (f.blobs.iter())
                        .filter(|(_, b)| b.usable())
                        .map(|(id, b)| (*id, b.surface_dir))
                        .collect();
                }
            }
            for s in &mut self.spheres {
                for o in s.history.iter_mut() {
                    if let Some(f) = find(&lifted, s.id, o.index) {
                        *o = f.clone();
                    }
                }
            }
            self.opts.lifter = est.lifter(principal);
        } else {
            self.measure_held(&frames, &mut windows, true);
        }
        self.orientations.splice(0..0, orientations);
        self.sightings.splice(0..0, sightings);
        windows
    }

    /// The windows' agreement with the turns, the held frames lifted
    /// through the pinhole `u = 1/f` (`u = 0`: as held, orthographic):
    /// the turns' median ratio − 1, averaged over spheres by their
    /// independent turns, with its standard error.
    fn misread(
        &self,
        frames: &BTreeMap<usize, Vec<FrameObs>>,
        windows: &[WindowResult],
        turns: &[(usize, Vec<Turn>)],
        (u, principal): (f64, DVec2),
    ) -> Option<(f64, f64)> {
        let mut again = windows.to_vec();
        if u > 0.0 {
            let mut lifted = frames.clone();
            for f in lifted.values_mut() {
                relift_all(f, u, principal, &self.opts);
            }
            self.measure_again(&lifted, &mut again);
        }
        let (mut sum, mut weight, mut var) = (0.0, 0.0, 0.0);
        for (id, t) in turns {
            let speeds: Vec<(f64, f64)> = (again.iter())
                .filter(|w| w.sphere == Some(*id))
                .filter_map(|w| Some((w.time_s, w.outcome.as_ref().ok()?.omega.length())))
                .collect();
            let Some(a) = agreement(t, &speeds) else {
                continue;
            };
            sum += a.median * a.independent;
            weight += a.independent;
            var += (a.spread * a.spread) * a.independent;
        }
        (weight > 0.0).then(|| (sum / weight, (var / weight).sqrt() / weight.sqrt()))
    }

    /// The focal length whose windows read the turns' |ω| (the median turn
    /// agreeing), when the held frames cover a turn: found by regula falsi
    /// between the orthographic lift and the closest camera considered.
    /// `None` without turns, or when no lens explains the windows'
    /// disagreement (the orthographic lift already reads low, or every lens
    /// still reads high: not the lens's doing).
    fn pin_by_turns(
        &self,
        frames: &BTreeMap<usize, Vec<FrameObs>>,
        windows: &[WindowResult],
        principal: DVec2,
        rigidity: &FocalEstimate,
    ) -> Option<FocalEstimate> {
        let turns: Vec<(usize, Vec<Turn>)> = self
            .turns()
            .into_iter()
            .filter(|(_, t)| !t.is_empty())
            .collect();
        if turns.is_empty() {
            return None;
        }
        let r_max = (frames.values().flatten())
            .filter_map(|o| o.circle.ok().map(|c| c.radius))
            .fold(0.0f64, f64::max);
        let u_max = LensOptions::default().max_radius_over_focal / r_max.max(1.0);
        let g = |u: f64| self.misread(frames, windows, &turns, (u, principal));
        let (g0, se0) = g(0.0)?;
        let mut est = FocalEstimate {
            evidence: LensEvidence::Recurrence,
            orthographic_error: g0.max(0.0),
            ..*rigidity
        };
        if g0 <= 1.96 * se0 {
            est.verdict = LensVerdict::Telecentric;
            est.focal_px = f64::INFINITY;
            est.interval_px = (1.0 / u_max, f64::INFINITY);
            return Some(est);
        }
        let (u, se) = first_root(g, g0, se0, u_max)?;
        // The slope of the misreading in u, from the orthographic end.
        let slope = g0 / u.max(1e-12);
        let sigma = se / slope;
        est.verdict = LensVerdict::Pinned;
        est.focal_px = 1.0 / u;
        est.interval_px = (
            1.0 / (u + 1.96 * sigma),
            if u > 1.96 * sigma {
                1.0 / (u - 1.96 * sigma)
            } else {
                f64::INFINITY
            },
        );
        Some(est)
    }

    /// Each held window measured again from the lifted frames.
    fn measure_again(&self, lifted: &BTreeMap<usize, Vec<FrameObs>>, windows: &mut [WindowResult]) {
        self.measure_held(lifted, windows, false);
    }

    /// Each held window (with `cut_only`, each that did not answer and
    /// whose growth its sphere's first frames cut short) measured again
    /// from the held observations `held` (by sphere id): from its own
    /// frames and, where its sphere's first frames cut its growth short,
    /// the frames after it (see [`window_of`]).
    fn measure_held(
        &self,
        held: &BTreeMap<usize, Vec<FrameObs>>,
        windows: &mut [WindowResult],
        cut_only: bool,
    ) {
        use rayon::prelude::{IntoParallelRefMutIterator, ParallelIterator};
        let (k, longest) = (self.opts.window, self.opts.longest_window());
        // (Each window on its own: in parallel, the same on any thread count.)
        windows.par_iter_mut().for_each(|w| {
            let Some(id) = w.sphere else { return };
            let Some(f) = held.get(&id) else { return };
            let Some(j) = f.iter().position(|o| o.index == w.reach.1) else {
                return;
            };
            if j + 1 < k || (cut_only && (j + 1 >= longest || answers(w, &self.opts))) {
                return;
            }
            let from = (j + 1).saturating_sub(longest);
            // Measured again whole: the relifted frames may answer over
            // fewer frames than before (or need more).
            *w = window_of(&f[from..], j - from, id, &self.opts);
        });
    }
}

/// Sphere `id`'s held observation of frame `index`.
fn find(frames: &BTreeMap<usize, Vec<FrameObs>>, id: usize, index: u32) -> Option<&FrameObs> {
    frames.get(&id)?.iter().find(|o| o.index == index)
}

/// The lens evidence of one sphere's observations (lifted orthographically
/// when they were made): its outlines and its whole marks' image positions.
fn lens_frames(frames: &[FrameObs]) -> Vec<LensFrame> {
    frames
        .iter()
        .filter_map(|o| {
            let circle = o.circle.ok()?;
            let ortho = Lifter::Orthographic.for_circle(&circle);
            Some(LensFrame {
                circle,
                marks: (o.blobs.iter())
                    .filter(|(_, b)| b.usable())
                    .filter_map(|(id, b)| Some((*id, ortho.project(b.surface_dir)?)))
                    .collect(),
            })
        })
        .collect()
}

/// One observation lifted again through the pinhole `u = 1/f` (it was
/// lifted orthographically): each mark's surface centre and pixel mean,
/// and with a layout the frame's orientation.
/// [`relift`] of one sphere's observations in frame order, each frame's
/// orientation predicted from the ones lifted again before it.
fn relift_all(frames: &mut [FrameObs], u: f64, principal: DVec2, opts: &MeasureOptions) {
    for k in 0..frames.len() {
        let (done, rest) = frames.split_at_mut(k);
        let o = &mut rest[0];
        let prior = super::observe::prior_orientations(done.iter(), o.index, opts.max_gap_frames);
        let predicted = known_layout::orient::carried(&prior, o.time_s);
        relift(o, u, principal, opts, predicted);
    }
}

fn relift(
    o: &mut FrameObs,
    u: f64,
    principal: DVec2,
    opts: &MeasureOptions,
    predicted: Option<glam::DQuat>,
) {
    let Ok(circle) = o.circle else { return };
    let ortho = Lifter::Orthographic.for_circle(&circle);
    let pinhole = lens::lift_at(&circle, u, principal);
    for (_, b) in &mut o.blobs {
        if let Some(p) = ortho.project(b.surface_dir) {
            b.surface_dir = pinhole.direction(p);
        }
        b.mean_dir = pinhole.direction(b.mean_px);
    }
    if let Some(l) = &opts.layout {
        o.orientation = estimate::frame_orientation(o, l, predicted);
    }
}

/// The first root of the misreading `g(u)` (with its standard error) in
/// `(0, u_max]`, `g(0) = g0 > 0`: the first sign change on a coarse grid,
/// then regula falsi; the root and its standard error, `None` when `g`
/// stays positive or cannot be evaluated.
fn first_root(
    g: impl Fn(f64) -> Option<(f64, f64)>,
    g0: f64,
    se0: f64,
    u_max: f64,
) -> Option<(f64, f64)> {
    // The first sign change on a coarse grid (closer still, the
    // misreading turns back up: a lens that close does not fit).
    // Every point evaluated: (u, misreading, its standard error).
    let mut seen = vec![(0.0, g0, se0)];
    let at = |u: f64, seen: &mut Vec<(f64, f64, f64)>| -> Option<f64> {
        let (gu, se) = g(u)?;
        seen.push((u, gu, se));
        Some(gu)
    };
    let (mut a, mut fa) = (0.0, g0);
    let (mut b, mut fb) = (u_max, f64::NAN);
    for k in 1..=8 {
        let u = u_max * k as f64 / 8.0;
        let gu = at(u, &mut seen)?;
        if gu < 0.0 {
            (b, fb) = (u, gu);
            break;
        }
        (a, fa) = (u, gu);
    }
    if !(fb < 0.0) {
        return None;
    }
    // Regula falsi (Illinois), to a misreading of 0.02 % (a fortieth of
    // the scatter of one turn's ratio on SpinDOE's frames, 0.8 %).
    let mut side = 0;
    for _ in 0..10 {
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = at(c, &mut seen)?;
        if fc.abs() < 2e-4 {
            break;
        }
        if fc > 0.0 {
            (a, fa) = (c, fc);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            (b, fb) = (c, fc);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    let (u, _, se) = seen
        .iter()
        .copied()
        .min_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))?;
    Some((u, se))
}

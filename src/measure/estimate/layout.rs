//! A window's ω with a sticker layout: each frame's orientation against
//! the layout, then one ω through the orientations.

use super::circle_error;
use crate::measure::known_layout::{self, Layout, Orientation};
use crate::measure::observation::FrameObs;
use crate::measure::spread::student_t975;
use crate::measure::{Ambiguity, Estimate, Failure, MeasureOptions, Method, Spread};
use crate::stats::{Z_975, middle};

/// Fewest oriented frames a window's spin is taken from with a layout:
/// two orientations give a spin whatever they are (one step has nothing to
/// agree with), three give two steps that one ω must explain. Measured on
/// the fast-spin sweep (1440 trials at 30-170°/frame): of the 6 trials
/// answered confidently wrong, the windows with two oriented frames, each
/// from 3 matched stickers, gave |ω| 30 % low.
pub(crate) const MIN_ORIENTED: usize = 3;

/// With a sticker layout (instead of steps 3-7): each frame's orientation
/// against the layout (found when the frame was observed), then one ω
/// through the orientations, aliases
/// chosen under `o.max_speed_rad_s`.
pub(super) fn from_layout(
    h: &[FrameObs],
    o: &MeasureOptions,
    method: Method,
) -> Result<Estimate, Failure> {
    let oriented: Vec<(f64, &Orientation)> = h
        .iter()
        .filter_map(|f| Some((f.time_s, f.orientation.as_ref()?)))
        .collect();
    if oriented.len() < MIN_ORIENTED {
        return Err(Failure::LayoutUnmatched {
            oriented: oriented.len(),
            frames: h.len(),
        });
    }
    let chain = consistent_chain(&oriented, o.max_speed_rad_s);
    let limit = step_limit(&oriented);
    let result = fit_dropping_rivals(&chain, limit, o.max_speed_rad_s);
    match result {
        Ok((_, residual)) if residual > limit => Err(Failure::LayoutUnmatched {
            oriented: oriented.len(),
            frames: h.len(),
        }),
        Ok((omega, residual)) => Ok(Estimate {
            omega,
            stickers: oriented.iter().map(|(_, x)| x.matched).sum::<usize>()
                / oriented.len().max(1),
            residual,
            method,
            spread: layout_spread(&chain, omega, residual, orientation_error(&oriented))
                .with_tilt(omega, circle_error(h)),
            // (The first and last frames oriented.)
            span_s: (oriented[0].0, oriented[oriented.len() - 1].0),
        }),
        Err(known_layout::SpinError::TooFewFrames(n)) => Err(Failure::LayoutUnmatched {
            oriented: n,
            frames: h.len(),
        }),
        Err(known_layout::SpinError::Ambiguous(c)) => {
            Err(Failure::TrackAmbiguous(Ambiguity::Spins {
                candidates_rpm: c.iter().map(|w| w * 60.0 / std::f64::consts::TAU).collect(),
            }))
        }
    }
}

/// The standard errors of a window's ω through its orientations (our
/// addition): each frame's orientation off by a small rotation of σ_q per
/// axis, the steps' fitted ω (their time-weighted mean) telescopes to the
/// first and last frames', `Var = 2 σ_q² / T²` per axis over the
/// window's span T. σ_q is the larger of what the steps' misfit shows (the
/// fit's RMS angle per step, three axes, holds `2 σ_q²` per axis) and the
/// frames' own (`frame_error`, see [`orientation_error`]), which a
/// layout's own errors (a learned or hand-glued layout is off by a degree
/// or so per sticker) put into every frame's orientation as the stickers in
/// view change, correlated from frame to frame where the steps' misfit
/// cannot see them. With the few steps of a window the variance is itself
/// uncertain: scaled by (t / z)² of Student's t at 3 (steps − 1) degrees
/// of freedom.
fn layout_spread(
    chain: &[(f64, glam::DQuat)],
    omega: glam::DVec3,
    residual: f64,
    frame_error: f64,
) -> Spread {
    let steps = chain.len().saturating_sub(1);
    let span = match (chain.first(), chain.last()) {
        (Some(a), Some(b)) => b.0 - a.0,
        _ => 0.0,
    };
    let w = omega.length();
    if steps < 2 || !(span > 0.0 && w > 0.0 && residual.is_finite()) {
        return Spread::UNKNOWN;
    }
    let dof = 3.0 * (steps - 1) as f64;
    let per_step = residual * residual / 3.0 * steps as f64 / (steps - 1) as f64;
    let per_axis = per_step.max(2.0 * frame_error * frame_error);
    let t = student_t975(dof) / Z_975;
    let se = (per_axis / (span * span)).sqrt() * t;
    Spread {
        omega_rad_s: se,
        axis_rad: se / w,
        tail: super::super::spread::tail99(dof),
    }
}

/// What one step's misfit may be: a frame's orientation scatters by about
/// its stickers' RMS misfit, a step between two frames by √2 of that; 4 ×
/// the window's median frame misfit, at least 1°. A wrong match in one
/// frame (3 stickers fitting the wrong layout stickers) misfits by far more.
fn step_limit(oriented: &[(f64, &Orientation)]) -> f64 {
    frame_rms(oriented).map_or(1f64.to_radians(), |m| {
        (4.0 * std::f64::consts::SQRT_2 * m).max(1f64.to_radians())
    })
}

/// A frame's orientation error from its stickers' misfit, rad: the median
/// frame's RMS sticker angle over √(its stickers matched), what independent
/// sticker errors leave of a Kabsch fit.
fn orientation_error(oriented: &[(f64, &Orientation)]) -> f64 {
    let mut each: Vec<f64> = oriented
        .iter()
        .map(|(_, x)| x.rms_rad / (x.matched.max(1) as f64).sqrt())
        .collect();
    middle(&mut each).unwrap_or(0.0)
}

/// The window's median frame misfit: the RMS angle of a frame's stickers
/// from the layout's, rad.
fn frame_rms(oriented: &[(f64, &Orientation)]) -> Option<f64> {
    let mut misfits: Vec<f64> = oriented.iter().map(|(_, x)| x.rms_rad).collect();
    middle(&mut misfits)
}

/// One ω through the chained orientations, frames dropped one at a time
/// (each time the one whose loss fits best) while the fit misfits by more
/// than `limit` and more than [`MIN_ORIENTED`] remain: a rival orientation,
/// which a symmetric-looking side gives two frames running on a real ball
/// (SpinDOE's: frames 79-80 and 116-118 of 155, 83° off their neighbours),
/// is dropped with its twin. Returns ω and its misfit.
fn fit_dropping_rivals(
    chain: &[(f64, glam::DQuat)],
    limit: f64,
    max_speed_rad_s: Option<f64>,
) -> Result<(glam::DVec3, f64), known_layout::SpinError> {
    let fit = |skip: &[usize]| {
        let frames: Vec<(f64, glam::DQuat)> = chain
            .iter()
            .enumerate()
            .filter(|(i, _)| !skip.contains(i))
            .map(|(_, f)| *f)
            .collect();
        known_layout::spin(&frames, max_speed_rad_s)
    };
    let mut skip: Vec<usize> = Vec::new();
    let mut result = fit(&skip);
    while matches!(result, Ok((_, r)) if r > limit) && chain.len() - skip.len() > MIN_ORIENTED {
        let best = (0..chain.len())
            .filter(|k| !skip.contains(k))
            .filter_map(|k| {
                let mut s = skip.clone();
                s.push(k);
                fit(&s).ok().map(|r| (k, r))
            })
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1));
        let Some((k, r)) = best else {
            return Err(known_layout::SpinError::TooFewFrames(
                chain.len() - skip.len() - 1,
            ));
        };
        skip.push(k);
        result = Ok(r);
    }
    result
}

/// One orientation per frame from each frame's candidates (the best and
/// the alternatives a symmetric layout leaves): the chain one constant ω
/// explains best. Each start (every candidate pair of the first two frames)
/// is grown frame by frame with the candidate that keeps the misfit
/// lowest. On either branch of a symmetry the relative rotations, and so ω,
/// are the same; a chain that mixes branches misfits by the symmetry's
/// angle.
fn consistent_chain(
    frames: &[(f64, &Orientation)],
    max_speed: Option<f64>,
) -> Vec<(f64, glam::DQuat)> {
    let best: Vec<(f64, glam::DQuat)> = frames
        .iter()
        .map(|(t, x)| (*t, x.camera_from_body))
        .collect();
    if frames.len() < 3 || frames.iter().all(|(_, x)| x.alternatives.is_empty()) {
        return best;
    }
    let cands = |x: &Orientation| -> Vec<glam::DQuat> {
        std::iter::once(x.camera_from_body)
            .chain(x.alternatives.iter().copied())
            .collect()
    };
    let mut found: Option<(f64, Vec<(f64, glam::DQuat)>)> = None;
    for c0 in cands(frames[0].1) {
        for c1 in cands(frames[1].1) {
            let mut chain = vec![(frames[0].0, c0), (frames[1].0, c1)];
            for (t, x) in &frames[2..] {
                let pick = cands(x)
                    .into_iter()
                    .map(|c| {
                        chain.push((*t, c));
                        let r = known_layout::spin::misfit(&chain, max_speed);
                        chain.pop();
                        (r, c)
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(x.camera_from_body, |(_, c)| c);
                chain.push((*t, pick));
            }
            let r = known_layout::spin::misfit(&chain, max_speed);
            if found.as_ref().is_none_or(|(b, _)| r < *b) {
                found = Some((r, chain));
            }
        }
    }
    found.map_or(best, |(_, c)| c)
}

/// One frame's orientation against `layout` from its whole stickers.
pub(crate) fn frame_orientation(
    f: &FrameObs,
    layout: &Layout,
    predicted: Option<glam::DQuat>,
) -> Option<Orientation> {
    f.circle.ok()?;
    let (whole, others): (Vec<_>, Vec<_>) = f.blobs.iter().partition(|(_, b)| b.usable());
    let dirs = |v: Vec<&(usize, crate::measure::stickers::Blob)>| -> Vec<glam::DVec3> {
        v.iter().map(|(_, b)| b.surface_dir).collect()
    };
    let whole = dirs(whole);
    let best = known_layout::orient_among(&whole, &dirs(others), layout);
    let near = predicted.and_then(|p| known_layout::orient_near(&whole, layout, p));
    known_layout::orient::continuing(best, near)
}

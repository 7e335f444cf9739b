//! The marks' rigidity as lens evidence: the focal length whose lift makes
//! the marks move most like points fixed on one rigid sphere (steps 1-3 of
//! the module's method, the grid search and the jackknife).

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::HashMap;

use glam::{DMat3, DVec2, DVec3};
use rayon::iter::{IntoParallelIterator, ParallelIterator};

use crate::measure::estimators::kabsch;
use crate::measure::lift::SphereLift;
use crate::measure::sphere::Circle;
use crate::stats::{Z_975, middle};

use super::{FocalEstimate, LensFrame, LensOptions, LensVerdict, Reading, lift_at};

/// Fewest frames with 2 or more marks for an estimate.
const MIN_FRAMES: usize = 8;

/// A frame whose marks fit the chain's rotation worse than this many
/// times the median of the last [`RECENT`] marks' residuals (once
/// [`MIN_SEEN`] are known) starts a new segment: its links are wrong, as
/// across a jump of frames out of time order. Measured, the median of a
/// frame's residuals over that of the marks before it: at most 2.5 on a
/// rendered take in time order, 6.9 on SpinDOE's real frames (7839 frame
/// fits of the lens search), and 14-260 at the jumps of the same take's
/// frames in the text order of their names, whose rigidity read 3.7 px of
/// misfit through them (0.04 px cut there).
const JUMP: f64 = 10.0;
const RECENT: usize = 32;
const MIN_SEEN: usize = 4;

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

/// Every frame's marks keyed and its rotation started by chaining Kabsch
/// fits to the marks of earlier frames: a mark's key is its (segment,
/// track), numbered densely as the chain meets it; a frame with fewer than
/// 2 marks known, or whose marks no rotation fits (see [`JUMP`]), starts a
/// new segment (at the identity), one with fewer than 2 marks is left out.
fn chain(dirs: &[Vec<(usize, DVec3)>]) -> Chained {
    let mut segment = 0usize;
    let mut key_of: HashMap<(usize, usize), usize> = HashMap::new();
    let mut sum: Vec<DVec3> = Vec::new();
    let mut rot: Vec<Option<DMat3>> = vec![None; dirs.len()];
    let mut keyed: Vec<Vec<(usize, DVec3)>> = vec![Vec::new(); dirs.len()];
    // The marks' residuals about the last frames' fits, radians.
    let mut seen: std::collections::VecDeque<f64> =
        std::collections::VecDeque::with_capacity(RECENT);
    for (i, d) in dirs.iter().enumerate() {
        let pairs: Vec<(DVec3, DVec3)> = d
            .iter()
            .filter_map(|(t, x)| Some((sum[*key_of.get(&(segment, *t))?].normalize(), *x)))
            .collect();
        let fitted = (pairs.len() >= 2)
            .then(|| kabsch(&pairs))
            .flatten()
            .map(|(m, _)| m);
        // A frame whose marks no rotation of the chain's fits (its links
        // wrong: a jump in the recording) starts a new segment.
        let jumped = fitted.is_some_and(|m| {
            let mut res: Vec<f64> = pairs.iter().map(|(a, b)| (m * *a - *b).length()).collect();
            let here = middle(&mut res).unwrap_or(0.0);
            let mut recent: Vec<f64> = seen.iter().copied().collect();
            let typical = middle(&mut recent);
            // (At least 1e-6 rad: far below any centre's error, 1e-4 px
            // at r 100 px, so that noiseless marks do not split.)
            let jumped =
                seen.len() >= MIN_SEEN && typical.is_some_and(|t| here > JUMP * t.max(1e-6));
            if !jumped {
                for x in res {
                    if seen.len() == RECENT {
                        seen.pop_front();
                    }
                    seen.push_back(x);
                }
            }
            jumped
        });
        let r = if pairs.len() >= 2 && !jumped {
            fitted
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
    Chained {
        rot,
        keyed,
        keys: sum.len(),
    }
}

/// The frames chained ([`chain`]).
struct Chained {
    /// Each frame's rotation, body to camera (none: left out).
    rot: Vec<Option<DMat3>>,
    /// Each frame's marks as (key, camera-frame direction).
    keyed: Vec<Vec<(usize, DVec3)>>,
    /// Marks keyed in all.
    keys: usize,
}

/// The marks' body directions and the frames' rotations by alternating
/// averages and Kabsch fits (at most 12 rounds, until no rotation entry
/// moves by 1e-7); returns the body directions, the rotations refined in
/// place.
fn alternate(keyed: &[Vec<(usize, DVec3)>], rot: &mut [Option<DMat3>], keys: usize) -> Vec<DVec3> {
    let mut body = vec![DVec3::ZERO; keys];
    for _ in 0..12 {
        body.iter_mut().for_each(|b| *b = DVec3::ZERO);
        for (d, r) in keyed.iter().zip(rot.iter()) {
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
    body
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
    // Step 2: chain, then alternate.
    let Chained {
        mut rot,
        keyed,
        keys,
    } = chain(&dirs);
    let body = alternate(&keyed, &mut rot, keys);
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
    // (Each candidate is one pure sum, evaluated in parallel and collected
    // in grid order: the same values on any thread count.)
    let values: Vec<(isize, Misfit)> = (lo..=hi).into_par_iter().map(|i| (i, eval(i))).collect();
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

/// The jackknife's standard error of the vertex over `k` blocks of each
/// sphere's frames (each left out in turn, the search within `window`);
/// infinite when fewer than two blocks' searches succeed.
fn jackknife_sigma(
    kept: &[Vec<LensFrame>],
    principal: DVec2,
    h: f64,
    window: std::ops::RangeInclusive<usize>,
    k: usize,
) -> f64 {
    let leave: Vec<f64> = (0..k)
        .into_par_iter()
        .filter_map(|b| {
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
            search(&part, principal, h, window.clone()).map(|(v, _, _)| v)
        })
        .collect();
    if leave.len() < 2 {
        return f64::INFINITY;
    }
    let n = leave.len() as f64;
    let mean = leave.iter().sum::<f64>() / n;
    ((n - 1.0) / n * leave.iter().map(|v| (v - mean).powi(2)).sum::<f64>()).sqrt()
}

/// The vertices found with every limb read [`LIMB_BIAS_PX`] in and out
/// (searched within `wide`; `None` where no vertex was found).
fn limb_bias_vertices(
    kept: &[Vec<LensFrame>],
    principal: DVec2,
    h: f64,
    wide: std::ops::RangeInclusive<usize>,
) -> [Option<f64>; 2] {
    let at = |dr: f64| {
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
        search(&refs, principal, h, wide.clone()).map(|(v, _, _)| v)
    };
    let (inward, outward) = rayon::join(|| at(-LIMB_BIAS_PX), || at(LIMB_BIAS_PX));
    [inward, outward]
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
        orthographic_error: opts.max_radius_over_focal,
        ..FocalEstimate::unpinned()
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
    let sigma_jack = jackknife_sigma(&kept, principal, h, window, opts.blocks.max(2));
    let sigma = sigma_curv.max(sigma_jack);
    let (mut lo_u, mut hi_u) = (vertex - Z_975 * sigma, vertex + Z_975 * sigma);
    // A limb read half a pixel in or out (the bias of the limb on shaded,
    // blurred outlines in our limb tests: 0.4-0.9 px) trades against the
    // lens: the interval spans the estimates at both radii.
    // (Searched within 2 steps of the estimate, the jackknife's within 1:
    // a sample or a radius moves the vertex less; a vertex beyond the
    // window is found by the parabola about its edge, a step out at most.)
    let wide = best.saturating_sub(2 * reach)..=(best + 2 * reach).min(opts.steps);
    for v in limb_bias_vertices(&kept, principal, h, wide) {
        match v {
            Some(v) => {
                lo_u = lo_u.min(v);
                hi_u = hi_u.max(v);
            }
            None => hi_u = f64::INFINITY,
        }
    }
    with_interval(unpinned, vertex, (lo_u, hi_u), sigma, r_max, opts)
}

/// The estimate `e` given the vertex `u = 1/f` and its interval in `u`
/// (`sigma` its standard error): pinned when the interval excludes the
/// orthographic lift, telecentric when it reaches it, left unpinned when
/// it is unbounded or reaches past the closest camera considered.
fn with_interval(
    mut e: FocalEstimate,
    vertex: f64,
    (lo_u, hi_u): (f64, f64),
    sigma: f64,
    r_max: f64,
    opts: &LensOptions,
) -> FocalEstimate {
    let u_max = opts.max_radius_over_focal / r_max;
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

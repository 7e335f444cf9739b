//! One window's observations → ω, or the failure that says why not.
//!
//! The steps, in order (each a function below, each refusal a named
//! [`Failure`]):
//! 1. [`sphere_seen`]: the sphere was found in every frame of the window;
//! 2. [`stickers_seen`]: marks were found at all (`no_markers`,
//!    `too_few_sticker_pixels`), and some were whole (`sticker_at_limb`);
//! 3. [`links_unambiguous`]: the frame-to-frame links are not ambiguous in
//!    numbers (aliasing, `track_ambiguous`);
//! 4. [`tracks`]: the linked stickers' directions over the window;
//! 5. the estimator: `paper` (eq. 1–2 on the longest track), `tls`, `rigid`,
//!    or `auto` (tls, else rigid);
//! 6. [`misfit_ok`]: links that join different stickers still give an ω,
//!    a confident wrong one, but they fit one rotation badly: refused as
//!    `track_ambiguous` with the misfit;
//! 7. [`blame_aliasing`]: a window whose fit found too few positions or a
//!    degenerate one while some links were ambiguous fails as
//!    `track_ambiguous` (the ambiguity is the cause), not as the symptom.

use super::estimators::{self, Track};
use super::known_layout::{self, Layout, Orientation};
use super::observation::FrameObs;
use super::spread::{CircleError, circle_share, spread, student_t975};
use super::{Ambiguity, Estimate, Failure, MeasureOptions, Method, Spread};
use crate::stats::{Z_975, middle};

/// Which of a window's blobs its fit takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Marks {
    /// Whole blobs inside the limb's margin ([`Blob::usable`](super::stickers::Blob)).
    Inside,
    /// Also the whole blobs near the limb, for a window that cannot answer
    /// without them.
    NearLimb,
}

impl Marks {
    fn takes(self, b: &super::stickers::Blob) -> bool {
        match self {
            Marks::Inside => b.usable(),
            Marks::NearLimb => b.usable_near_limb(),
        }
    }
}

/// The estimate of one window (`h`: the window's observations of one
/// sphere, oldest first) with `method`, from the blobs `marks` takes.
pub(super) fn estimate(
    h: &[FrameObs],
    o: &MeasureOptions,
    method: Method,
    marks: Marks,
) -> Result<Estimate, Failure> {
    sphere_seen(h, o)?;
    stickers_seen(h, o, marks)?;
    if o.layout.is_some() {
        return from_layout(h, o, method);
    }
    let links = links_unambiguous(h, o)?;
    let surface = tracks(h, false, marks);
    if surface.is_empty() {
        return Err(if links.ambiguous > 0 {
            links.failure(None)
        } else {
            Failure::TooFewFrames { got: 1, need: 2 }
        });
    }
    // (The paper's lifted pixel means, only for the paper's estimate.)
    let paper_tracks = if method == Method::Paper {
        tracks(h, true, marks)
    } else {
        Vec::new()
    };
    let result = match method {
        Method::Paper => paper(&paper_tracks, o),
        Method::Tls => tls(h, &surface, o),
        Method::Rigid => rigid(&surface),
        // The paper's fit is tls restricted to one track: where tls finds
        // the data degenerate, the paper's answer would only look precise.
        Method::Auto => tls(h, &surface, o).or_else(|e| rigid(&surface).map_err(|_| e)),
        // (Refused when the options are made: `layout` needs a layout.)
        Method::Layout => Err(Failure::LayoutUnmatched {
            oriented: 0,
            frames: h.len(),
        }),
    };
    result
        .and_then(|e| misfit_ok(e, &links, o))
        .map(|e| with_circle_error(e, h, &surface, &paper_tracks, o))
        .map_err(|e| blame_aliasing(e, &links))
}

/// The window's outline error (see [`CircleError`]), from its frames'
/// limb fits: the median inlier RMS of the limb points about the fitted
/// outline, a per-frame measure of how well the limb is read.
fn circle_error(h: &[FrameObs]) -> Option<CircleError> {
    let circles: Vec<_> = h.iter().filter_map(|f| f.circle.ok()).collect();
    let mut rms: Vec<f64> = circles.iter().map(|c| c.rms).collect();
    let mut radii: Vec<f64> = circles.iter().map(|c| c.radius).collect();
    let rms = middle(&mut rms)?;
    Some(CircleError {
        center_px: rms,
        radius_px: rms,
        radius: middle(&mut radii)?,
    })
}

/// `e` with the outline's share of its errors added (in quadrature) to
/// the marks' own ([`circle_share`], refitting with the estimator that
/// made `e`).
fn with_circle_error(
    mut e: Estimate,
    h: &[FrameObs],
    surface: &[Track],
    paper_tracks: &[Track],
    o: &MeasureOptions,
) -> Estimate {
    let Some(err) = circle_error(h) else {
        return e;
    };
    let (along, across) = match e.method {
        Method::Tls => circle_share(surface, e.omega, err, |t| {
            tls(h, t, o).ok().map(|x| x.omega)
        }),
        Method::Rigid => circle_share(surface, e.omega, err, |t| rigid(t).ok().map(|x| x.omega)),
        Method::Paper => circle_share(paper_tracks, e.omega, err, |t| {
            paper(t, o).ok().map(|x| x.omega)
        }),
        _ => (0.0, 0.0),
    };
    e.spread = Spread {
        omega_rad_s: (e.spread.omega_rad_s.powi(2) + along).sqrt(),
        axis_rad: (e.spread.axis_rad.powi(2) + across).sqrt(),
    };
    e
}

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
fn from_layout(h: &[FrameObs], o: &MeasureOptions, method: Method) -> Result<Estimate, Failure> {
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
pub(super) fn frame_orientation(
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

/// Step 1: the sphere is in every frame of the window.
fn sphere_seen(h: &[FrameObs], o: &MeasureOptions) -> Result<(), Failure> {
    match h.iter().find(|f| f.circle.is_err()) {
        Some(miss) => Err(Failure::SphereNotFound {
            frame: miss.index,
            best_support: miss.circle.err().unwrap_or(0.0),
            min_support: o.sphere.min_support,
            best: miss.refused.clone(),
        }),
        None => Ok(()),
    }
}

/// Step 2: marks were found, and some of them whole.
fn stickers_seen(h: &[FrameObs], o: &MeasureOptions, marks: Marks) -> Result<(), Failure> {
    let seen: usize = h.iter().map(|f| f.blobs.len()).sum();
    if seen == 0 && h.iter().all(|f| f.no_markers) {
        return Err(Failure::NoMarkers {
            looked_for: o
                .stickers
                .kinds
                .iter()
                .map(|m| m.name())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    if seen == 0 {
        return Err(Failure::TooFewStickerPixels {
            count: h.iter().map(|f| f.largest_blob).max().unwrap_or(0),
            minimum: o.stickers.min_area_px,
        });
    }
    let usable: usize = h
        .iter()
        .map(|f| f.blobs.iter().filter(|(_, b)| marks.takes(b)).count())
        .sum();
    if usable == 0 {
        return Err(Failure::StickerAtLimb { count: seen });
    }
    Ok(())
}

/// How the window's frame-to-frame links went.
struct Links {
    /// Links that had a rival candidate as near.
    ambiguous: usize,
    /// Links attempted (blobs in every frame but the last).
    attempted: usize,
}

impl Links {
    fn failure(&self, misfit: Option<f64>) -> Failure {
        Failure::TrackAmbiguous(Ambiguity::Links {
            count: self.ambiguous,
            attempted: self.attempted,
            misfit,
        })
    }
}

/// Step 3: aliasing. When stickers move about as far per frame as they are
/// apart, nearest-neighbour links turn ambiguous in numbers (measured: none
/// at 7°/frame, 30 % at 50°/frame with 37° spacing). Past
/// `track.max_ambiguous_fraction` the surviving links are as likely wrong
/// as right, and a fit on them gives a confident, wrong ω; the window is
/// refused instead.
fn links_unambiguous(h: &[FrameObs], o: &MeasureOptions) -> Result<Links, Failure> {
    let links = Links {
        ambiguous: h.iter().map(|f| f.ambiguous).sum(),
        attempted: h
            .iter()
            .take(h.len().saturating_sub(1))
            .map(|f| f.blobs.len())
            .sum(),
    };
    if links.ambiguous > 0
        && links.ambiguous as f64 > o.track.max_ambiguous_fraction * links.attempted.max(1) as f64
    {
        return Err(links.failure(None));
    }
    Ok(links)
}

/// Step 4: each linked sticker's usable directions over the window (at
/// least two): sphere-surface centres for our estimators, or the paper's
/// lifted 2D pixel means (`paper`).
pub(super) fn tracks(h: &[FrameObs], paper: bool, marks: Marks) -> Vec<Track> {
    let mut ids: Vec<usize> = h
        .iter()
        .flat_map(|f| f.blobs.iter().map(|(id, _)| *id))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids.iter()
        .map(|id| {
            h.iter()
                .filter_map(|f| {
                    f.blobs
                        .iter()
                        .find(|(i, b)| i == id && marks.takes(b))
                        .map(|(_, b)| (f.time_s, if paper { b.mean_dir } else { b.surface_dir }))
                })
                .collect::<Track>()
        })
        .filter(|t| t.len() >= 2)
        .collect()
}

/// `tls`: one axis shared by every track, then the speed about it.
fn tls(h: &[FrameObs], tracks: &[Track], o: &MeasureOptions) -> Result<Estimate, Failure> {
    let r = h
        .iter()
        .filter_map(|f| f.circle.ok())
        .map(|c| c.radius)
        .fold(0.0, f64::max);
    let floor = o.centroid_floor_px / r.max(1.0);
    let (axis, kept) = estimators::tls_fit(tracks, floor).map_err(Failure::from_fit)?;
    let kept: Vec<Track> = kept.into_iter().map(|i| tracks[i].clone()).collect();
    let (w, res) = estimators::speed(axis, &kept).map_err(Failure::from_fit)?;
    let mut sp = spread(&kept, axis * w, res, false);
    // The information above is a constant rotation's, fitted to every
    // sighting at once; `tls` pools each track's plane instead and scatters
    // more (its axis intervals held the truth in 88 % at 3°/frame on the
    // default sweep). Where three or more tracks allow it, the axis's error
    // is also taken by leaving each track out in turn, the wider standing.
    if let Some(j) = tls_jackknife(&kept, axis, floor) {
        sp.axis_rad = sp.axis_rad.max(j);
    }
    Ok(Estimate {
        omega: axis * w,
        stickers: kept.len(),
        residual: res,
        method: Method::Tls,
        spread: sp,
    })
}

/// The jackknife's standard error (rad, along each direction across it)
/// of the `tls` axis `axis` over `tracks`, each left out in turn, scaled
/// to Student's t at n − 1 degrees of freedom as the sandwich is; `None`
/// with fewer than 3 tracks or 3 refits.
fn tls_jackknife(tracks: &[Track], axis: glam::DVec3, floor: f64) -> Option<f64> {
    let n = tracks.len();
    if n < 3 {
        return None;
    }
    let refits: Vec<glam::DVec3> = (0..n)
        .filter_map(|i| {
            let rest: Vec<Track> = tracks
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, t)| t.clone())
                .collect();
            let (a, _) = estimators::tls_fit(&rest, floor).ok()?;
            Some(if a.dot(axis) < 0.0 { -a } else { a })
        })
        .collect();
    let k = refits.len() as f64;
    if k < 3.0 {
        return None;
    }
    let mean = refits
        .iter()
        .copied()
        .sum::<glam::DVec3>()
        .normalize_or_zero();
    let sum_sq: f64 = refits
        .iter()
        .map(|a| a.cross(mean).length().asin().powi(2))
        .sum();
    // (Two directions share the squared angles: each carries half.)
    let var = (k - 1.0) / k * sum_sq / 2.0;
    let t = super::spread::student_t975(k - 1.0) / crate::stats::Z_975;
    Some(var.sqrt() * t)
}

/// `rigid`: rotations between consecutive frames (Kabsch), then one
/// constant ω through every frame (the average is its start).
pub(super) fn rigid(tracks: &[Track]) -> Result<Estimate, Failure> {
    let (w, res) = estimators::rigid_omega(tracks).map_err(Failure::from_fit)?;
    let (w, res) = estimators::refine(tracks, w).unwrap_or((w, res));
    Ok(Estimate {
        omega: w,
        stickers: tracks.len(),
        residual: res,
        method: Method::Rigid,
        spread: spread(tracks, w, res, false),
    })
}

/// `paper`: Lin & Yang eq. (1)–(2) on the window's longest track of 2D
/// pixel means, then the speed about that axis.
fn paper(t: &[Track], o: &MeasureOptions) -> Result<Estimate, Failure> {
    let Some(longest) = t.iter().max_by_key(|t| t.len()) else {
        return Err(Failure::TooFewFrames { got: 1, need: 3 });
    };
    if longest.len() < 3 {
        return Err(Failure::TooFewFrames {
            got: longest.len(),
            need: 3,
        });
    }
    let axis = estimators::paper_axis(longest, o.paper_limit_deg).map_err(Failure::from_fit)?;
    let (w, res) =
        estimators::speed(axis, std::slice::from_ref(longest)).map_err(Failure::from_fit)?;
    Ok(Estimate {
        omega: axis * w,
        stickers: 1,
        residual: res,
        method: Method::Paper,
        spread: spread(std::slice::from_ref(longest), axis * w, res, true),
    })
}

/// Step 6: an estimate whose stickers disagree with one rotation by more
/// than `track.max_misfit` (sphere radii) came from wrong links.
fn misfit_ok(e: Estimate, links: &Links, o: &MeasureOptions) -> Result<Estimate, Failure> {
    if e.residual > o.track.max_misfit {
        Err(links.failure(Some(e.residual)))
    } else {
        Ok(e)
    }
}

/// Step 7: with ambiguous links in the window, too few positions or a
/// degenerate fit are the ambiguity's symptoms; report the cause.
fn blame_aliasing(e: Failure, links: &Links) -> Failure {
    match e {
        Failure::TooFewFrames { .. } | Failure::DegenerateFit { .. } if links.ambiguous > 0 => {
            links.failure(None)
        }
        other => other,
    }
}

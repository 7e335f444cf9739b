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

use super::drift::{drift_error, drift_of_offsets};
use super::estimators::{self, Track};
use super::observation::FrameObs;
use super::spread::{CircleError, circle_share, spread};
use super::{Ambiguity, Estimate, Failure, MeasureOptions, Method};
use crate::stats::middle;

mod layout;

use layout::from_layout;
pub(crate) use layout::{MIN_ORIENTED, frame_orientation};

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
/// With `probe`, an answer whose marks alone already put its interval past
/// the options' tolerance is returned without the outline's share of its
/// errors (a try that cannot answer need not pay for it: that share only
/// widens the interval).
pub(super) fn estimate(
    h: &[FrameObs],
    o: &MeasureOptions,
    method: Method,
    marks: Marks,
    probe: bool,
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
    let span_s = f64::from(h[h.len() - 1].index - h[0].index) / o.fps;
    let past = |e: &Estimate| {
        probe
            && o.tolerance
                .as_ref()
                .is_some_and(|t| e.beyond(e.spread, t, span_s))
    };
    result
        .and_then(|e| misfit_ok(e, &links, o))
        .map(|e| {
            if past(&e) {
                e
            } else {
                with_circle_error(e, h, &surface, &paper_tracks, o)
            }
        })
        .map_err(|e| blame_aliasing(e, &links))
}

/// The window's outline error (see [`CircleError`]), from its frames'
/// limb fits: the median of their offset errors ([`error_px`]:
/// the part of the limb points' scatter about the outline that moves the
/// outline as a whole), a per-frame measure of how well the limb is read,
/// and the drift of the frames' centres ([`drift_error`]).
///
/// [`error_px`]: crate::measure::sphere::Circle::error_px
fn circle_error(h: &[FrameObs]) -> Option<CircleError> {
    let found: Vec<_> = h
        .iter()
        .filter_map(|f| f.circle.ok().map(|c| (f.time_s, c)))
        .collect();
    let mut error: Vec<f64> = found.iter().map(|(_, c)| c.error_px).collect();
    let mut radius_error: Vec<f64> = found.iter().map(|(_, c)| c.radius_error_px).collect();
    let mut radii: Vec<f64> = found.iter().map(|(_, c)| c.radius).collect();
    let error = middle(&mut error)?;
    let mut rms: Vec<f64> = found.iter().map(|(_, c)| c.rms).collect();
    let centres: Vec<(f64, glam::DVec2)> = found.iter().map(|(t, c)| (*t, c.center)).collect();
    Some(CircleError {
        center_px: error,
        // (`fit_outline` makes radius errors >= the offset error; the max
        // holds that for circles built elsewhere, `Circle`'s fields being
        // public.)
        radius_px: middle(&mut radius_error)?.max(error),
        radius: middle(&mut radii)?,
        scatter_px: middle(&mut rms)?,
        // (Too few frames to see the centres' scatter about their line:
        // each centre's own error read from its limb stands for it.)
        drift_px_s: drift_error(&centres)
            .or_else(|| drift_of_offsets(&centres, error))
            .unwrap_or(f64::NAN),
        mid_s: centres.iter().map(|(t, _)| t).sum::<f64>() / centres.len() as f64,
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
    e.spread = e.spread.plus(along, across);
    e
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
        span_s: span_of(&kept),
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
        span_s: span_of(tracks),
    })
}

/// The times of the first and last sightings of `tracks`, s.
fn span_of(tracks: &[Track]) -> (f64, f64) {
    let times = tracks.iter().flatten().map(|(t, _)| *t);
    let first = times.clone().fold(f64::INFINITY, f64::min);
    (first, times.fold(f64::NEG_INFINITY, f64::max))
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
        span_s: span_of(std::slice::from_ref(longest)),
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

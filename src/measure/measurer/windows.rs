//! The windows a sphere's observations give: the last `window` frames,
//! grown over the frames before them, and the whole blobs near the limb
//! taken in, while the window cannot answer; where the sphere's first
//! frames cut that growth short, over the frames after them.

use glam::DVec2;

use super::{FrameObs, SphereState};
use crate::measure::estimate::{self, Marks};
use crate::measure::sphere::Circle;
use crate::measure::{Failure, MeasureOptions, Method, WindowResult};

/// The window ending at sphere `st`'s latest frame, once it is full; its
/// ω also predicts where its stickers go next.
pub(super) fn window(st: &mut SphereState, opts: &MeasureOptions) -> Option<WindowResult> {
    let k = opts.window;
    if st.history.len() < k {
        return None;
    }
    let h = st.history.make_contiguous();
    let w = window_of(h, h.len() - 1, st.id, opts);
    let predicted = if opts.link_method == opts.method && w.reach.0 == h[h.len() - k].index {
        w.outcome.clone()
    } else {
        estimate::estimate(
            &h[h.len() - k..],
            opts,
            opts.link_method,
            Marks::Inside,
            true,
        )
    };
    if let Ok(e) = &predicted {
        st.omega = Some(e.omega);
    }
    Some(w)
}

/// The window of sphere `id` ending at its observation `h[end]` (`h`
/// oldest first, at least `opts.window` of them up to `end`): its last
/// `window` frames, grown over the frames before them while it cannot
/// answer certainly (see [`MeasureOptions::max_window`]), from the whole
/// blobs inside the limb's margin; where no length answers from those, the
/// same lengths again with the whole blobs near the limb too (see
/// [`Marks`]). Where `h` begins too late for the longest window (the
/// sphere's first frames) and no length answers, the window is grown over
/// the frames of `h` after `end` too: the windows from `h`'s first frame,
/// in the same steps, up to the longest (again inside marks first).
pub(in crate::measure) fn window_of(
    h: &[FrameObs],
    end: usize,
    id: usize,
    opts: &MeasureOptions,
) -> WindowResult {
    let back = &h[..=end];
    let k = opts.window.min(back.len());
    let first = fixed_window(&back[back.len() - k..], id, opts, Marks::Inside, false);
    if answers(&first, opts) {
        return first;
    }
    let longest = opts.longest_window().max(k);
    let before = lengths(k, longest.min(back.len()));
    for (part, marks) in tries(&before, 1, opts).map(|(n, m)| (&back[back.len() - n..], m)) {
        if let Some(w) = answered(part, id, opts, marks, &first) {
            return w;
        }
    }
    grown_after(h, end, back.len(), id, opts, first)
}

/// `first`, the window ending at `h[end]` that no length up to `end`
/// answered, grown over the frames after it: the windows from `h`'s first
/// frame of the lengths ([`lengths`], up to all of `h`) beyond `tried`
/// frames, inside marks first (see [`window_of`]); `first` where none
/// answers.
pub(super) fn grown_after(
    h: &[FrameObs],
    end: usize,
    tried: usize,
    id: usize,
    opts: &MeasureOptions,
    first: WindowResult,
) -> WindowResult {
    let k = opts.window.min(end + 1);
    let longest = opts.longest_window().max(k).min(h.len());
    let after: Vec<usize> = (lengths(k, longest).into_iter())
        .filter(|&n| n > tried.max(end + 1))
        .collect();
    for (part, marks) in tries(&after, 0, opts).map(|(n, m)| (&h[..n], m)) {
        if let Some(w) = answered(part, id, opts, marks, &first) {
            return w;
        }
    }
    first
}

/// The tries of the window lengths `lens` (but the first `skip` of them)
/// with the inside marks, then of all of them with the near-limb marks
/// too (not for the paper's method, which keeps the paper's marks as it
/// keeps its window).
fn tries<'a>(
    lens: &'a [usize],
    skip: usize,
    opts: &MeasureOptions,
) -> impl Iterator<Item = (usize, Marks)> + 'a {
    let near_limb = !matches!(opts.method, Method::Paper | Method::Layout);
    let inside = lens.iter().skip(skip).map(|&n| (n, Marks::Inside));
    let near = (lens.iter())
        .filter(move |_| near_limb)
        .map(|&n| (n, Marks::NearLimb));
    inside.chain(near)
}

/// The window of exactly the observations `h` from the blobs `marks`
/// takes, when it answers (with the paper's estimate of `first` beside
/// it); `None` where it does not, or no whole blob near the limb is seen.
fn answered(
    h: &[FrameObs],
    id: usize,
    opts: &MeasureOptions,
    marks: Marks,
    first: &WindowResult,
) -> Option<WindowResult> {
    if marks == Marks::NearLimb && !near_limb_seen(h) {
        return None;
    }
    // (A try that answers is given whole: only its errors' outline share
    // is skipped, and only where it cannot answer anyway.)
    let w = fixed_window(h, id, opts, marks, true);
    answers(&w, opts).then(|| keep_paper(w, first))
}

/// The window lengths tried, in order: `k`, then `k − 1` more frames at
/// a time (each step shares one frame with the last), up to `longest`.
pub(super) fn lengths(k: usize, longest: usize) -> Vec<usize> {
    let mut n = vec![k];
    while n[n.len() - 1] < longest {
        n.push((n[n.len() - 1] + k.max(2) - 1).min(longest));
    }
    n
}

/// Whether a blob of the observations `h` is whole and near the limb.
fn near_limb_seen(h: &[FrameObs]) -> bool {
    h.iter().any(|f| {
        f.blobs
            .iter()
            .any(|(_, b)| b.usable_near_limb() && !b.usable())
    })
}

/// `w` with the paper's estimate beside it from `first`: the paper's window
/// is the one the `window`-frame try already made, on its own marks.
fn keep_paper(mut w: WindowResult, first: &WindowResult) -> WindowResult {
    for ((m, r), (_, kept)) in w.also.iter_mut().zip(&first.also) {
        if *m == Method::Paper {
            *r = kept.clone();
        }
    }
    w
}

/// Whether a window answered within the tolerance, or failed in a way more
/// frames cannot mend (the sphere lost, links ambiguous).
pub(super) fn answers(w: &WindowResult, opts: &MeasureOptions) -> bool {
    match &w.outcome {
        Ok(_) => {
            let span_s = f64::from(w.frame_end - w.frame_start) / opts.fps;
            !opts.tolerance.is_some_and(|t| w.beyond(&t, span_s))
        }
        Err(f) => !matches!(
            f,
            Failure::DegenerateFit { .. }
                | Failure::StickerAtLimb { .. }
                | Failure::NoMarkers { .. }
                | Failure::TooFewFrames { .. }
        ),
    }
}

/// The centre's velocity over the observations `h`, px/s: the
/// least-squares slope of the detected centres against their times.
fn velocity(h: &[FrameObs]) -> Option<DVec2> {
    let seen: Vec<(f64, DVec2)> = (h.iter())
        .filter_map(|o| o.circle.ok().map(|c| (o.time_s, c.center)))
        .collect();
    let n = seen.len() as f64;
    let t_mean = seen.iter().map(|(t, _)| t).sum::<f64>() / n;
    let c_mean = seen.iter().map(|(_, c)| *c).sum::<DVec2>() / n;
    let tt: f64 = seen.iter().map(|(t, _)| (t - t_mean).powi(2)).sum();
    let tc: DVec2 = seen.iter().map(|(t, c)| (*c - c_mean) * (t - t_mean)).sum();
    (seen.len() >= 2 && tt > 0.0).then(|| tc / tt)
}

/// The window of exactly the observations `h` (oldest first) of sphere
/// `id`: ω by `opts.method` and by each of `opts.also`, from the blobs
/// `marks` takes; with `probe`, the main answer may skip what only a window
/// that answers needs (see [`estimate::estimate`]). An answer's frames,
/// centre, radius and velocity are those of the frames from its first
/// sighting used to its last.
fn fixed_window(
    h: &[FrameObs],
    id: usize,
    opts: &MeasureOptions,
    marks: Marks,
    probe: bool,
) -> WindowResult {
    let outcome = estimate::estimate(h, opts, opts.method, marks, probe);
    let also = (opts.also.iter())
        .map(|&m| (m, estimate::estimate(h, opts, m, marks, false)))
        .collect();
    let used = outcome.as_ref().map_or(h, |e| sighted(h, e.span_s));
    let k = used.len();
    let circles: Vec<Circle> = used.iter().filter_map(|o| o.circle.ok()).collect();
    let center = (!circles.is_empty())
        .then(|| circles.iter().map(|c| c.center).sum::<DVec2>() / circles.len() as f64);
    let radius = (!circles.is_empty())
        .then(|| circles.iter().map(|c| c.radius).sum::<f64>() / circles.len() as f64);
    WindowResult {
        sphere: Some(id),
        frame_start: used[0].index,
        frame_end: used[k - 1].index,
        time_s: 0.5 * (used[0].time_s + used[k - 1].time_s),
        reach: (h[0].index, h[h.len() - 1].index),
        center,
        radius,
        velocity: velocity(used),
        outcome,
        also,
        lens: None,
        uncertain: false,
    }
}

/// The observations of `h` from the first to the last sighting an answer
/// used (`span_s`, their times); all of `h` where none falls within.
fn sighted(h: &[FrameObs], span_s: (f64, f64)) -> &[FrameObs] {
    let first = h.iter().position(|o| o.time_s >= span_s.0);
    let last = h.iter().rposition(|o| o.time_s <= span_s.1);
    match (first, last) {
        (Some(a), Some(b)) if a <= b => &h[a..=b],
        _ => h,
    }
}

//! Recurrence (our addition): the lag after which a spinning ball's image
//! repeats, one full turn, and the |ω| it implies.
//!
//! Takes each frame's appearance of one sphere (the luminance sampled on a
//! grid fixed to its outline, the static shading removed) and gives, for
//! every frame that a turn later is still in view, the sub-frame lag at
//! which the appearance matches again. Nothing of the lift, the radius, the
//! lens or the marks enters: `2π / period` is a check on the windows that
//! shares none of their assumptions (only that the axis keeps its direction
//! in the camera frame over the turn, as a free or motor-driven spin does).
//!
//! Steps: (1) the mean appearance over the frames is subtracted (the
//! shading does not turn with the ball) and each is scaled to unit
//! variance; (2) the mean squared difference between frames `t` and `t + L`,
//! averaged over `t`, gives a curve over the lag `L` whose first deep
//! minimum (below 0.8 of the curve's median level) is the turn; (3) each
//! frame's own whole lag near it (its smallest difference); (4) the part
//! of a frame step left over: the marks of frame `t` matched to their
//! nearest in frame `t + L` give the small rotation between the two, and
//! its angle over the next step's angle (by the marks' track ids) is the
//! fraction of a step to take off. The lift enters only that ratio of two
//! small angles, both read through the same lift.

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DMat3, DQuat, DVec3};

use super::estimators::kabsch;
use super::image::Luma;
use super::sphere::Circle;
use crate::stats::middle;

/// Grid points across the sampled square (a disc of 0.7 of the radius, so
/// the limb's shading and blur stay out).
const GRID: usize = 21;
/// Share of the radius sampled.
const REACH: f64 = 0.7;

/// One frame's appearance of one sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    /// Frame number.
    pub index: u32,
    /// Frame time, s.
    pub time_s: f64,
    /// Luminance on the grid (inside the sampled disc, row by row).
    pub values: Vec<f32>,
    /// The whole marks: (track id, direction from the sphere centre).
    pub marks: Vec<(usize, DVec3)>,
}

/// The luminance of `image` on the grid fixed to `circle`; `None` when
/// part of the sampled disc lies outside the image.
pub fn appearance<L: Luma>(image: &L, circle: &Circle) -> Option<Vec<f32>> {
    let mut out = Vec::with_capacity(GRID * GRID);
    let half = (GRID - 1) as f64 / 2.0;
    for j in 0..GRID {
        for i in 0..GRID {
            let (x, y) = ((i as f64 - half) / half, (j as f64 - half) / half);
            if x * x + y * y > 1.0 {
                continue;
            }
            let u = circle.center.x + x * REACH * circle.radius;
            let v = circle.center.y + y * REACH * circle.radius;
            out.push(image.bilinear(u, v)?);
        }
    }
    Some(out)
}

/// One turn: from a frame to the time its appearance came back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    /// The frame the turn starts at.
    pub frame: u32,
    /// Its time, s.
    pub time_s: f64,
    /// The turn's duration, s.
    pub period_s: f64,
    /// The mean |ω| over the turn, 2π / period, rad/s.
    pub omega_rad_s: f64,
}

/// Fewest frames per turn considered: a spin faster than a fifth of a turn
/// per frame repeats too coarsely to be timed (and aliases).
const MIN_LAG: usize = 5;

/// The turns of one sphere from its appearances (in frame order, frames
/// consecutive or with gaps; times increasing). Empty when the frames do
/// not cover a turn or the appearance never comes back.
pub fn turns(frames: &[Appearance]) -> Vec<Turn> {
    let n = frames.len();
    let Some(len) = frames.first().map(|f| f.values.len()) else {
        return Vec::new();
    };
    if n < 2 * MIN_LAG || len == 0 || frames.iter().any(|f| f.values.len() != len) {
        return Vec::new();
    }
    // (1) The static shading out, unit variance.
    let norm = standardised(frames);
    let dist = |a: usize, b: usize| -> f64 {
        let s: f32 = norm[a]
            .iter()
            .zip(&norm[b])
            .map(|(x, y)| (x - y) * (x - y))
            .sum();
        s as f64 / len as f64
    };
    // (2) The mean difference over lags (positions in the list; frames
    // with gaps are timed by their own times below).
    let max_lag = n - 1;
    let curve: Vec<f64> = (0..=max_lag)
        .map(|l| {
            let m = n - l;
            (0..m).map(|t| dist(t, t + l)).sum::<f64>() / m.max(1) as f64
        })
        .collect();
    let level = middle(&mut curve[1..].to_vec()).unwrap_or(0.0);
    let turn_lag = (MIN_LAG..max_lag)
        .find(|&l| curve[l] < 0.8 * level && curve[l] <= curve[l - 1] && curve[l] <= curve[l + 1]);
    let Some(lag) = turn_lag else {
        return Vec::new();
    };
    // (3) Each frame's own whole lag, (4) the step's fraction left over.
    let mut out = Vec::new();
    for t in 0..n {
        let best = (lag.saturating_sub(2)..=lag + 2)
            .filter(|l| *l >= MIN_LAG && t + l + 1 < n)
            .min_by(|a, b| dist(t, t + a).total_cmp(&dist(t, t + b)));
        let Some(l) = best else { continue };
        if dist(t, t + l) > 0.8 * level {
            continue;
        }
        if let Some(turn) = timed(&frames[t], &frames[t + l], &frames[t + l + 1]) {
            out.push(turn);
        }
    }
    out
}

/// Each frame's appearance with the sequence's mean (its static shading)
/// taken out, then scaled to zero mean and unit variance.
fn standardised(frames: &[Appearance]) -> Vec<Vec<f32>> {
    let n = frames.len();
    let len = frames.first().map_or(0, |f| f.values.len());
    let mut mean = vec![0f64; len];
    for f in frames {
        for (m, v) in mean.iter_mut().zip(&f.values) {
            *m += *v as f64 / n as f64;
        }
    }
    frames
        .iter()
        .map(|f| {
            let d: Vec<f64> = f
                .values
                .iter()
                .zip(&mean)
                .map(|(v, m)| *v as f64 - m)
                .collect();
            let mu = d.iter().sum::<f64>() / len as f64;
            let sd = (d.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / len as f64).sqrt();
            d.iter().map(|x| ((x - mu) / sd.max(1e-9)) as f32).collect()
        })
        .collect()
}

/// The turn from frame `a` to `b` (a whole number of frames later, where
/// the appearance came back) timed to a fraction of a step: `b`'s
/// overshoot past `a` (by nearest marks) against the step from `b` to `c`
/// (by tracks). `None` when either rotation cannot be found or the
/// overshoot exceeds a step.
fn timed(a: &Appearance, b: &Appearance, c: &Appearance) -> Option<Turn> {
    let step = rotation_by_tracks(&b.marks, &c.marks)?;
    let rest = rotation_by_nearest(&a.marks, &b.marks)?;
    let (axis, angle) = DQuat::from_mat3(&step).to_axis_angle();
    if !(angle > 1e-6) {
        return None;
    }
    let (raxis, rangle) = DQuat::from_mat3(&rest).to_axis_angle();
    // The turn overshot by `rest` (signed about the spin's axis).
    let over = rangle * raxis.dot(axis).signum() / angle;
    if over.abs() > 1.0 {
        return None;
    }
    let end = b.time_s - over * (c.time_s - b.time_s);
    let period = end - a.time_s;
    (period > 0.0).then(|| Turn {
        frame: a.index,
        time_s: a.time_s,
        period_s: period,
        omega_rad_s: std::f64::consts::TAU / period,
    })
}

/// The rotation from marks `a` to marks `b` by their shared track ids
/// (2 or more).
fn rotation_by_tracks(a: &[(usize, DVec3)], b: &[(usize, DVec3)]) -> Option<DMat3> {
    let pairs: Vec<(DVec3, DVec3)> = a
        .iter()
        .filter_map(|(i, d)| Some((*d, b.iter().find(|(j, _)| j == i)?.1)))
        .collect();
    (pairs.len() >= 2)
        .then(|| kabsch(&pairs).map(|(m, _)| m))
        .flatten()
}

/// Largest angle between a mark and its nearest a turn later (a quarter of
/// the closest spacing of marks big enough to be seen, 15°: the turn's
/// leftover is under half a step).
const NEAREST_RAD: f64 = 0.26;

/// The rotation from marks `a` to marks `b`, each mark of `a` matched to
/// its nearest in `b` within [`NEAREST_RAD`] (2 or more pairs, each mark
/// of `b` used once).
fn rotation_by_nearest(a: &[(usize, DVec3)], b: &[(usize, DVec3)]) -> Option<DMat3> {
    let mut pairs = Vec::new();
    for (_, d) in a {
        let near = b
            .iter()
            .map(|(_, e)| (crate::geom::angle_between(*d, *e), *e))
            .min_by(|x, y| x.0.total_cmp(&y.0));
        if let Some((ang, e)) = near
            && ang < NEAREST_RAD
            && !pairs.iter().any(|(_, f): &(DVec3, DVec3)| *f == e)
        {
            pairs.push((*d, e));
        }
    }
    (pairs.len() >= 2)
        .then(|| kabsch(&pairs).map(|(m, _)| m))
        .flatten()
}

/// How the windows agree with the turns: each turn's |ω| against the mean
/// |ω| of the windows whose middle falls within it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Turns compared (each with at least one window inside).
    pub turns: usize,
    /// Median of (windows' mean |ω|) / (turn's |ω|) − 1.
    pub median: f64,
    /// The largest |ratio − 1|, signed.
    pub worst: f64,
    /// Standard deviation of ratio − 1 over the turns.
    pub spread: f64,
    /// Independent turns among them: the time they span over the mean
    /// period, plus one (each frame starts a turn, so they overlap).
    pub independent: f64,
    /// The turns' |ω|, first and last, rad/s.
    pub first_rad_s: f64,
    /// The last turn's |ω|, rad/s.
    pub last_rad_s: f64,
}

impl Agreement {
    /// The standard error of [`Agreement::median`]: the turns' spread over
    /// the root of the independent turns, × 1.2533 (a median's efficiency
    /// against a mean's under normal scatter); NaN with fewer than two
    /// independent turns (one turn has no spread to judge it by).
    pub fn median_se(&self) -> f64 {
        if self.turns < 2 || self.independent < 2.0 {
            return f64::NAN;
        }
        1.2533 * self.spread / self.independent.sqrt()
    }
}

/// Compares turns with windows given as (middle time s, |ω| rad/s).
pub fn agreement(turns: &[Turn], windows: &[(f64, f64)]) -> Option<Agreement> {
    let mut ratios = Vec::new();
    for t in turns {
        let inside: Vec<f64> = windows
            .iter()
            .filter(|(m, _)| *m >= t.time_s && *m <= t.time_s + t.period_s)
            .map(|(_, w)| *w)
            .collect();
        if inside.is_empty() {
            continue;
        }
        let mean = inside.iter().sum::<f64>() / inside.len() as f64;
        ratios.push(mean / t.omega_rad_s - 1.0);
    }
    if ratios.is_empty() {
        return None;
    }
    let worst = ratios
        .iter()
        .copied()
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap_or(0.0);
    let median = crate::stats::median(&ratios)?;
    let n = ratios.len() as f64;
    let mean = ratios.iter().sum::<f64>() / n;
    let spread = (ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    let period = turns.iter().map(|t| t.period_s).sum::<f64>() / turns.len() as f64;
    let span = turns.last().map_or(0.0, |l| l.time_s) - turns.first().map_or(0.0, |f| f.time_s);
    Some(Agreement {
        turns: ratios.len(),
        median,
        worst,
        spread,
        independent: span / period + 1.0,
        first_rad_s: turns.first().map_or(f64::NAN, |t| t.omega_rad_s),
        last_rad_s: turns.last().map_or(f64::NAN, |t| t.omega_rad_s),
    })
}

#[cfg(test)]
mod tests {
    use super::Agreement;

    /// The median's standard error is the turns' spread over the root of
    /// the independent turns (× 1.2533); one turn cannot say.
    #[test]
    fn the_agreement_median_has_an_error_from_the_turns_scatter() {
        let a = Agreement {
            turns: 40,
            median: 0.001,
            worst: 0.02,
            spread: 0.01,
            independent: 4.0,
            first_rad_s: 50.0,
            last_rad_s: 49.0,
        };
        assert!((a.median_se() - 1.2533 * 0.01 / 2.0).abs() < 1e-12);
        let one = Agreement {
            turns: 1,
            independent: 1.0,
            ..a
        };
        assert!(one.median_se().is_nan());
    }
}

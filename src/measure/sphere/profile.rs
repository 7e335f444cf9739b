//! One ray's radial profile across the limb: where the limb is on it.
//!
//! A profile is quarter-pixel samples of the luminance from inside the
//! sphere outward; the background is its outer end.

use super::Pass;

/// Whether a precise ray's step may be a terminator rather than the limb:
/// either the level 0.5-1.5 px inside it is within the background's own
/// variation (`leave`: no step at the limb, what the ray found is a later
/// rise), or it is soft: that level is less than 0.8 of the level 2.25-3.25
/// px in (a blurred step gives 1, a terminator's linear onset about 0.4).
/// Where the shaded side of a bead meets the background's level before its
/// limb (ambient × albedo as bright as the floor), the limb there is
/// invisible and such rays read the terminator, up to a few pixels inside.
pub(super) fn may_be_terminator(prof: &[f32], i: usize, leave: f32) -> bool {
    let n = prof.len();
    if i < 13 || n < 6 {
        return false;
    }
    let bg = outer_level(prof);
    let near = mean4(prof, i - 6) - bg;
    let far = mean4(prof, i - 13) - bg;
    near.abs() <= leave || (far.abs() > leave && near.abs() < 0.8 * far.abs())
}

/// The background's level on a ray's profile: the mean of its outer 1.5 px
/// (6 quarter-pixel samples).
pub(super) fn outer_level(prof: &[f32]) -> f32 {
    prof[prof.len() - 6..].iter().sum::<f32>() / 6.0
}

/// The mean of the 4 samples (1 px) from sample `j` outward.
pub(super) fn mean4(prof: &[f32], j: usize) -> f32 {
    (prof[j] + prof[j + 1] + prof[j + 2] + prof[j + 3]) / 4.0
}

/// Steepness of a ray's profile across 1 px (4 quarter-pixel samples) at
/// sample `i`.
pub(super) fn steepness(prof: &[f32], i: usize) -> f32 {
    (prof[i + 2] - prof[i - 2]).abs()
}

/// Where the limb may be on a ray's profile (see [`step_index`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Steps {
    /// The steepest step near where the profile leaves the background.
    pub steepest: usize,
    /// The steepest there that goes the way the profile left it.
    pub toward: usize,
    /// The side the profile left to: +1 brighter than the background, −1
    /// darker.
    pub side: f32,
}

/// The samples of a ray's profile (quarter-pixel samples from inside the
/// sphere outward) where the limb may be, or `None` when it has none.
pub(super) fn step_index(prof: &[f32], pass: Pass, leave: f32) -> Option<Steps> {
    let n = prof.len();
    let step_at = |i: usize| steepness(prof, i);
    let bg = outer_level(prof);
    if pass != Pass::Wide {
        // The limb is the outermost place where the profile leaves the
        // background level: shading (a terminator, a highlight) can make
        // a steeper step further inside, never outside. The background
        // level is the mean of the ray's outer 1.5 px; leaving it means
        // the 1 px running mean differs from it by more than 4 σ of the
        // image noise. Then the steepest step within ±1.5 px of there, and
        // the steepest that goes the way the profile left: a bead darker
        // than the floor at its limb (the unlit ring of a frontally lit
        // ball, ambient × albedo below the floor) brightens within a pixel
        // inside, and that steeper rise is not the limb; but a dark mark
        // just inside a faint limb looks the same on one ray, and there
        // the steeper step is the mark's inner edge, a clear outlier,
        // where its outer edge would be a subtle one. The outline decides
        // (see `limb_pass`).
        let level = |i: usize| (prof[i - 1] + prof[i] + prof[i + 1] + prof[i + 2]) * 0.25;
        let cross = (1..n - 6).rev().find(|&i| (level(i) - bg).abs() > leave)?;
        let side = (level(cross) - bg).signum();
        let (lo, hi) = (cross.saturating_sub(6).max(3), (cross + 6).min(n - 4));
        if lo > hi {
            return None;
        }
        let best = |f: &dyn Fn(usize) -> f32| {
            (lo..=hi)
                .max_by(|&x, &y| f(x).total_cmp(&f(y)))
                .unwrap_or(lo)
        };
        Some(Steps {
            steepest: best(&step_at),
            toward: best(&|i| side * (prof[i - 2] - prof[i + 2])),
            side,
        })
    } else {
        // A wide band reaches into the background, whose texture (a
        // grainy wall) leaves its level by more than the noise: take
        // the outermost local maximum of the step that is at least half
        // the ray's steepest (a sticker edge inside, steeper than a dim
        // limb, becomes an outlier for the trimming below).
        if n < 8 {
            return None;
        }
        let dmax = (3..n - 3).map(step_at).fold(0.0f32, f32::max);
        let floor = (0.5 * dmax).max(leave);
        let i = (4..n - 4).rev().find(|&i| {
            let d = step_at(i);
            d >= floor && d >= step_at(i - 1) && d >= step_at(i + 1)
        })?;
        Some(Steps {
            steepest: i,
            toward: i,
            side: (prof[i - 2] - prof[i + 2]).signum(),
        })
    }
}

/// The limb's sub-sample position on a ray's profile about the step at
/// sample `i`, in samples: where the profile crosses half-way between the
/// background and the surface's level at the step (below). This is less
/// pulled inward than the steepest point by the Lambert brightening just
/// inside a lit limb. Coarse passes take the parabolic peak of the step
/// (robust to a poor guess). `ring`: the side the profile left the
/// background to (see [`Steps`]), for a reading that allows the surface to
/// turn back within 1.5 px of its limb; `None` takes the side of the
/// surface 1.1 px inside the step. Also the surface's level the crossing
/// was taken against (NaN for coarse passes).
pub(super) fn crossing(
    prof: &[f32],
    i: usize,
    ring: Option<f32>,
    leave: f32,
    precise: bool,
) -> Option<(f64, f32)> {
    let n = prof.len();
    let d = steepness(prof, i);
    let bg = outer_level(prof);
    if !precise {
        let dm = (prof[i + 1] - prof[i - 3]).abs() as f64;
        let dp = (prof[i + 3] - prof[i - 1]).abs() as f64;
        let denom = dm - 2.0 * d as f64 + dp;
        let off = if denom.abs() > 1e-9 {
            (0.5 * (dm - dp) / denom).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        return Some((i as f64 + off, f32::NAN));
    }
    if i < 6 {
        return None;
    }
    let near = mean4(prof, i - 6);
    // The surface's level at the step itself: shading falls
    // steeply toward the limb (Lambert's cos on the side away from
    // the light), so the level 1.1 px in overstates it and the
    // half-way crossing would land inside the limb. Extrapolate
    // linearly from 1.9 and 2.9 px in (clear of the limb pixel's
    // own blur: a perfect step stays within 0.02 px), kept only while it stays on
    // the surface's side of the background with at least a quarter
    // of the step left (past that the inner samples are a sticker
    // edge, not shading). Measured: the radius of a half-lit ball
    // was 0.3-0.5 px small, its centre 0.5 px toward the lit side
    // (a lit, grainy close-up's axis moved from 0.19° to 0.35°).
    //
    // Where the surface turns back toward (or over) the background's level
    // by more than its noise (`leave`) within 1.5 px inside the step (the
    // unlit ring of a frontally lit bead on a brighter floor, 1-2 px wide
    // once blurred), its level at the limb is the ring's extreme, and the
    // crossing is looked for outward from there: the shading inside is the
    // lit interior, not a fall toward the limb to extrapolate.
    let side = ring.unwrap_or(if near > bg { 1.0 } else { -1.0 });
    // (The ring's extreme, when the surface turns back there.)
    let turned = ring.and_then(|side| {
        let k = (i - 6..=i)
            .max_by(|&a, &b| (side * prof[a]).total_cmp(&(side * prof[b])))
            .unwrap_or(i);
        (side * (near - bg) <= 0.0 || side * (prof[k] - prof[i - 6]) > leave).then_some(k)
    });
    let (inside, from) = if let Some(k) = turned {
        (prof[k], k)
    } else if i >= 13 {
        let nq = mean4(prof, i - 9);
        let far = mean4(prof, i - 13);
        let e = nq + (nq - far) * 1.875;
        let kept = (e - bg) * (near - bg) > 0.0 && (e - bg).abs() > 0.25 * (near - bg).abs();
        (if kept { e } else { near }, i - 4)
    } else {
        (near, i - 4)
    };
    let level = 0.5 * (inside + bg);
    // First sample past the crossing, walking outward from inside the step.
    let j = (from..(i + 5).min(n)).find(|&j| side * (prof[j] - level) <= 0.0)?;
    if j == 0 {
        return None;
    }
    let (a, b) = (prof[j - 1] - level, prof[j] - level);
    let t = if (a - b).abs() > 1e-6 {
        (a / (a - b)) as f64
    } else {
        0.5
    };
    Some(((j - 1) as f64 + t.clamp(0.0, 1.0), inside))
}

/// The width of a ray's limb step, samples: how far apart the profile
/// crosses 90 % and 10 % of the way from the background's level `bg` to
/// the surface's `inside`, walking inward and outward from sample `at`
/// (the limb's crossing). A step blurred by a Gaussian of σ is 2.56 σ
/// wide; a sharp one, spread only by the pixel and its anti-aliasing,
/// about a pixel. `None` where either level is not reached on the profile.
pub(super) fn width(prof: &[f32], at: f64, inside: f32, bg: f32) -> Option<f64> {
    let side = if inside > bg { 1.0 } else { -1.0 };
    let (hi, lo) = (bg + 0.9 * (inside - bg), bg + 0.1 * (inside - bg));
    let j0 = (at.floor() as usize).min(prof.len().checked_sub(2)?);
    // (Between samples j and j + 1, where the profile passes `level`.)
    let cut = |j: usize, level: f32| {
        let (a, b) = (prof[j] - level, prof[j + 1] - level);
        j as f64
            + if (a - b).abs() > 1e-6 {
                f64::from(a / (a - b)).clamp(0.0, 1.0)
            } else {
                0.5
            }
    };
    let inner = (0..=j0).rev().find(|&j| side * (prof[j] - hi) >= 0.0)?;
    let outer = (j0..prof.len() - 1).find(|&j| side * (prof[j + 1] - lo) <= 0.0)?;
    Some(cut(outer, lo) - cut(inner, hi))
}

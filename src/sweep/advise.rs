//! Sticker advice for a rig: which sticker count and size to glue on.
//!
//! Takes a rig (sphere diameter, image scale, frame rate, fastest spin,
//! noise, the range of axis angles expected), runs a focused sweep of sticker
//! count × sticker diameter over speeds up to the fastest spin and axes over
//! the range, measured by frame-to-frame tracking (`auto`) and against the
//! ball's known layout (`layout`), and gives a table of success rate and
//! error per setup plus a recommendation: the tracking setup with the fewest
//! stickers, then the smallest, that reaches the success and error targets;
//! else the layout setup that does (the rig needs a known layout). The
//! recommended setup is then measured again on fresh trials, which say
//! what to expect of it: the first setup to pass on one draw of trials is
//! favoured by that draw.

use rayon::prelude::*;

use super::aggregate::{Rates, trial_ok};
use super::grid::{SweepConfig, SweepMethod};
use super::run::{Outcome, run_cell};
use crate::stats::wilson;

/// The rig a user describes.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// Sphere diameter, mm.
    pub diameter_mm: f64,
    /// Image scale, pixels per mm.
    pub px_per_mm: f64,
    /// Frame rate, frames per second.
    pub fps: f64,
    /// Fastest expected spin, rpm.
    pub max_rpm: f64,
    /// Read noise σ, 8-bit DN.
    pub noise_dn: f64,
    /// Range of axis angles from the optical axis, degrees.
    pub polar_deg: (f64, f64),
    /// Trials per cell.
    pub trials: u32,
    /// What the rig's frames look like: the ranges its trials are drawn
    /// from (the sweep's defaults, narrowed by what the user states).
    pub look: super::look::LookRanges,
}

/// One setup's expected performance.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// How it is measured: `auto` (frame-to-frame tracking) or `layout`
    /// (each frame oriented against the ball's known layout).
    pub method: super::grid::SweepMethod,
    /// Stickers per sphere.
    pub count: u32,
    /// Sticker diameter, mm.
    pub diameter_mm: f64,
    /// Fraction of trials that succeed (most windows give ω).
    pub success: f64,
    /// 95 % Wilson interval of `success`.
    pub success_interval: (f64, f64),
    /// Fraction of trials answered within 2 % and 2°.
    pub correct: f64,
    /// Fraction answered `ok` but wrong (off by more than 10 % or 10°, or
    /// the truth outside most windows' 99 % intervals).
    pub confidently_wrong: f64,
    /// Coverage of the answered trials' nominal 95 % intervals, the worse
    /// of |ω|'s and the axis's (`None`: nothing answered with intervals).
    pub coverage: Option<f64>,
    /// Median axis error of the successful trials, degrees.
    pub median_axis_deg: Option<f64>,
    /// Median |ω| relative error of the successful trials.
    pub median_error: Option<f64>,
    /// 90th percentile of the same.
    pub p90_error: Option<f64>,
}

/// The table and the recommendation.
#[derive(Debug, Clone, PartialEq)]
pub struct Advice {
    /// Every setup tried.
    pub setups: Vec<Setup>,
    /// The recommended setup (index into `setups`), or why none qualifies:
    /// a tracking (`auto`) setup when one qualifies, else a layout one (the
    /// rig needs a known layout).
    pub recommendation: Result<usize, String>,
    /// The recommended setup measured again on fresh trials (another
    /// seed, [`CONFIRM_TRIALS`] × the trials): what to expect of it.
    pub confirmed: Option<Setup>,
    /// Speeds tried, degrees per frame.
    pub speeds_deg_per_frame: Vec<f64>,
}

/// Sticker counts tried.
pub(crate) const COUNTS: [u32; 6] = [4, 8, 12, 20, 30, 45];
/// Sticker diameters tried, as fractions of the sphere diameter.
pub(crate) const SIZES: [f64; 4] = [0.06, 0.1, 0.15, 0.22];

/// Checks a rig's numbers.
///
/// # Errors
/// A message naming the bad value.
pub fn check(rig: &Rig) -> Result<(), String> {
    let pos = |n: &str, x: f64| {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(format!("{n} must be > 0, got {x}"))
        }
    };
    pos("--sphere-diameter-mm", rig.diameter_mm)?;
    pos("--px-per-mm", rig.px_per_mm)?;
    pos("--fps", rig.fps)?;
    pos("--max-rpm", rig.max_rpm)?;
    if !(rig.noise_dn.is_finite() && rig.noise_dn >= 0.0) {
        return Err(format!("--noise must be >= 0, got {}", rig.noise_dn));
    }
    let r = rig.diameter_mm * rig.px_per_mm / 2.0;
    if !(8.0..=400.0).contains(&r) {
        return Err(format!(
            "the sphere's image radius is {r:.1} px; spinbench advises for 8-400 px"
        ));
    }
    let (a, b) = rig.polar_deg;
    if !(0.0..=90.0).contains(&a) || !(0.0..=90.0).contains(&b) || a > b {
        return Err(format!("--axis {a}:{b}: expected 0 <= MIN <= MAX <= 90"));
    }
    Ok(())
}

pub use crate::tables::MAX_CONFIDENTLY_WRONG;

/// The focused sweep for a rig.
pub fn config(rig: &Rig) -> SweepConfig {
    let top = rig.max_rpm * 360.0 / 60.0 / rig.fps;
    let (a, b) = rig.polar_deg;
    let polar = if (b - a).abs() < 1e-9 {
        vec![a]
    } else {
        vec![a, 0.5 * (a + b), b]
    };
    SweepConfig {
        seed: 11,
        trials: rig.trials,
        fps: rig.fps,
        polar_deg: polar,
        azimuth_deg: vec![30.0],
        deg_per_frame: vec![0.25 * top, 0.5 * top, top],
        sticker_count: COUNTS.to_vec(),
        sticker_size: SIZES.to_vec(),
        noise_dn: vec![rig.noise_dn],
        learn_frames: super::grid::default_learn_frames(),
        take_frames: None,
        learn_deg_per_frame: super::grid::default_learn_speed(),
        radius_px: vec![rig.diameter_mm * rig.px_per_mm / 2.0],
        window: vec![5],
        // Frame-to-frame tracking, and each frame against the ball's known
        // layout with the rig's top speed stated as 1.25 x the truth.
        methods: vec!["auto".into(), "layout".into()],
        layout_top_speed: 1.25,
        // (Stickers glued with care: spread, never touching.)
        sticker_layout: "spread".into(),
        // The trials look like the user's rig: the default ranges of
        // marks, light, background and motion, narrowed by what they said.
        look: rig.look.clone(),
        correct: super::grid::Tolerance::default(),
    }
}

/// The answered trials' mean coverage, the worse of |ω|'s and the axis's.
fn coverage(ok: &[&&Outcome]) -> Option<f64> {
    let covered: Vec<_> = ok.iter().filter_map(|o| o.covered).collect();
    super::run::Coverage::mean(&covered).map(|c| c.omega.min(c.axis))
}

/// The share of trials a recommended setup must answer (`spinbench
/// advise`'s target).
pub const MIN_SUCCESS: f64 = 0.95;
/// The median |ω| error a recommended setup must stay within.
pub const MAX_ERROR: f64 = 0.01;

/// How many times the focused sweep's trials the recommended setup is
/// measured again with (see [`Advice::confirmed`]).
pub const CONFIRM_TRIALS: u32 = 2;

/// The least coverage of a recommended setup's nominal 95 % intervals:
/// 90 %, the lower end of honest (an interval that holds the truth less
/// often claims more than the frames know).
pub const MIN_COVERAGE: f64 = 0.90;

/// Runs the focused sweep and recommends the smallest setup reaching
/// `min_success` (e.g. 0.95) and `max_error` (e.g. 0.01) that is
/// confidently wrong in at most [`MAX_CONFIDENTLY_WRONG`] of its trials
/// and whose error bars cover ([`MIN_COVERAGE`]).
pub fn advise(rig: &Rig, min_success: f64, max_error: f64) -> Advice {
    let cfg = config(rig);
    let cells = cfg.cells();
    let outcomes: Vec<_> = cells.par_iter().map(|c| run_cell(&cfg, c)).collect();
    let mut setups = Vec::new();
    for method in cfg.methods() {
        for &count in &COUNTS {
            for &size in &SIZES {
                let mine: Vec<&Outcome> = cells
                    .iter()
                    .zip(&outcomes)
                    .filter(|(c, _)| c.sticker_count == count && c.sticker_size == size)
                    .flat_map(|(_, o)| o.iter())
                    .filter(|o| o.method == method)
                    .collect();
                setups.push(setup_of(method, count, size * rig.diameter_mm, &mine));
            }
        }
    }
    let good = |s: &Setup| {
        s.success >= min_success
            && s.median_error.is_some_and(|e| e <= max_error)
            && s.confidently_wrong <= MAX_CONFIDENTLY_WRONG
            && s.coverage.is_some_and(|c| c >= MIN_COVERAGE)
    };
    // (Tracking setups come first: a rig that tracks needs no layout.)
    let recommendation = match setups.iter().position(good) {
        Some(i) => Ok(i),
        None => {
            let best = setups
                .iter()
                .max_by(|a, b| a.success.total_cmp(&b.success))
                .map(|s| {
                    format!(
                        "the best setup ({} stickers of {:.2} mm) succeeds in {:.0} % of trials",
                        s.count,
                        s.diameter_mm,
                        100.0 * s.success
                    )
                })
                .unwrap_or_default();
            Err(format!(
                "no setup reaches {:.0} % success and {:.1} % error with at most 2 % confidently wrong and error bars that cover: {best}; try a higher frame rate (speeds tried up to {:.1} deg/frame) or a larger image of the sphere",
                100.0 * min_success,
                100.0 * max_error,
                cfg.deg_per_frame.last().copied().unwrap_or(0.0)
            ))
        }
    };
    let confirmed = (recommendation.as_ref().ok()).and_then(|&i| confirm(&cfg, rig, &setups[i]));
    Advice {
        setups,
        recommendation,
        confirmed,
        speeds_deg_per_frame: cfg.deg_per_frame,
    }
}

/// The rates of one setup over its trials' outcomes `mine`.
fn setup_of(method: SweepMethod, count: u32, diameter_mm: f64, mine: &[&Outcome]) -> Setup {
    let ok: Vec<_> = mine.iter().filter(|o| trial_ok(o)).collect();
    let errs: Vec<f64> = ok
        .iter()
        .filter_map(|o| o.speed_error.map(f64::abs))
        .collect();
    let axes: Vec<f64> = ok.iter().filter_map(|o| o.axis_error_deg).collect();
    let r = Rates::of(mine, &super::grid::Tolerance::default());
    Setup {
        method,
        count,
        diameter_mm,
        success: r.fraction(r.answered),
        success_interval: wilson(r.answered, r.n),
        correct: r.fraction(r.correct),
        confidently_wrong: r.fraction(r.wrong),
        coverage: coverage(&ok),
        median_axis_deg: super::compare::quantile(&axes, 0.5),
        median_error: super::compare::quantile(&errs, 0.5),
        p90_error: super::compare::quantile(&errs, 0.9),
    }
}

/// Setup `s` of the focused sweep `cfg` measured again on fresh trials:
/// the next seed, [`CONFIRM_TRIALS`] × the trials (`None` if its size is
/// not one the sweep tries).
fn confirm(cfg: &SweepConfig, rig: &Rig, s: &Setup) -> Option<Setup> {
    let size = *SIZES
        .iter()
        .find(|&&x| (x * rig.diameter_mm - s.diameter_mm).abs() < 1e-9)?;
    let again = SweepConfig {
        seed: cfg.seed + 1,
        trials: CONFIRM_TRIALS * cfg.trials,
        sticker_count: vec![s.count],
        sticker_size: vec![size],
        methods: vec![s.method.name().into()],
        ..cfg.clone()
    };
    let outcomes: Vec<_> = (again.cells().par_iter())
        .map(|c| run_cell(&again, c))
        .collect();
    let mine: Vec<&Outcome> = (outcomes.iter().flatten())
        .filter(|o| o.method == s.method)
        .collect();
    Some(setup_of(s.method, s.count, s.diameter_mm, &mine))
}

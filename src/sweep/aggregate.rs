//! Per-cell, per-method metrics from trial outcomes, and the CSV forms.

use super::compare::quantile;
use super::run::{Coverage, Outcome};
use crate::tables::{CellRow, round6};

/// Failure names counted in `cells.csv`, in column order.
pub(crate) const FAILURES: [&str; 11] = [
    "sphere_not_found",
    "too_few_sticker_pixels",
    "sticker_at_limb",
    "track_ambiguous",
    "too_few_frames",
    "degenerate_fit",
    "axis_in_image_plane",
    "no_markers",
    "layout_unmatched",
    super::trial_scene::SCENE_INVALID,
    super::compare::UNCERTAIN,
];

/// A trial succeeds when most of its windows gave ω.
pub fn trial_ok(o: &Outcome) -> bool {
    o.windows > 0 && 2 * o.ok >= o.windows
}

use crate::stats::wilson;

/// Whether a trial answered (see [`trial_ok`]) within `tol`.
pub fn trial_correct(o: &Outcome, tol: &super::grid::Tolerance) -> bool {
    trial_ok(o)
        && matches!((o.speed_error, o.axis_error_deg),
            (Some(s), Some(a)) if s.abs() <= tol.omega_rel && a <= tol.axis_deg)
}

/// Whether a trial answered `ok` and is wrong: off by more than 10 % or
/// 10°, or with the truth outside the 99 % intervals of most of its ok
/// windows. The answer an experimentalist fears most, a confident wrong
/// one.
pub fn trial_confidently_wrong(o: &Outcome) -> bool {
    trial_ok(o)
        && (o.speed_error.is_some_and(|s| s.abs() > 0.10)
            || o.axis_error_deg.is_some_and(|a| a > 10.0)
            || o.covered.is_some_and(|c| c.missed99 > 0.5))
}

/// How a set of trials went: answered, correct within a tolerance, and
/// confidently wrong, out of `n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rates {
    /// Trials.
    pub n: usize,
    /// Trials answered ([`trial_ok`]).
    pub answered: usize,
    /// Trials answered within the tolerance ([`trial_correct`]).
    pub correct: usize,
    /// Trials answered far off ([`trial_confidently_wrong`]).
    pub wrong: usize,
}

impl Rates {
    /// The rates of `outcomes` against `tol`.
    pub fn of(outcomes: &[&Outcome], tol: &super::grid::Tolerance) -> Rates {
        let count = |f: &dyn Fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
        Rates {
            n: outcomes.len(),
            answered: count(&trial_ok),
            correct: count(&|o| trial_correct(o, tol)),
            wrong: count(&trial_confidently_wrong),
        }
    }

    /// `k` of these trials as a fraction (0 for none).
    pub fn fraction(&self, k: usize) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            k as f64 / self.n as f64
        }
    }
}

/// The `cells.csv` row of one method's outcomes in `cell`: answered,
/// correct within `tol` and confidently wrong, each with its 95 % Wilson
/// interval, then the error statistics and failure counts.
pub(crate) fn cell_metrics(
    cell: &super::grid::Cell,
    fps: f64,
    method: super::grid::SweepMethod,
    outcomes: &[&Outcome],
    tol: &super::grid::Tolerance,
) -> CellRow {
    let r6 = |x: Option<f64>| x.map(round6);
    let n = outcomes.len();
    let ok: Vec<&&Outcome> = outcomes.iter().filter(|o| trial_ok(o)).collect();
    let signed: Vec<f64> = ok.iter().filter_map(|o| o.speed_error).collect();
    let abs: Vec<f64> = signed.iter().map(|x| x.abs()).collect();
    let axis: Vec<f64> = ok.iter().filter_map(|o| o.axis_error_deg).collect();
    let used: Vec<f64> = ok.iter().filter_map(|o| o.stickers_used).collect();
    let covered: Vec<Coverage> = ok.iter().filter_map(|o| o.covered).collect();
    let bias = (!signed.is_empty()).then(|| signed.iter().sum::<f64>() / signed.len() as f64);
    let random = bias.and_then(|b| {
        (signed.len() > 1).then(|| {
            (signed.iter().map(|x| (x - b).powi(2)).sum::<f64>() / (signed.len() - 1) as f64).sqrt()
        })
    });
    let mut row = CellRow::of_cell(cell, fps, method.name());
    let mut dominant = (0, "");
    for name in FAILURES {
        let c = outcomes
            .iter()
            .filter(|o| !trial_ok(o) && o.failure == Some(name))
            .count();
        row.set_failure_count(name, c);
        if c > dominant.0 {
            dominant = (c, name);
        }
    }
    let rates = Rates::of(outcomes, tol);
    let interval = |k: usize| {
        let (lo, hi) = wilson(k, n);
        (round6(rates.fraction(k)), round6(lo), round6(hi))
    };
    (row.answered_rate, row.answered_lo, row.answered_hi) = interval(rates.answered);
    (row.correct_rate, row.correct_lo, row.correct_hi) = interval(rates.correct);
    (row.wrong_rate, row.wrong_lo, row.wrong_hi) = interval(rates.wrong);
    row.trials = n;
    row.omega_err_median = r6(quantile(&abs, 0.5));
    row.omega_err_p90 = r6(quantile(&abs, 0.9));
    row.omega_bias = r6(bias);
    row.omega_random = r6(random);
    row.axis_err_median_deg = r6(quantile(&axis, 0.5));
    row.axis_err_p90_deg = r6(quantile(&axis, 0.9));
    row.stickers_used =
        r6((!used.is_empty()).then(|| used.iter().sum::<f64>() / used.len() as f64));
    let covered = Coverage::mean(&covered);
    row.omega_covered = r6(covered.map(|c| c.omega));
    row.axis_covered = r6(covered.map(|c| c.axis));
    row.dominant_failure = dominant.1.to_string();
    row
}

#[cfg(test)]
mod tests {
    use crate::stats::wilson;
    use crate::sweep::grid::Tolerance;
    use crate::sweep::look::Look;
    use crate::sweep::run::Outcome;

    use super::{trial_confidently_wrong, trial_correct};

    #[test]
    fn wilson_intervals_match_their_closed_form() {
        // 0 of 20: upper end z²/(n + z²); 10 of 20: 0.2993-0.7007.
        let (lo, hi) = wilson(0, 20);
        assert!(lo == 0.0 && (hi - 0.16113).abs() < 1e-4, "{hi}");
        let (lo, hi) = wilson(10, 20);
        assert!(
            (lo - 0.29929).abs() < 1e-4 && (hi - 0.70071).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(20, 20);
        assert!((lo - 0.83887).abs() < 1e-4 && hi == 1.0, "{lo}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn answers_are_correct_or_confidently_wrong_by_their_errors() {
        let o = |ok: usize, speed: f64, axis: f64| Outcome {
            cell: 0,
            trial: 0,
            seed: 0,
            method: super::super::grid::SweepMethod::Method(crate::measure::Method::Auto),
            windows: 2,
            ok,
            speed_error: (ok > 0).then_some(speed),
            axis_error_deg: (ok > 0).then_some(axis),
            stickers_used: None,
            radius_error_px: None,
            covered: None,
            spread: None,
            failure: None,
            look: Look::fixed(),
        };
        let tol = Tolerance::default();
        assert!(trial_correct(&o(2, -0.019, 1.9), &tol));
        assert!(!trial_correct(&o(2, 0.021, 0.5), &tol));
        assert!(!trial_correct(&o(0, 0.0, 0.0), &tol));
        assert!(trial_confidently_wrong(&o(1, 0.0, 10.5)));
        assert!(trial_confidently_wrong(&o(2, -0.11, 0.1)));
        assert!(!trial_confidently_wrong(&o(2, 0.05, 5.0)));
        assert!(!trial_confidently_wrong(&o(0, 0.5, 50.0)));
    }
}

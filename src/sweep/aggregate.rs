//! Per-cell, per-method metrics from trial outcomes, and the CSV forms.

use super::compare::quantile;
use super::run::Outcome;
use crate::measure::Method;

/// Failure names counted in `cells.csv`, in column order.
pub const FAILURES: [&str; 8] = [
    "sphere_not_found",
    "too_few_sticker_pixels",
    "sticker_at_limb",
    "track_ambiguous",
    "too_few_frames",
    "degenerate_fit",
    "axis_in_image_plane",
    "no_markers",
];

/// Header of `trials.csv` after the cell columns.
pub const TRIAL_COLUMNS: &str =
    "trial,seed,method,windows,ok,speed_error,axis_error_deg,stickers_used,failure";

/// `trials.csv` columns of one outcome (after the cell's).
pub fn trial_csv(o: &Outcome) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
    format!(
        "{},{},{},{},{},{},{},{},{}",
        o.trial,
        o.seed,
        o.method.name(),
        o.windows,
        o.ok,
        f(o.speed_error),
        f(o.axis_error_deg),
        f(o.stickers_used),
        o.failure.unwrap_or("")
    )
}

/// Header of `cells.csv` after the cell columns.
pub fn cell_metric_columns() -> String {
    let mut s = String::from(
        "method,trials,success_rate,speed_err_median,speed_err_p90,speed_bias,speed_random,axis_err_median_deg,axis_err_p90_deg,stickers_used,dominant_failure",
    );
    for f in FAILURES {
        s.push_str(&format!(",n_{f}"));
    }
    s
}

/// A trial succeeds when most of its windows gave ω.
pub fn trial_ok(o: &Outcome) -> bool {
    o.windows > 0 && 2 * o.ok >= o.windows
}

/// `cells.csv` metric columns for one method's outcomes in one cell.
pub fn cell_metrics(method: Method, outcomes: &[&Outcome]) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
    let n = outcomes.len();
    let ok: Vec<&&Outcome> = outcomes.iter().filter(|o| trial_ok(o)).collect();
    let signed: Vec<f64> = ok.iter().filter_map(|o| o.speed_error).collect();
    let abs: Vec<f64> = signed.iter().map(|x| x.abs()).collect();
    let axis: Vec<f64> = ok.iter().filter_map(|o| o.axis_error_deg).collect();
    let used: Vec<f64> = ok.iter().filter_map(|o| o.stickers_used).collect();
    let bias = (!signed.is_empty()).then(|| signed.iter().sum::<f64>() / signed.len() as f64);
    let random = bias.and_then(|b| {
        (signed.len() > 1).then(|| {
            (signed.iter().map(|x| (x - b).powi(2)).sum::<f64>() / (signed.len() - 1) as f64).sqrt()
        })
    });
    let counts: Vec<usize> = FAILURES
        .iter()
        .map(|name| {
            outcomes
                .iter()
                .filter(|o| !trial_ok(o) && o.failure == Some(name))
                .count()
        })
        .collect();
    let dominant = counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .max_by_key(|(_, c)| **c)
        .map(|(i, _)| FAILURES[i])
        .unwrap_or("");
    let mut s = format!(
        "{},{},{:.4},{},{},{},{},{},{},{},{}",
        method.name(),
        n,
        if n == 0 {
            0.0
        } else {
            ok.len() as f64 / n as f64
        },
        f(quantile(&abs, 0.5)),
        f(quantile(&abs, 0.9)),
        f(bias),
        f(random),
        f(quantile(&axis, 0.5)),
        f(quantile(&axis, 0.9)),
        f((!used.is_empty()).then(|| used.iter().sum::<f64>() / used.len() as f64)),
        dominant
    );
    for c in counts {
        s.push_str(&format!(",{c}"));
    }
    s
}

//! The sweep's report: one self-contained HTML page (inline SVG and one
//! inline script, readable offline) drawn from the `cells.csv` rows.
//!
//! From the top: a written summary computed from the numbers
//! ([`summary`]: which method to use where, the region where it meets the
//! tolerance, where answers are confidently wrong, which stickers to glue
//! on); an interactive map ([`slicer`]) of any method and metric sliced by
//! every swept dimension; the pooled heatmaps per sticker count, method
//! and metric, which are also written as PNGs with their title, slice and
//! colour key ([`svg`]); and the config that produced it.

pub mod folder;
pub mod honesty;
pub mod slicer;
pub mod summary;
pub mod svg;

use std::fmt::Write;

use crate::stats::median;
use crate::tables::CellRow;

pub use folder::{ReportError, write};
pub use svg::png;

/// One pooled heatmap of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Sticker count it shows.
    pub count: u32,
    /// Method it shows.
    pub method: String,
    /// `answered`, `correct`, `wrong`, `error` or `failure`.
    pub metric: &'static str,
    /// A standalone SVG document.
    pub svg: String,
}

impl Figure {
    /// A file name for the figure's PNG copy, e.g. `20_stickers_tls_error.png`.
    pub fn file_name(&self) -> String {
        format!(
            "{}_stickers_{}_{}.png",
            self.count, self.method, self.metric
        )
    }
}

fn uniq<T: PartialOrd + Copy>(rows: &[CellRow], f: impl Fn(&CellRow) -> T) -> Vec<T> {
    let mut v: Vec<T> = Vec::new();
    for r in rows {
        if !v.contains(&f(r)) {
            v.push(f(r));
        }
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    v
}

fn methods(rows: &[CellRow]) -> Vec<String> {
    let mut m: Vec<String> = Vec::new();
    for r in rows {
        if !m.contains(&r.method) {
            m.push(r.method.clone());
        }
    }
    m
}

/// The maps of one sticker count and method: axis angle × speed, every
/// other dimension pooled.
struct Panel<'a> {
    rows: &'a [CellRow],
    count: u32,
    method: &'a str,
    polars: &'a [f64],
    speeds: &'a [f64],
    rpm_per_deg: f64,
}

impl Panel<'_> {
    /// The rows of one map cell.
    fn cell(&self, polar: f64, speed: f64) -> Vec<&CellRow> {
        self.rows
            .iter()
            .filter(|r| {
                r.key.sticker_count == self.count
                    && r.method == self.method
                    && r.key.polar_deg == polar
                    && r.key.deg_per_frame == speed
            })
            .collect()
    }

    fn hover(p: &summary::Pool) -> String {
        format!(
            "{} trials: {} answered, {} correct, {} confidently wrong",
            p.trials, p.answered, p.correct, p.wrong
        )
    }

    /// A standalone figure: `label` in the title, `key` under the map,
    /// `value` per map cell.
    fn figure(
        &self,
        metric: &'static str,
        label: &str,
        key: svg::Key,
        value: impl Fn(&[&CellRow]) -> Option<(String, String, String)>,
    ) -> Figure {
        let title = format!("{}, {} stickers: {label}", self.method, self.count);
        let slice = format!(
            "{} stickers; pooled over sticker size, radius, noise, window and looks",
            self.count
        );
        let svg = svg::Heatmap {
            title: &title,
            slice: &slice,
            polars: self.polars,
            speeds: self.speeds,
            rpm_per_deg: self.rpm_per_deg,
            key,
        }
        .svg(|p, s| {
            let rows = self.cell(p, s);
            if rows.is_empty() { None } else { value(&rows) }
        });
        Figure {
            count: self.count,
            method: self.method.to_string(),
            metric,
            svg,
        }
    }

    /// A share of the pooled trials (`high_good`: yellow is many).
    fn rate(
        &self,
        metric: &'static str,
        label: &str,
        get: fn(&summary::Pool) -> usize,
        high_good: bool,
    ) -> Figure {
        let key = if high_good {
            svg::Key::Ramp("0 %", "100 %", "share of trials")
        } else {
            svg::Key::Ramp("100 %", "0 %", "share of trials (yellow: none)")
        };
        self.figure(metric, label, key, |rows| {
            let pool = summary::Pool::of(rows.iter().copied());
            let x = pool.rate(get(&pool));
            Some((
                svg::ramp(if high_good { x } else { 1.0 - x }),
                format!("{:.0}%", 100.0 * x),
                Self::hover(&pool),
            ))
        })
    }

    /// The median of the cells' median |ω| errors, on a log scale.
    fn error(&self) -> Figure {
        let key = svg::Key::Ramp(
            "10 %",
            "0.1 %",
            "median |ω| error (cells' medians), log scale",
        );
        self.figure(
            "error",
            "median |ω| error of answered trials",
            key,
            |rows| {
                let e = median(
                    &rows
                        .iter()
                        .filter_map(|r| r.omega_err_median)
                        .collect::<Vec<_>>(),
                )?;
                // Log scale: 10 % → 0, 0.1 % → 1.
                let t = (-(e.max(1e-6)).log10() - 1.0) / 2.0;
                let label = if e >= 1.0 {
                    format!("{e:.0}×")
                } else {
                    format!("{:.1}%", 100.0 * e)
                };
                Some((
                    svg::ramp(t),
                    label,
                    Self::hover(&summary::Pool::of(rows.iter().copied())),
                ))
            },
        )
    }

    /// The commonest failure of the unanswered trials.
    fn failure(&self) -> Figure {
        self.figure("failure", "commonest failure", svg::Key::Failures, |rows| {
            let names = rows[0].failure_counts();
            let mut tally = vec![0usize; names.len()];
            for r in rows {
                for (k, (_, c)) in r.failure_counts().iter().enumerate() {
                    tally[k] += c;
                }
            }
            let (k, c) = tally
                .iter()
                .enumerate()
                .max_by_key(|(_, c)| **c)
                .map(|(k, c)| (k, *c))
                .unwrap_or((0, 0));
            let name = if c > 0 { names[k].0 } else { "" };
            let pool = summary::Pool::of(rows.iter().copied());
            Some((
                svg::failure_colour(name).to_string(),
                svg::initials(name),
                format!(
                    "{}; {c} unanswered trials failed as {}",
                    Self::hover(&pool),
                    if name.is_empty() { "-" } else { name }
                ),
            ))
        })
    }
}

/// The pooled heatmaps: per sticker count and method, the answered,
/// correct and confidently-wrong shares, the median |ω| error and the
/// commonest failure over axis angle × speed, every other dimension
/// pooled.
pub fn figures(rows: &[CellRow]) -> Vec<Figure> {
    let polars = uniq(rows, |r| r.key.polar_deg);
    let speeds = uniq(rows, |r| r.key.deg_per_frame);
    let rpm_per_deg = summary::summarise_rpm(rows);
    let mut out = Vec::new();
    for count in uniq(rows, |r| r.key.sticker_count) {
        for method in methods(rows) {
            let panel = Panel {
                rows,
                count,
                method: &method,
                polars: &polars,
                speeds: &speeds,
                rpm_per_deg,
            };
            out.push(panel.rate(
                "answered",
                "answered (most windows gave ω)",
                |p| p.answered,
                true,
            ));
            out.push(panel.rate(
                "correct",
                "correct (answered within the tolerance)",
                |p| p.correct,
                true,
            ));
            out.push(panel.rate(
                "wrong",
                "confidently wrong (ok, off by > 10 % or 10°, or outside 99 %)",
                |p| p.wrong,
                false,
            ));
            out.push(panel.error());
            out.push(panel.failure());
        }
    }
    out
}

/// The report page for a sweep's rows, its tolerance in words and its
/// config text, and the [`figures`] it shows (for their PNG copies).
pub fn page(rows: &[CellRow], tolerance: &str, config_toml: &str) -> (String, Vec<Figure>) {
    let sum = summary::summarise(rows);
    let mut out = String::from(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>spinbench sweep report</title>\
         <style>body{font-family:sans-serif;margin:2em;max-width:1400px}figure{display:inline-block;margin:0.5em;vertical-align:top}\
         pre{background:#f4f4f4;padding:1em}h2{margin-top:1.5em}table.map,table.use{border-collapse:collapse}\
         table.map td{width:64px;height:30px;text-align:center;border:1px solid #fff;font-size:12px}\
         table.map th,table.use th,table.use td{font-size:12px;padding:2px 6px}table.use td{border:1px solid #ccc}\
         .mapwrap{display:flex;gap:2em;align-items:flex-start}#legend ul{list-style:none;padding:0;font-size:12px}\
         .sw{display:inline-block;width:12px;height:12px;margin-right:6px}.bar{display:inline-block;width:8px;height:12px}\
         form label{margin-right:1em;display:inline-block;margin-bottom:0.4em}</style></head><body>",
    );
    let _ = write!(
        out,
        "<h1>spinbench sweep report</h1><p>spinbench {} · {} cell rows · methods: {}</p>",
        env!("CARGO_PKG_VERSION"),
        rows.len(),
        methods(rows).join(", ")
    );
    out.push_str(&sum.html(tolerance));
    out.push_str(&honesty::html(rows));
    out.push_str(&slicer::section(rows, sum.rpm_per_deg));
    let figs = figures(rows);
    out.push_str(
        "<details><summary><h2 style=\"display:inline\">All pooled heatmaps</h2> (also written as PNGs in <code>heatmaps/</code>)</summary>",
    );
    let mut last = None;
    for f in &figs {
        if last != Some(f.count) {
            let _ = write!(out, "<h3>{} stickers</h3>", f.count);
            last = Some(f.count);
        }
        let _ = write!(out, "<figure>{}</figure>", f.svg);
    }
    out.push_str("</details><h2>Config</h2><pre>");
    out.push_str(&svg::esc(config_toml));
    out.push_str("</pre></body></html>\n");
    (out, figs)
}

#[cfg(test)]
mod tests {
    use crate::tables::{CellKey, CellRow};

    use super::page;

    #[allow(clippy::too_many_arguments)]
    fn row(
        polar: f64,
        count: u32,
        method: &str,
        answered: f64,
        correct: f64,
        wrong: f64,
        err: Option<f64>,
        fail: &str,
    ) -> CellRow {
        let mut r = CellRow {
            key: CellKey {
                polar_deg: polar,
                azimuth_deg: 30.0,
                deg_per_frame: 6.0,
                omega_rpm: 1000.0,
                sticker_count: count,
                sticker_size: 0.1,
                noise_dn: 2.0,
                radius_px: 40.0,
                window: 5,
                ..CellKey::default()
            },
            method: method.into(),
            trials: 20,
            ..CellRow::default()
        };
        (r.answered_rate, r.correct_rate, r.wrong_rate) = (answered, correct, wrong);
        r.omega_err_median = err;
        r.set_failure_count(fail, ((1.0 - answered) * 20.0).round() as usize);
        r.dominant_failure = fail.into();
        r
    }

    #[test]
    fn report_has_summary_map_and_a_heatmap_per_method_count_and_metric() {
        let rows = vec![
            row(0.0, 4, "tls", 1.0, 0.9, 0.0, Some(0.01), ""),
            row(0.0, 4, "paper", 0.5, 0.1, 0.35, Some(0.2), "degenerate_fit"),
            row(60.0, 4, "tls", 0.0, 0.0, 0.0, None, "too_few_frames"),
            row(60.0, 4, "paper", 0.0, 0.0, 0.0, None, "axis_in_image_plane"),
        ];
        let (h, figs) = page(&rows, "2 % and 2°", "seed = 1");
        assert_eq!(figs.len(), 5 * 2);
        assert!(h.contains("paper, 4 stickers: confidently wrong") && h.contains("35%"));
        assert!(h.contains("tls, 4 stickers: correct") && h.contains("90%"));
        assert!(h.contains("tls, 4 stickers: commonest failure") && h.contains("too_few_frames"));
        // Axes in degrees per frame and rpm (6 deg/frame at 1000 fps).
        assert!(h.contains("1000 rpm"));
        assert!(h.contains("What to conclude") && h.contains("id=\"s-metric\""));
        assert!(h.contains("1.0%") && h.contains("seed = 1"));
        // Standalone figures carry their title, slice and key.
        let f = &figs[0].svg;
        assert!(f.contains("pooled over sticker size") && f.contains("share of trials"));
    }
}

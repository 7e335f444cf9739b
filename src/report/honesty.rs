//! Where the error bars are honest: for each method, the coverage of its
//! nominal 95 % intervals (the share of answered trials' windows whose
//! truth lies inside them) pooled by speed and by sticker count, each
//! group called honest (90–98 %), too narrow (below 90 %: the answers are
//! surer than they should be) or wide (above 98 %: safe, but the bars
//! could be tighter), on groups of at least [`MIN_ANSWERED`] answered
//! trials.

use std::fmt::Write;

use crate::tables::CellRow;

use super::svg::esc;

/// Fewest answered trials a group's coverage is judged on: at 50, a
/// coverage of 95 % has a Wilson interval of about 86–98 %.
pub const MIN_ANSWERED: usize = 50;

/// The coverage a group's intervals must reach to be called honest.
pub const HONEST: (f64, f64) = (0.90, 0.98);

/// One group's coverage.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The method.
    pub method: String,
    /// What the group holds, e.g. "12 °/frame" or "4 stickers".
    pub name: String,
    /// Answered trials with intervals.
    pub answered: usize,
    /// Coverage of |ω|'s interval.
    pub omega: f64,
    /// Coverage of the axis's cone.
    pub axis: f64,
}

impl Group {
    /// "honest", "too narrow" or "wide", by the worse of the two.
    pub fn verdict(&self) -> &'static str {
        let low = self.omega.min(self.axis);
        if low < HONEST.0 {
            "too narrow"
        } else if self.omega.max(self.axis) > HONEST.1 {
            "wide"
        } else {
            "honest"
        }
    }
}

/// Every method's groups by speed, then by sticker count (those with at
/// least [`MIN_ANSWERED`] answered trials with intervals).
pub fn groups(rows: &[CellRow]) -> Vec<Group> {
    let mut methods: Vec<&str> = rows.iter().map(|r| r.method.as_str()).collect();
    methods.sort_unstable();
    methods.dedup();
    let mut out = Vec::new();
    for m in methods {
        let mine: Vec<&CellRow> = rows.iter().filter(|r| r.method == m).collect();
        let mut speeds: Vec<f64> = mine.iter().map(|r| r.key.deg_per_frame).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let mut counts: Vec<u32> = mine.iter().map(|r| r.key.sticker_count).collect();
        counts.sort_unstable();
        counts.dedup();
        for s in speeds {
            out.extend(pooled(&mine, m, format!("{s} °/frame"), |r| {
                r.key.deg_per_frame == s
            }));
        }
        for c in counts {
            out.extend(pooled(&mine, m, format!("{c} stickers"), |r| {
                r.key.sticker_count == c
            }));
        }
    }
    out
}

/// The rows `pick` takes pooled, weighted by their answered trials.
fn pooled(
    rows: &[&CellRow],
    method: &str,
    name: String,
    pick: impl Fn(&CellRow) -> bool,
) -> Option<Group> {
    let (mut n, mut w, mut a) = (0.0, 0.0, 0.0);
    for r in rows.iter().filter(|r| pick(r)) {
        let (Some(cw), Some(ca)) = (r.omega_covered, r.axis_covered) else {
            continue;
        };
        let k = (r.answered_rate * r.trials as f64).round();
        n += k;
        w += k * cw;
        a += k * ca;
    }
    (n >= MIN_ANSWERED as f64).then(|| Group {
        method: method.to_string(),
        name,
        answered: n as usize,
        omega: w / n,
        axis: a / n,
    })
}

/// The paragraph: per method, the groups whose bars are not honest, or
/// that all are.
pub fn html(rows: &[CellRow]) -> String {
    let groups = groups(rows);
    let mut s = String::from(
        "<section id=\"error-bars\"><h2>Where the error bars are honest</h2><p>The share of answered trials' \
         windows whose truth lies inside their nominal 95 % intervals, |ω| / axis, pooled by speed and by \
         sticker count (groups of at least 50 answered trials); honest at 90–98 %, too narrow below.</p><ul>",
    );
    let mut methods: Vec<&str> = groups.iter().map(|g| g.method.as_str()).collect();
    methods.dedup();
    for m in methods {
        let mine: Vec<&Group> = groups.iter().filter(|g| g.method == m).collect();
        let (n, w, a) = mine.iter().fold((0.0, 0.0, 0.0), |t, g| {
            let k = g.answered as f64;
            (t.0 + k, t.1 + k * g.omega, t.2 + k * g.axis)
        });
        let off: Vec<String> = mine
            .iter()
            .filter(|g| g.verdict() != "honest")
            .map(|g| {
                format!(
                    "{} at {} ({:.0} / {:.0} %)",
                    g.verdict(),
                    esc(&g.name),
                    100.0 * g.omega,
                    100.0 * g.axis
                )
            })
            .collect();
        let _ = write!(
            s,
            "<li><b>{}</b>: {:.0} / {:.0} % overall; {}.</li>",
            esc(m),
            100.0 * w / n,
            100.0 * a / n,
            if off.is_empty() {
                "honest in every speed and sticker count".to_string()
            } else {
                off.join("; ")
            }
        );
    }
    s.push_str("</ul></section>");
    s
}

#[cfg(test)]
mod tests {
    use crate::tables::{CellKey, CellRow};

    use super::{groups, html};

    fn row(method: &str, speed: f64, count: u32, omega: f64, axis: f64) -> CellRow {
        CellRow {
            key: CellKey {
                deg_per_frame: speed,
                sticker_count: count,
                ..CellKey::default()
            },
            method: method.into(),
            trials: 40,
            answered_rate: 1.0,
            omega_covered: Some(omega),
            axis_covered: Some(axis),
            ..CellRow::default()
        }
    }

    #[test]
    fn groups_are_judged_by_their_pooled_coverage() {
        let rows = vec![
            row("auto", 6.0, 10, 0.95, 0.94),
            row("auto", 6.0, 20, 0.95, 0.96),
            row("auto", 24.0, 10, 0.80, 0.70),
            row("auto", 24.0, 20, 0.82, 0.72),
        ];
        let g = groups(&rows);
        let at = |name: &str| g.iter().find(|x| x.name == name).unwrap();
        assert_eq!(at("6 °/frame").verdict(), "honest");
        assert_eq!(at("24 °/frame").verdict(), "too narrow");
        assert!((at("24 °/frame").axis - 0.71).abs() < 1e-9);
        assert_eq!(at("10 stickers").answered, 80);
        let h = html(&rows);
        assert!(h.contains("too narrow at 24 °/frame (81 / 71 %)"), "{h}");
    }
}

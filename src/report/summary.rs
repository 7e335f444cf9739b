//! The report's written summary, computed from the `cells.csv` rows: how
//! each method does overall, which to use for each rig, the region of the
//! rigs a user can choose (speed through the frame rate, sticker count and
//! size, radius through the lens, noise through the light, window) where a
//! method meets the tolerance, where methods answer confidently wrong, and
//! which stickers to glue on for each swept radius.
//!
//! The axis direction and the looks are not a user's choice: every region
//! pools them.

use std::fmt::Write;

use crate::stats::wilson;
use crate::tables::CellRow;

use super::svg::esc;

/// The share of trials a region must answer correctly.
pub const TARGET: f64 = 0.95;

/// The largest confidently-wrong share a recommended region or setup may
/// have (the bound `advise` holds its recommendations to).
pub const MAX_WRONG: f64 = crate::tables::MAX_CONFIDENTLY_WRONG;

/// Fewest trials a "best region" is reported on (one swept rig pooled
/// over 5 axis angles at 20 trials).
pub const MIN_TRIALS: usize = 100;

/// Trials pooled over cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pool {
    /// Trials.
    pub trials: usize,
    /// Answered.
    pub answered: usize,
    /// Answered within the tolerance.
    pub correct: usize,
    /// Answered `ok` but wrong (see [`crate::tables::CellRow::wrong_rate`]).
    pub wrong: usize,
}

impl Pool {
    /// Adds one row's trials (counts recovered from its rates).
    pub fn add(&mut self, r: &CellRow) {
        let k = |rate: f64| (rate * r.trials as f64).round() as usize;
        self.trials += r.trials;
        self.answered += k(r.answered_rate);
        self.correct += k(r.correct_rate);
        self.wrong += k(r.wrong_rate);
    }

    /// The pool of `rows`.
    pub fn of<'a>(rows: impl IntoIterator<Item = &'a CellRow>) -> Pool {
        let mut p = Pool::default();
        for r in rows {
            p.add(r);
        }
        p
    }

    /// `k` as a share of the trials.
    pub fn rate(&self, k: usize) -> f64 {
        if self.trials == 0 {
            0.0
        } else {
            k as f64 / self.trials as f64
        }
    }

    /// "62 % (58-66 %)": a share with its 95 % Wilson interval.
    pub fn show(&self, k: usize) -> String {
        let (lo, hi) = wilson(k, self.trials);
        format!(
            "{:.0} % ({:.0}–{:.0} %)",
            100.0 * self.rate(k),
            100.0 * lo,
            100.0 * hi
        )
    }
}

/// A box of the choosable axes (inclusive ranges of swept values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Degrees per frame.
    pub speed: (f64, f64),
    /// Stickers per sphere.
    pub count: (u32, u32),
    /// Sticker diameter / sphere diameter.
    pub size: (f64, f64),
    /// Sphere radius, px.
    pub radius: (f64, f64),
    /// Read noise, 8-bit DN.
    pub noise: (f64, f64),
    /// Window, frames.
    pub window: (usize, usize),
}

impl Bounds {
    /// Whether `r` lies in the box.
    pub fn contains(&self, r: &CellRow) -> bool {
        let within = |x: f64, (lo, hi): (f64, f64)| x >= lo && x <= hi;
        within(r.key.deg_per_frame, self.speed)
            && r.key.sticker_count >= self.count.0
            && r.key.sticker_count <= self.count.1
            && within(r.key.sticker_size, self.size)
            && within(r.key.radius_px, self.radius)
            && within(r.key.noise_dn, self.noise)
            && r.key.window >= self.window.0
            && r.key.window <= self.window.1
    }

    /// In words, e.g. "6–12 °/frame, 10–20 stickers of 0.1 D, r 40 px,
    /// noise 2–6 DN, window 5".
    pub(crate) fn describe(&self, rpm_per_deg: f64) -> String {
        fn span<T: PartialEq + std::fmt::Display>((a, b): (T, T)) -> String {
            if a == b {
                format!("{a}")
            } else {
                format!("{a}–{b}")
            }
        }
        format!(
            "{} °/frame ({} rpm), {} stickers of {} × the diameter, radius {} px, noise {} DN, window {} frames",
            span(self.speed),
            span((
                (self.speed.0 * rpm_per_deg).round(),
                (self.speed.1 * rpm_per_deg).round()
            )),
            span(self.count),
            span(self.size),
            span(self.radius),
            span(self.noise),
            span(self.window)
        )
    }
}

/// A region and how one method did in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Method.
    pub method: String,
    /// The box.
    pub bounds: Bounds,
    /// Its trials.
    pub pool: Pool,
}

/// The summary's numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// rpm per degree per frame at the sweep's fps.
    pub rpm_per_deg: f64,
    /// Every method pooled over the whole sweep.
    pub totals: Vec<(String, Pool)>,
    /// The method regions are sought for (`auto` if swept).
    pub method: String,
    /// The largest region where `method` is correct in at least
    /// [`TARGET`] of trials and confidently wrong in at most
    /// [`MAX_WRONG`].
    pub region: Option<Region>,
    /// The region of at least [`MIN_TRIALS`] trials where `method` is
    /// most often correct (whatever its confidently-wrong share, which is
    /// stated beside it).
    pub best: Option<Region>,
    /// For each radius and speed, the method most often correct.
    pub use_where: Vec<(f64, f64, String, Pool)>,
    /// Sticker count and speed where a method is confidently wrong in at
    /// least 10 % of trials (worst first, at most 6).
    pub dangers: Vec<(String, u32, f64, Pool)>,
    /// For each radius, the one sticker count and size, and the region of
    /// speed, noise and window (at least [`MIN_TRIALS`] trials) where
    /// `method` is most often correct, wrong at most [`MAX_WRONG`].
    pub stickers: Vec<Region>,
    /// The regions `region`, `best` and `stickers` were chosen among.
    pub candidates: usize,
}

fn uniq<T: PartialOrd + Copy>(rows: &[CellRow], f: impl Fn(&CellRow) -> T) -> Vec<T> {
    let mut v: Vec<T> = Vec::new();
    for r in rows {
        let x = f(r);
        if !v.contains(&x) {
            v.push(x);
        }
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    v
}

fn spans<T: Copy>(v: &[T]) -> Vec<(T, T)> {
    let mut out = Vec::new();
    for i in 0..v.len() {
        for j in i..v.len() {
            out.push((v[i], v[j]));
        }
    }
    out
}

/// Every box of the choosable axes, with `method`'s pool in it.
fn regions(rows: &[CellRow], method: &str) -> Vec<Region> {
    let mine: Vec<&CellRow> = rows.iter().filter(|r| r.method == method).collect();
    let all: Vec<CellRow> = mine.iter().map(|r| (*r).clone()).collect();
    let (speeds, counts, sizes) = (
        spans(&uniq(&all, |r| r.key.deg_per_frame)),
        spans(&uniq(&all, |r| r.key.sticker_count)),
        spans(&uniq(&all, |r| r.key.sticker_size)),
    );
    let (radii, noises, windows) = (
        spans(&uniq(&all, |r| r.key.radius_px)),
        spans(&uniq(&all, |r| r.key.noise_dn)),
        spans(&uniq(&all, |r| r.key.window)),
    );
    let mut out = Vec::new();
    for &speed in &speeds {
        for &count in &counts {
            for &size in &sizes {
                for &radius in &radii {
                    for &noise in &noises {
                        for &window in &windows {
                            let bounds = Bounds {
                                speed,
                                count,
                                size,
                                radius,
                                noise,
                                window,
                            };
                            let pool =
                                Pool::of(mine.iter().copied().filter(|r| bounds.contains(r)));
                            out.push(Region {
                                method: method.to_string(),
                                bounds,
                                pool,
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// rpm per degree per frame of the rows (their fps × 60 / 360).
pub(crate) fn summarise_rpm(rows: &[CellRow]) -> f64 {
    rows.iter()
        .find(|r| r.key.deg_per_frame > 0.0)
        .map(|r| r.key.omega_rpm / r.key.deg_per_frame)
        .unwrap_or(0.0)
}

/// The summary of a sweep's rows.
pub fn summarise(rows: &[CellRow]) -> Summary {
    let methods = uniq_names(rows);
    let rpm_per_deg = summarise_rpm(rows);
    let totals: Vec<(String, Pool)> = methods
        .iter()
        .map(|m| (m.clone(), Pool::of(rows.iter().filter(|r| &r.method == m))))
        .collect();
    let method = if methods.iter().any(|m| m == "auto") {
        "auto".to_string()
    } else {
        totals
            .iter()
            .max_by(|a, b| a.1.rate(a.1.correct).total_cmp(&b.1.rate(b.1.correct)))
            .map(|(m, _)| m.clone())
            .unwrap_or_default()
    };
    let boxes = regions(rows, &method);
    let safe = |r: &&Region| r.pool.rate(r.pool.wrong) <= MAX_WRONG;
    let region = boxes
        .iter()
        .filter(safe)
        .filter(|r| r.pool.trials > 0 && r.pool.rate(r.pool.correct) >= TARGET)
        .max_by_key(|r| r.pool.trials)
        .cloned();
    let best = boxes
        .iter()
        .filter(|r| r.pool.trials >= MIN_TRIALS)
        .max_by(|a, b| {
            a.pool
                .rate(a.pool.correct)
                .total_cmp(&b.pool.rate(b.pool.correct))
                .then(a.pool.trials.cmp(&b.pool.trials))
        })
        .cloned();
    let use_where = use_where(rows, &methods);
    let dangers = dangers(rows, &methods);
    let stickers = stickers(rows, &boxes);
    Summary {
        rpm_per_deg,
        totals,
        method,
        region,
        best,
        use_where,
        dangers,
        stickers,
        candidates: boxes.len(),
    }
}

/// For each radius and speed, the method most often correct (wrong at
/// most [`MAX_WRONG`]).
fn use_where(rows: &[CellRow], methods: &[String]) -> Vec<(f64, f64, String, Pool)> {
    let mut use_where = Vec::new();
    for radius in uniq(rows, |r| r.key.radius_px) {
        for speed in uniq(rows, |r| r.key.deg_per_frame) {
            let best = methods
                .iter()
                .map(|m| {
                    let p = Pool::of(rows.iter().filter(|r| {
                        &r.method == m && r.key.radius_px == radius && r.key.deg_per_frame == speed
                    }));
                    (m.clone(), p)
                })
                .filter(|(_, p)| p.rate(p.wrong) <= MAX_WRONG)
                .max_by(|a, b| a.1.rate(a.1.correct).total_cmp(&b.1.rate(b.1.correct)));
            if let Some((m, p)) = best {
                use_where.push((radius, speed, m, p));
            }
        }
    }
    use_where
}

/// Sticker counts and speeds where a method is confidently wrong in 10 %
/// of trials or more, worst first (at most 6).
fn dangers(rows: &[CellRow], methods: &[String]) -> Vec<(String, u32, f64, Pool)> {
    let mut dangers = Vec::new();
    for m in methods {
        for count in uniq(rows, |r| r.key.sticker_count) {
            for speed in uniq(rows, |r| r.key.deg_per_frame) {
                let p = Pool::of(rows.iter().filter(|r| {
                    &r.method == m && r.key.sticker_count == count && r.key.deg_per_frame == speed
                }));
                if p.trials > 0 && p.rate(p.wrong) >= 0.10 {
                    dangers.push((m.clone(), count, speed, p));
                }
            }
        }
    }
    dangers.sort_by(|a, b| b.3.rate(b.3.wrong).total_cmp(&a.3.rate(a.3.wrong)));
    dangers.truncate(6);
    dangers
}

/// For each radius, the region of one sticker count and size where the
/// boxes' method is most often correct.
fn stickers(rows: &[CellRow], boxes: &[Region]) -> Vec<Region> {
    let safe = |r: &&Region| r.pool.rate(r.pool.wrong) <= MAX_WRONG;
    // For each radius, the one sticker count and size with the region
    // (over speed, noise and window) where it is most often correct.
    let mut stickers: Vec<Region> = Vec::new();
    for radius in uniq(rows, |r| r.key.radius_px) {
        let best = boxes
            .iter()
            .filter(safe)
            .filter(|b| {
                let x = &b.bounds;
                x.radius == (radius, radius)
                    && x.count.0 == x.count.1
                    && x.size.0 == x.size.1
                    && b.pool.trials >= MIN_TRIALS
            })
            .max_by(|a, b| {
                a.pool
                    .rate(a.pool.correct)
                    .total_cmp(&b.pool.rate(b.pool.correct))
                    .then(a.pool.trials.cmp(&b.pool.trials))
            });
        if let Some(b) = best {
            stickers.push(b.clone());
        }
    }
    stickers
}

fn uniq_names(rows: &[CellRow]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.method) {
            v.push(r.method.clone());
        }
    }
    v
}

impl Summary {
    /// The summary as HTML paragraphs and small tables.
    pub fn html(&self, tolerance: &str) -> String {
        let mut s = String::from("<section id=\"summary\"><h2>What to conclude</h2>");
        let _ = write!(
            s,
            "<p>Correct means answered within {}; confidently wrong means answered <code>ok</code> but off by more than 10 % or 10°, or with the truth outside most of its windows' 99 % intervals. \
             Shares carry 95 % Wilson intervals. Regions pool the axis direction and the randomised looks, which a user does not choose.</p><ul>",
            esc(tolerance)
        );
        s.push_str(&self.totals_html());
        s.push_str(&self.region_html());
        s.push_str(&self.stickers_html());
        if self.region.is_some() || self.best.is_some() || !self.stickers.is_empty() {
            let _ = write!(
                s,
                "<p id=\"chosen\">These regions are chosen among {} on the same trials they are reported on, which favours them: a fresh draw of trials (the config's <code>seed</code> changed) says what to expect of one.</p>",
                self.candidates
            );
        }
        s.push_str(&self.dangers_html());
        s.push_str(&self.use_html());
        s.push_str("</section>");
        s
    }

    /// How each method does overall (closes the list the page opened).
    fn totals_html(&self) -> String {
        let mut s = String::new();
        for (m, p) in &self.totals {
            let _ = write!(
                s,
                "<li><b>{}</b>: answers {} of {} trials, correct {}, confidently wrong {}.</li>",
                esc(m),
                p.show(p.answered),
                p.trials,
                p.show(p.correct),
                p.show(p.wrong)
            );
        }
        s.push_str("</ul>");
        s
    }

    /// The region where the method meets the tolerance, or its best one.
    fn region_html(&self) -> String {
        let mut s = String::new();
        let m = esc(&self.method);
        match &self.region {
            Some(r) => {
                let _ = write!(
                    s,
                    "<p id=\"region\"><b>Where {m} meets the tolerance:</b> {} — correct in {} of {} trials, confidently wrong in {}.</p>",
                    esc(&r.bounds.describe(self.rpm_per_deg)),
                    r.pool.show(r.pool.correct),
                    r.pool.trials,
                    r.pool.show(r.pool.wrong)
                );
            }
            None => {
                let _ = write!(
                    s,
                    "<p id=\"region\"><b>No swept region meets the tolerance:</b> {m} is correct in fewer than {:.0} % of trials everywhere it could be pooled.",
                    100.0 * TARGET
                );
                if let Some(b) = &self.best {
                    let _ = write!(
                        s,
                        " Its best region of at least {MIN_TRIALS} trials is {}: correct in {} of {} trials, confidently wrong in {}.",
                        esc(&b.bounds.describe(self.rpm_per_deg)),
                        b.pool.show(b.pool.correct),
                        b.pool.trials,
                        b.pool.show(b.pool.wrong)
                    );
                }
                s.push_str("</p>");
            }
        }
        s
    }

    /// The stickers to glue on, per radius.
    fn stickers_html(&self) -> String {
        let mut s = String::new();
        let m = esc(&self.method);
        if !self.stickers.is_empty() {
            let _ = write!(
                s,
                "<p><b>Stickers to glue on</b> ({m}; for each radius, the sticker count and size with the rigs where they work best):</p><ul>"
            );
            for r in &self.stickers {
                let p = &r.pool;
                let _ = write!(
                    s,
                    "<li>radius {} px: {} — correct {} of {} trials, confidently wrong {}.</li>",
                    r.bounds.radius.0,
                    esc(&r.bounds.describe(self.rpm_per_deg)),
                    p.show(p.correct),
                    p.trials,
                    p.show(p.wrong)
                );
            }
            s.push_str("</ul>");
        }
        s
    }

    /// Where answers are confidently wrong.
    fn dangers_html(&self) -> String {
        let mut s = String::new();
        if self.dangers.is_empty() {
            s.push_str("<p><b>Confidently wrong:</b> no method is confidently wrong in 10 % or more of the trials at any sticker count and speed.</p>");
        } else {
            s.push_str(
                "<p><b>Where answers are confidently wrong</b> (10 % of trials or more):</p><ul>",
            );
            for (m, c, v, p) in &self.dangers {
                let _ = write!(
                    s,
                    "<li>{} with {c} stickers at {v} °/frame ({:.0} rpm): {}.</li>",
                    esc(m),
                    v * self.rpm_per_deg,
                    p.show(p.wrong)
                );
            }
            s.push_str("</ul>");
        }
        s
    }

    /// Which method to use per radius and speed.
    fn use_html(&self) -> String {
        let mut s = String::new();
        if !self.use_where.is_empty() {
            let mut radii: Vec<f64> = self.use_where.iter().map(|x| x.0).collect();
            radii.dedup();
            let mut speeds: Vec<f64> = self.use_where.iter().map(|x| x.1).collect();
            speeds.sort_by(f64::total_cmp);
            speeds.dedup();
            s.push_str("<p><b>Which method to use</b> (most often correct, confidently wrong at most 2 %; pooled over the other axes):</p><table class=\"use\"><tr><th>radius</th>");
            for v in &speeds {
                let _ = write!(
                    s,
                    "<th>{v} °/frame<br><small>{:.0} rpm</small></th>",
                    v * self.rpm_per_deg
                );
            }
            s.push_str("</tr>");
            for r in &radii {
                let _ = write!(s, "<tr><th>{r} px</th>");
                for v in &speeds {
                    match self.use_where.iter().find(|x| x.0 == *r && x.1 == *v) {
                        // (No method correct in any trial there: none to use.)
                        Some((_, _, m, p)) if p.correct > 0 => {
                            let _ =
                                write!(s, "<td>{} {:.0} %</td>", esc(m), 100.0 * p.rate(p.correct));
                        }
                        _ => s.push_str("<td>none</td>"),
                    }
                }
                s.push_str("</tr>");
            }
            s.push_str("</table>");
        }
        s
    }
}

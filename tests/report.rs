//! The report: its written summary against the trials it summarises, and
//! the page in a real headless browser.

use std::path::{Path, PathBuf};
use std::process::Command;

use spinbench::report::summary::{MAX_WRONG, Pool, Summary, TARGET, summarise};
use spinbench::sweep::grid::SweepConfig;
use spinbench::sweep::{QUICK_SWEEP, Shard, run_sweep};
use spinbench::tables as table;

fn quick_sweep() -> (tempfile::TempDir, SweepConfig) {
    sweep(QUICK_SWEEP)
}

/// A small sweep of a rig the measurement handles (20 stickers on a
/// 40 px ball at 6-12 deg/frame): 120 trials per method, enough for the
/// summary to name a region.
const RIG_SWEEP: &str = "seed = 3\ntrials = 20\nfps = 1000\npolar_deg = [0, 30, 60]\nazimuth_deg = [30]\n\
    deg_per_frame = [6, 12]\nsticker_count = [20]\nsticker_size = [0.1]\nnoise_dn = [2]\nradius_px = [40]\n\
    window = [5]\nmethods = [\"tls\", \"auto\"]\n";

fn sweep(config: &str) -> (tempfile::TempDir, SweepConfig) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = SweepConfig::from_toml(config).unwrap();
    run_sweep(&cfg, dir.path(), Shard { index: 0, count: 1 }, |_, _| {}).unwrap();
    spinbench::report::write(dir.path()).unwrap();
    (dir, cfg)
}

/// Correct trials of `method` in the cells `inside` accepts, counted from
/// trials.csv itself (not from cells.csv's rates).
fn correct_in_trials(
    dir: &Path,
    method: &str,
    inside: impl Fn(&csv::StringRecord, &csv::StringRecord) -> bool,
    tol: (f64, f64),
) -> (usize, usize) {
    let mut r = csv::Reader::from_path(dir.join("trials.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (m, w, ok, s, a) = (
        col("method"),
        col("windows"),
        col("ok"),
        col("omega_err"),
        col("axis_err_deg"),
    );
    let (mut n, mut c) = (0, 0);
    for row in r.records() {
        let row = row.unwrap();
        if &row[m] != method || !inside(&h, &row) {
            continue;
        }
        n += 1;
        let (windows, okn): (usize, usize) = (row[w].parse().unwrap(), row[ok].parse().unwrap());
        let answered = windows > 0 && 2 * okn >= windows;
        let (se, ae) = (row[s].parse::<f64>().ok(), row[a].parse::<f64>().ok());
        if answered && se.is_some_and(|x| x.abs() <= tol.0) && ae.is_some_and(|x| x <= tol.1) {
            c += 1;
        }
    }
    (c, n)
}

#[test]
fn summary_numbers_are_the_sweeps_own() {
    let (dir, cfg) = sweep(RIG_SWEEP);
    let sum = summary_matches_its_trials(dir.path(), &cfg);
    // The page says how many regions its stated ones were chosen among
    // (on the trials it reports them on).
    let page = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(sum.candidates > 1, "{}", sum.candidates);
    let said = format!(
        "<p id=\"chosen\">These regions are chosen among {} on the same trials",
        sum.candidates
    );
    assert!(page.contains(&said), "{said}");
}

/// The target of the bench: the embedded default sweep (24 000 trials per
/// method, randomised looks) names a region of the rigs a user can choose
/// where `auto` is correct (2 % and 2°) in at least 95 % of its trials, and
/// the region's numbers are its trials' own. (About 50 s of the suite.)
#[test]
#[ignore = "slow (the default sweep, about a minute): runs in .ci/run; cargo test --release -- --ignored slow_"]
fn slow_the_default_sweep_names_a_region_where_auto_meets_the_tolerance() {
    let (dir, cfg) = sweep(spinbench::sweep::grid::DEFAULT_SWEEP);
    let sum = summary_matches_its_trials(dir.path(), &cfg);
    let region = sum
        .region
        .as_ref()
        .unwrap_or_else(|| panic!("no region: best {:?}", sum.best));
    assert_eq!(region.method, "auto");
    assert!(
        region.pool.rate(region.pool.correct) >= TARGET,
        "{region:?}"
    );
}

/// The summary of the sweep in `dir`, checked against cells.csv and
/// trials.csv.
fn summary_matches_its_trials(dir: &Path, cfg: &SweepConfig) -> Summary {
    let rows = table::read(&std::fs::read_to_string(dir.join("cells.csv")).unwrap()).unwrap();
    let sum = summarise(&rows);
    // Totals: every method's pool is the sum of its rows.
    for (m, p) in &sum.totals {
        let t: usize = rows
            .iter()
            .filter(|r| &r.method == m)
            .map(|r| r.trials)
            .sum();
        assert_eq!(p.trials, t, "{m}");
    }
    // The stated region (or, when no region meets the target, the best
    // one) against the trials themselves.
    let stated = sum
        .region
        .as_ref()
        .or(sum.best.as_ref())
        .expect("a region is stated");
    let b = stated.bounds;
    let num = |h: &csv::StringRecord, row: &csv::StringRecord, n: &str| -> f64 {
        row[h.iter().position(|x| x == n).unwrap()].parse().unwrap()
    };
    let (c, n) = correct_in_trials(
        dir,
        &stated.method,
        |h, row| {
            let within = |x: f64, (lo, hi): (f64, f64)| x >= lo && x <= hi;
            within(num(h, row, "deg_per_frame"), b.speed)
                && within(
                    num(h, row, "sticker_count"),
                    (b.count.0 as f64, b.count.1 as f64),
                )
                && within(num(h, row, "sticker_size"), b.size)
                && within(num(h, row, "radius_px"), b.radius)
                && within(num(h, row, "noise_dn"), b.noise)
                && within(
                    num(h, row, "window"),
                    (b.window.0 as f64, b.window.1 as f64),
                )
        },
        (cfg.correct.omega_rel, cfg.correct.axis_deg),
    );
    assert_eq!(
        (stated.pool.correct, stated.pool.trials),
        (c, n),
        "{stated:?}"
    );
    assert!(sum.region.is_none() || stated.pool.rate(stated.pool.wrong) <= MAX_WRONG);
    match &sum.region {
        Some(r) => assert!(r.pool.rate(r.pool.correct) >= TARGET),
        // No region: then no single rig (one value of every choosable
        // axis, the axis angles pooled, as regions pool them) meets it.
        None => {
            let mine: Vec<_> = rows.iter().filter(|r| r.method == sum.method).collect();
            for r in &mine {
                let p = Pool::of(mine.iter().copied().filter(|x| {
                    x.key.deg_per_frame == r.key.deg_per_frame
                        && x.key.sticker_count == r.key.sticker_count
                        && x.key.sticker_size == r.key.sticker_size
                        && x.key.radius_px == r.key.radius_px
                        && x.key.noise_dn == r.key.noise_dn
                        && x.key.window == r.key.window
                }));
                assert!(
                    p.rate(p.correct) < TARGET || p.rate(p.wrong) > MAX_WRONG,
                    "the rig of cell {} meets the target but no region was named",
                    r.key.cell
                );
            }
        }
    }
    // The page says the same numbers.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains(&format!("of {} trials", stated.pool.trials)));
    assert!(html.contains(&stated.pool.show(stated.pool.correct)));
    sum
}

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

fn headless(browser: &Path, profile: &Path, args: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .output()
        .expect("chromium runs")
}

/// The labels of the interactive map's cells in a dumped DOM.
fn map_cells(dom: &str) -> Vec<String> {
    let Some(start) = dom.find("<table class=\"map\">") else {
        return Vec::new();
    };
    let table = &dom[start
        ..dom[start..]
            .find("</table>")
            .map_or(dom.len(), |e| start + e)];
    table
        .split("<td ")
        .skip(1)
        .filter_map(|c| {
            let c = &c[c.find('>')? + 1..];
            Some(c[..c.find("</td>")?].to_string())
        })
        .collect()
}

#[test]
#[ignore = "needs Debian's chromium (apt install chromium): cargo test -- --ignored browser_"]
fn browser_report_renders_in_headless_chromium_and_its_selectors_change_the_map() {
    // (.ci/run installs chromium and runs this; asked for, it must run.)
    let browser = chromium().expect("chromium is not installed (apt install chromium)");
    let (dir, _) = quick_sweep();
    let page = dir.path().join("report.html");
    let profile = tempfile::tempdir().unwrap();
    let url = |hash: &str| format!("file://{}#{hash}", page.display());
    let dom = |hash: &str| {
        let out = headless(&browser, profile.path(), &["--dump-dom", &url(hash)]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let rows =
        table::read(&std::fs::read_to_string(dir.path().join("cells.csv")).unwrap()).unwrap();
    let speeds = {
        let mut v: Vec<f64> = rows.iter().map(|r| r.key.deg_per_frame).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    // The script ran: a map of axis angles × speeds, its first cell the
    // pooled share of the first axis angle and speed.
    let expect = |method: &str, metric: &str| {
        let p0 = rows
            .iter()
            .map(|r| r.key.polar_deg)
            .fold(f64::INFINITY, f64::min);
        let p = Pool::of(rows.iter().filter(|r| {
            r.method == method && r.key.polar_deg == p0 && r.key.deg_per_frame == speeds[0]
        }));
        let k = if metric == "wrong" {
            p.wrong
        } else {
            p.correct
        };
        format!("{}%", (100.0 * p.rate(k)).round())
    };
    let a = map_cells(&dom("method=paper&metric=wrong"));
    let b = map_cells(&dom("method=tls&metric=correct&count=20"));
    let polars = {
        let mut v: Vec<f64> = rows.iter().map(|r| r.key.polar_deg).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    assert_eq!(a.len(), polars * speeds.len(), "map cells: {a:?}");
    assert_eq!(a[0], expect("paper", "wrong"), "{a:?}");
    assert_ne!(a, b, "the selectors did not change the map");
    // A screenshot of the rendered page is a real, non-blank image.
    let shot = profile.path().join("shot.png");
    let out = headless(
        &browser,
        profile.path(),
        &[
            "--window-size=1300,1600",
            &format!("--screenshot={}", shot.display()),
            &url(""),
        ],
    );
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_luma8();
    assert_eq!((img.width(), img.height()), (1300, 1600));
    let dark = img.pixels().filter(|p| p.0[0] < 128).count();
    // Text, tables and the coloured map: well over 1 % of the page is ink.
    assert!(dark > img.len() / 100, "blank page? {dark} dark pixels");
}

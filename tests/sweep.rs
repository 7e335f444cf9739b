//! The bench: a quick sweep shows the physics it exists to reveal, and its
//! files do not depend on threads, shards or interruptions.

use std::collections::HashMap;

use rayon::prelude::*;
use spinbench::measure::Method;
use spinbench::sweep::aggregate::trial_ok;
use spinbench::sweep::grid::{SweepConfig, SweepMethod};
use spinbench::sweep::run::{Outcome, run_cell};
use spinbench::sweep::{QUICK_SWEEP, Shard, run_sweep};

/// (success rate, median |speed error|, median axis error °) per (cell, method).
type Metrics = HashMap<(usize, SweepMethod), (f64, f64, f64)>;

fn metrics() -> (SweepConfig, Metrics) {
    let cfg = SweepConfig::from_toml(QUICK_SWEEP).unwrap();
    let outcomes: Vec<Vec<Outcome>> = cfg.cells().par_iter().map(|c| run_cell(&cfg, c)).collect();
    let mut m = HashMap::new();
    for (cell, out) in cfg.cells().iter().zip(&outcomes) {
        for method in cfg.methods() {
            let mine: Vec<&Outcome> = out.iter().filter(|o| o.method == method).collect();
            let ok: Vec<&&Outcome> = mine.iter().filter(|o| trial_ok(o)).collect();
            let mut s: Vec<f64> = ok
                .iter()
                .filter_map(|o| o.speed_error.map(f64::abs))
                .collect();
            let mut a: Vec<f64> = ok.iter().filter_map(|o| o.axis_error_deg).collect();
            s.sort_by(f64::total_cmp);
            a.sort_by(f64::total_cmp);
            let med = |v: &[f64]| {
                if v.is_empty() {
                    f64::INFINITY
                } else {
                    v[v.len() / 2]
                }
            };
            m.insert(
                (cell.index, method),
                (ok.len() as f64 / mine.len() as f64, med(&s), med(&a)),
            );
        }
    }
    (cfg, m)
}

/// The cell index of (polar, deg/frame, sticker count) in the quick grid.
fn cell(cfg: &SweepConfig, polar: f64, speed: f64, count: u32) -> usize {
    cfg.cells()
        .iter()
        .find(|c| c.polar_deg == polar && c.deg_per_frame == speed && c.sticker_count == count)
        .map(|c| c.index)
        .unwrap()
}

#[test]
fn quick_sweep_shows_the_physics() {
    let (cfg, m) = metrics();
    let at = |p, s, n, meth| m[&(cell(&cfg, p, s, n), SweepMethod::Method(meth))];
    // The paper's plane form is poor and worst near the image plane;
    // tls/auto are not (measured on this quick sweep of 6 randomised
    // trials per cell: paper 23° at 0° and 24° at 88°, auto 0.6-1.0°; on
    // the default sweep's 20 trials per cell the paper's error grows
    // toward the image plane, see the README). Six trials cannot order
    // the paper's 0° and 88° cells, so only the gap to auto is asserted.
    let (paper0, paper88) = (
        at(0.0, 4.0, 20, Method::Paper).2,
        at(88.0, 4.0, 20, Method::Paper).2,
    );
    let auto88 = at(88.0, 4.0, 20, Method::Auto).2;
    assert!(
        paper0 > 10.0 && paper88 > 10.0 && paper88 > 5.0 * auto88,
        "paper axis error {paper0:.1} -> {paper88:.1} deg (auto {auto88:.1} at 88)"
    );
    for meth in [Method::Auto, Method::Rigid] {
        let a88 = at(88.0, 4.0, 20, meth).2;
        assert!(a88 < 3.0, "{meth:?} axis error {a88:.2} deg at 88 deg");
    }
    // Too slow a rotation drowns in noise: |omega| error grows as speed falls
    // (measured, auto: 4.9 % at 0.5 deg/frame vs 0.7 % at 4 for polar 0;
    // 5.6 % vs 1.1 % for polar 45).
    for polar in [0.0, 45.0] {
        let (slow, fine) = (
            at(polar, 0.5, 20, Method::Auto).1,
            at(polar, 4.0, 20, Method::Auto).1,
        );
        assert!(
            slow > 2.0 * fine,
            "polar {polar}: {slow:.4} at 0.5 vs {fine:.4} at 4 deg/frame"
        );
    }
    // Too fast a rotation aliases the tracking: at 50 deg/frame, with stickers
    // about 45 deg apart, auto refuses most trials (track_ambiguous; measured
    // 0-17 % success) where at 4 deg/frame it succeeds (100 %).
    for polar in [0.0, 45.0, 88.0] {
        let (fast, fine) = (
            at(polar, 50.0, 20, Method::Auto).0,
            at(polar, 4.0, 20, Method::Auto).0,
        );
        assert!(
            fast < 0.34 && fine >= 0.8,
            "polar {polar}: success {fast} at 50, {fine} at 4 deg/frame"
        );
    }
    // Too few stickers leave windows with nothing to track.
    for polar in [0.0, 45.0, 88.0] {
        let (few, many) = (
            at(polar, 4.0, 2, Method::Auto).0,
            at(polar, 4.0, 20, Method::Auto).0,
        );
        assert!(
            few <= 0.5 && many >= 0.8,
            "polar {polar}: success {few} with 2 stickers, {many} with 20"
        );
    }
}

#[test]
fn sweep_files_do_not_depend_on_threads_shards_or_interruption() {
    let mut cfg = SweepConfig::from_toml(QUICK_SWEEP).unwrap();
    cfg.trials = 2;
    let run = |threads: usize, shard: Shard| {
        let d = tempfile::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_sweep(&cfg, d.path(), shard, |_, _| {}))
            .unwrap();
        let cells = std::fs::read_to_string(d.path().join("cells.csv")).unwrap();
        (d, cells)
    };
    let whole = Shard { index: 0, count: 1 };
    let (_d1, one) = run(1, whole);
    let (d2, two) = run(2, whole);
    assert_eq!(one, two, "cells.csv differs between 1 and 2 threads");
    assert_eq!(
        one.lines().count(),
        1 + cfg.cells().len() * cfg.methods().len()
    );
    // Shards partition the cells.
    let (_a, s0) = run(2, Shard { index: 0, count: 2 });
    let (_b, s1) = run(2, Shard { index: 1, count: 2 });
    let mut rows: Vec<&str> = s0.lines().skip(1).chain(s1.lines().skip(1)).collect();
    rows.sort_by_key(|r| r.split(',').next().and_then(|c| c.parse::<usize>().ok()));
    let mut expect: Vec<&str> = one.lines().skip(1).collect();
    expect.sort_by_key(|r| r.split(',').next().and_then(|c| c.parse::<usize>().ok()));
    assert_eq!(rows, expect);
    // `merge` joins the shard folders into the unsharded files.
    let merged = tempfile::tempdir().unwrap();
    let m = spinbench::sweep::merge(
        &[_a.path().to_path_buf(), _b.path().to_path_buf()],
        merged.path(),
        false,
    )
    .unwrap();
    assert_eq!(
        (m.cells, m.config_cells),
        (cfg.cells().len(), cfg.cells().len())
    );
    assert!(m.missing.is_empty());
    // One shard of two is refused, nothing written, unless asked for.
    let half = tempfile::tempdir().unwrap();
    let e = spinbench::sweep::merge(&[_a.path().to_path_buf()], half.path(), false).unwrap_err();
    let first = Shard { index: 0, count: 2 };
    let held: Vec<usize> = cfg
        .cells()
        .iter()
        .filter(|c| first.holds(c.scene))
        .map(|c| c.index)
        .collect();
    let missing = (0..18).find(|i| !held.contains(i)).unwrap();
    // (The deal is by a hash: neither shard is empty or whole here.)
    assert!((4..=14).contains(&held.len()), "{held:?}");
    assert!(
        e.to_string()
            .contains(&format!("{} of the config's 18 cells", held.len())),
        "{e}"
    );
    assert!(!half.path().join("cells.csv").exists());
    let m = spinbench::sweep::merge(&[_a.path().to_path_buf()], half.path(), true).unwrap();
    assert_eq!(
        (m.cells, m.config_cells, m.missing[0]),
        (held.len(), 18, missing)
    );
    assert_eq!(
        std::fs::read_to_string(merged.path().join("cells.csv")).unwrap(),
        one
    );
    // The report, the stage after the sweep, reads the folder it left:
    // PNG copies of the report's heatmaps: count x method x 5 metrics (answered, correct, confidently wrong, error, failure), each
    // a real image of the SVG's size at 2x (axis labels need >= 600 px).
    spinbench::report::write(_d1.path()).unwrap();
    let maps: Vec<_> = std::fs::read_dir(_d1.path().join("heatmaps"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(maps.len(), 2 * cfg.methods().len() * 5, "{maps:?}");
    let png = image::open(_d1.path().join("heatmaps/20_stickers_auto_answered.png")).unwrap();
    assert!(
        png.width() >= 600 && png.height() >= 300,
        "{:?}",
        (png.width(), png.height())
    );
    // Not blank: the success colour ramp and white both appear.
    let rgb = png.to_rgb8();
    let distinct: std::collections::BTreeSet<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 20, "{} colours", distinct.len());
    let trials_one = std::fs::read_to_string(_d1.path().join("trials.csv")).unwrap();
    assert_eq!(
        std::fs::read_to_string(merged.path().join("trials.csv")).unwrap(),
        trials_one
    );
    // Interrupted after the first cells: a rerun computes only the rest.
    let keep = 1 + 8 * cfg.methods().len();
    let truncated: String = one.lines().take(keep).map(|l| format!("{l}\n")).collect();
    std::fs::write(d2.path().join("cells.csv"), &truncated).unwrap();
    let r = run_sweep(&cfg, d2.path(), whole, |_, total| {
        assert_eq!(total, cfg.cells().len() - 8)
    })
    .unwrap();
    assert_eq!((r.ran, r.already), (cfg.cells().len() - 8, 8));
    // Run again: nothing left to do, and it says so.
    let r = run_sweep(&cfg, d2.path(), whole, |_, _| {}).unwrap();
    assert_eq!((r.ran, r.already, r.shard_cells), (0, 18, 18));
    assert_eq!(
        std::fs::read_to_string(d2.path().join("cells.csv")).unwrap(),
        one
    );
    // A different config into the same folder is refused, the files kept
    // (resuming used to mix the old cells into the new sweep's files).
    let mut other = cfg.clone();
    other.trials = 3;
    let e = run_sweep(&other, d2.path(), whole, |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("different sweep"), "{e}");
    assert_eq!(
        std::fs::read_to_string(d2.path().join("cells.csv")).unwrap(),
        one
    );
    assert!(
        std::fs::read_to_string(d2.path().join("sweep.toml"))
            .unwrap()
            .contains("trials = 2")
    );
}

#[test]
fn advise_prefers_enough_small_stickers_and_rejects_bad_rigs() {
    use spinbench::sweep::advise::{Rig, advise, check};
    let rig = Rig {
        diameter_mm: 5.0,
        px_per_mm: 16.0,
        fps: 2000.0,
        max_rpm: 3000.0,
        noise_dn: 3.0,
        polar_deg: (0.0, 90.0),
        trials: 3,
        look: spinbench::sweep::look::LookRanges::default(),
    };
    check(&rig).unwrap();
    let a = advise(&rig, 0.95, 0.01);
    // Every count x size, tracked and against a known layout.
    assert_eq!(a.setups.len(), 48);
    let success = |n: u32, frac: f64| {
        a.setups
            .iter()
            .filter(|s| s.method == Method::Auto)
            .find(|s| s.count == n && (s.diameter_mm - frac * 5.0).abs() < 1e-9)
            .map(|s| s.success)
            .unwrap()
    };
    // Too few stickers leave windows with nothing to track (measured 30-40 %
    // with 4 stickers, ~100 % with 20 or 30 of 0.5 mm).
    assert!(
        success(4, 0.1) < 0.7 && success(20, 0.1) > 0.8,
        "{:?}",
        a.setups
    );
    // Many big stickers touch, merge and break at the limb (measured 47 %).
    assert!(success(45, 0.22) < success(30, 0.1), "{:?}", a.setups);
    let mut bad = rig.clone();
    bad.fps = 0.0;
    assert!(check(&bad).unwrap_err().contains("--fps"));
    bad = rig.clone();
    bad.polar_deg = (60.0, 10.0);
    assert!(check(&bad).is_err());
}

#[test]
fn randomised_trials_draw_what_their_truth_says() {
    // Twelve looks of one cell (20 stickers, 4 deg/frame, r = 40 px). In
    // every one: the sphere moves by the drawn velocity per frame; the same
    // trial lit flat on black (its geometry, translation and exposure kept)
    // has its disk's centroid at the truth's centre, blur included (mid-
    // exposure), within 0.05 px; and the measurement's limb fit, on the
    // frame as drawn, finds it within 1 px in at least 10 of 12.
    use crate::helpers::moments;
    use spinbench::Renderer;
    use spinbench::measure::image::Image;
    use spinbench::measure::sphere::{SphereOptions, detect};
    use spinbench::sweep::look::{Look, LookRanges};
    use spinbench::sweep::trial_scene::trial_scene_with;
    use spinbench::truth::frame_truth;
    let cfg = SweepConfig::from_toml(QUICK_SWEEP).unwrap();
    let cell = cfg
        .cells()
        .into_iter()
        .find(|c| c.sticker_count == 20 && c.deg_per_frame == 4.0 && c.polar_deg == 45.0)
        .unwrap();
    let (mut kinds, mut found) = (std::collections::BTreeSet::new(), 0);
    for seed in 0..12u64 {
        let look = Look::draw(&LookRanges::default(), seed);
        kinds.insert((look.mark, look.wall, look.exposure_share > 0.0));
        let s = trial_scene_with(&cfg, &cell, seed, &look).unwrap();
        let r = Renderer::new(&s);
        let (t0, _) = frame_truth(&s, &r.camera, 0);
        let (t2, _) = frame_truth(&s, &r.camera, 2);
        let (t5, _) = frame_truth(&s, &r.camera, 5);
        let c0 = t0[0].projected_center_px.unwrap();
        let moved = (t5[0].projected_center_px.unwrap() - c0) / 5.0;
        assert!(
            (moved.x - look.velocity_px[0]).abs() < 1e-6
                && (moved.y - look.velocity_px[1]).abs() < 1e-6,
            "seed {seed}: moved {moved:?} per frame, drawn {:?}",
            look.velocity_px
        );
        let flat = Look {
            mark_rgb: [0.9; 3],
            sphere_rgb: [0.9; 3],
            ambient: 1.0,
            background: 0.0,
            wall: false,
            ..look.clone()
        };
        let sf = trial_scene_with(&cfg, &cell, seed, &flat).unwrap();
        let rf = Renderer::new(&sf);
        let w = sf.camera.width as usize;
        let rad: Vec<f32> = rf.radiance(2).iter().map(|p| p[0]).collect();
        let (_, cu, cv, _) = moments(&rad, w, 0.9);
        let c2 = t2[0].projected_center_px.unwrap();
        assert!(
            (cu - c2.x).abs() < 0.05 && (cv - c2.y).abs() < 0.05,
            "seed {seed}: flat centroid ({cu:.3}, {cv:.3}) vs truth {c2:?}"
        );
        let o = t2[0].outline.unwrap();
        if let Ok(circles) = detect(&Image::new(&r.frame(2)), &SphereOptions::default()) {
            let near = circles.iter().any(|c| {
                (c.center - o.center).length() < 1.0 && (c.radius - o.semi_major).abs() < 1.0
            });
            found += near as usize;
        }
    }
    // The twelve cover dark, bright and coloured marks, walls and blur.
    assert!(kinds.len() >= 5, "{kinds:?}");
    // Measured: 11 of 12 (a light ball lit from near the camera with a
    // dim limb against a background of nearly its level is refused, limb
    // rms 0.60 px at its limit of 0.60); where found, the fit is up to
    // 0.75 px off on a grainy wall with blur and 0.55 px small on a limb
    // dimmed all round.
    eprintln!("{found} of 12 found within 1 px");
    assert!(found >= 10, "{found} of 12 found within 1 px");
}

/// The fast-spin sweep's layout modes: where frame-to-frame tracking stops
/// (tens of degrees per frame) a known layout carries on, and so does one
/// learned from a slow take of the same ball, neither confidently wrong;
/// at 170 deg/frame under a top speed of 1.25 x the truth the next alias
/// (190 deg the other way) fits as well, and the windows refuse.
#[test]
fn fast_spin_sweep_maps_where_a_known_layout_takes_over() {
    use spinbench::sweep::FAST_SPIN_SWEEP;
    use spinbench::sweep::aggregate::{Rates, trial_ok};
    let mut cfg = SweepConfig::from_toml(FAST_SPIN_SWEEP).unwrap();
    cfg.trials = 12;
    cfg.polar_deg = vec![45.0];
    cfg.deg_per_frame = vec![12.0, 60.0, 120.0, 170.0];
    cfg.sticker_count = vec![20];
    cfg.sticker_size = vec![0.1];
    let cells = cfg.cells();
    let outcomes: Vec<Vec<Outcome>> = cells.par_iter().map(|c| run_cell(&cfg, c)).collect();
    // (correct, confidently wrong: answered and off by more than 10 % or
    // 10°, trials) of mode `m` at `deg`, and the share of its answered
    // trials whose truth lay outside the 99 % intervals of most windows.
    let rate_of = |deg: f64, m: SweepMethod| {
        let (_, out) = cells
            .iter()
            .zip(&outcomes)
            .find(|(c, _)| c.deg_per_frame == deg)
            .unwrap();
        let mine: Vec<&Outcome> = out.iter().filter(|o| o.method == m).collect();
        let r = Rates::of(&mine, &cfg.correct);
        let answered: Vec<&&Outcome> = mine.iter().filter(|o| trial_ok(o)).collect();
        let off = answered
            .iter()
            .filter(|o| {
                o.speed_error.is_some_and(|s| s.abs() > 0.10)
                    || o.axis_error_deg.is_some_and(|a| a > 10.0)
            })
            .count();
        let missed = answered
            .iter()
            .filter(|o| o.covered.is_some_and(|c| c.missed99 > 0.5))
            .count();
        let of = |k: usize| k as f64 / answered.len().max(1) as f64;
        (r.fraction(r.correct), of(off), mine.len(), of(missed))
    };
    let rate = |deg: f64, m: Method| rate_of(deg, SweepMethod::Method(m));
    let table: Vec<_> = [12.0, 60.0, 120.0, 170.0]
        .iter()
        .map(|&d| (d, rate(d, Method::Auto), rate(d, Method::Layout)))
        .collect();
    let learned: Vec<_> = [12.0, 60.0, 120.0, 170.0]
        .iter()
        .map(|&d| (d, rate_of(d, SweepMethod::Learned)))
        .collect();
    // (Measured, learned: correct 0.92 / 1.0 / 0.67 / 0 at 12 / 60 / 120 /
    // 170 deg/frame, nothing off by 10 % or 10°; the truth outside most
    // windows' 99 % intervals in 0 / 0 / 2 of 10 / 0 answered trials: a
    // learned layout's orientations err by more than their frames' misfit
    // shows, at 120 deg/frame with dark marks.)
    for (d, (correct, wrong, _, missed)) in &learned {
        assert!(
            *wrong == 0.0,
            "learned confidently wrong at {d}: {learned:?}"
        );
        assert!(*missed <= 0.25, "learned intervals at {d}: {learned:?}");
        if *d <= 120.0 {
            assert!(*correct >= 0.5, "learned at {d}: {learned:?}");
        }
    }
    // (Measured with 12 trials at 12 / 60 / 120 / 170 deg/frame: auto
    // correct 0.75 / 0 / 0 / 0, layout 1.0 / 1.0 / 0.83 / 0; nothing
    // confidently wrong.)
    let [(_, a12, l12), (_, a60, l60), (_, a120, l120), (_, _, l170)] = table[..] else {
        unreachable!()
    };
    assert!(a12.0 >= 0.6 && l12.0 >= 0.6, "{table:?}");
    assert!(a60.0 <= 0.25 && l60.0 >= 0.7, "{table:?}");
    assert!(a120.0 <= 0.25 && l120.0 >= 0.5, "{table:?}");
    assert!(l170.0 <= 0.1, "{table:?}");
    for (_, _, l) in &table {
        assert!(l.1 <= 0.1, "layout confidently wrong: {table:?}");
        // (Measured: none outside its 99 % intervals.)
        assert!(l.3 <= 0.1, "layout intervals: {table:?}");
    }
}

/// A seeded thousand trials at 30-170 deg/frame with a known layout and a
/// top speed that bounds the truth (1.25 x): not one answered confidently
/// wrong (answered `ok`, off by more than 10 % or 10 deg), and most
/// answered right below the alias at 170.
#[test]
#[ignore = "slow (a thousand fast trials, about 10 s): runs in .ci/run; cargo test --release -- --ignored slow_"]
fn slow_a_known_layout_answers_nothing_confidently_wrong_in_a_thousand_fast_trials() {
    use spinbench::sweep::FAST_SPIN_SWEEP;
    use spinbench::sweep::aggregate::Rates;
    let mut cfg = SweepConfig::from_toml(FAST_SPIN_SWEEP).unwrap();
    cfg.seed = 11;
    cfg.trials = 14;
    cfg.methods = vec!["layout".to_string()];
    cfg.deg_per_frame = vec![30.0, 60.0, 120.0, 170.0];
    let cells = cfg.cells();
    let outcomes: Vec<Outcome> = cells
        .par_iter()
        .flat_map_iter(|c| run_cell(&cfg, c))
        .collect();
    assert!(outcomes.len() >= 1000, "{} trials", outcomes.len());
    let wrong: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| {
            o.ok > 0
                && (o.speed_error.is_some_and(|e| e.abs() > 0.10)
                    || o.axis_error_deg.is_some_and(|a| a > 10.0))
        })
        .collect();
    assert!(wrong.is_empty(), "confidently wrong: {wrong:#?}");
    // (Measured: correct in 323 / 289 / 254 / 0 of 360 trials at 30 / 60 /
    // 120 / 170 deg/frame on the fast-spin sweep's seed.)
    let below: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| cells[o.cell].deg_per_frame < 150.0)
        .collect();
    let r = Rates::of(&below, &cfg.correct);
    assert!(r.fraction(r.correct) >= 0.7, "{r:?}");
}

/// A table-tennis rig at 90 deg/frame: no sticker setup tracks, and advise
/// recommends a known layout.
#[test]
fn advise_says_when_a_rig_needs_a_layout() {
    use spinbench::sweep::advise::{Rig, advise};
    let rig = Rig {
        diameter_mm: 40.0,
        px_per_mm: 2.0,
        fps: 1000.0,
        max_rpm: 15000.0,
        noise_dn: 2.0,
        polar_deg: (45.0, 45.0),
        trials: 3,
        look: spinbench::sweep::look::LookRanges::default(),
    };
    let a = advise(&rig, 0.95, 0.01);
    let i = a.recommendation.clone().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.setups[i].method, Method::Layout, "{:?}", a.setups[i]);
    // (No tracking setup gets near: measured at most 56 % success, at the
    // slowest of the speeds tried, 22 deg/frame.)
    let best_tracking = a
        .setups
        .iter()
        .filter(|s| s.method == Method::Auto)
        .map(|s| s.success)
        .fold(0.0, f64::max);
    assert!(best_tracking < 0.8, "{best_tracking}");
    // The recommendation measured again on fresh trials (another seed,
    // twice the trials) is the same setup, and holds up (measured: 100 %
    // success on the first draw, 94 % on the fresh one).
    let c = a.confirmed.as_ref().expect("a recommendation is confirmed");
    let s = &a.setups[i];
    assert_eq!((c.method, c.count), (s.method, s.count));
    assert!((c.diameter_mm - s.diameter_mm).abs() < 1e-12);
    assert!(c.success > 0.8, "{c:?}");
}

/// Clutter: a look with neighbours puts one or two twins of the bead
/// beside it, never overlapping it, cut by the frame; the trial's outcome
/// counts only the bead's own windows.
#[test]
fn cluttered_trials_hold_neighbours_beside_the_bead() {
    use spinbench::sweep::look::{Look, LookRanges};
    use spinbench::sweep::trial_scene::trial_scene_with;
    let mut cfg = SweepConfig::from_toml(QUICK_SWEEP).unwrap();
    cfg.look.clutter_share = 1.0;
    let cell = cfg
        .cells()
        .into_iter()
        .find(|c| c.sticker_count == 20 && c.deg_per_frame == 4.0 && c.polar_deg == 45.0)
        .unwrap();
    for seed in 0..8u64 {
        let look = Look::draw(&cfg.look, seed);
        assert!((1..=2).contains(&look.neighbours.len()), "{look:?}");
        let s = trial_scene_with(&cfg, &cell, seed, &look).unwrap();
        assert_eq!(s.spheres.len(), 1 + look.neighbours.len());
        let (p0, r0) = (s.spheres[0].motion.position(0.0), s.spheres[0].radius_mm);
        for n in &s.spheres[1..] {
            let gap = (n.motion.position(0.0) - p0).length() - 2.0 * r0;
            // (Drawn gaps: 0-15 % of the diameter.)
            assert!(
                gap >= -1e-9 && gap <= 0.15 * 2.0 * r0 + 1e-9,
                "gap {gap} mm"
            );
        }
    }
    cfg.trials = 4;
    for o in run_cell(&cfg, &cell) {
        // The quick sweep's windows: 5 frames + 1, one window per bead frame.
        assert!(o.windows <= 3, "{} windows counted for the bead", o.windows);
    }
    // Without clutter the draws are the same as before it existed.
    let plain = LookRanges::default();
    assert!(Look::draw(&plain, 3).neighbours.is_empty());
}

/// Through a real lens (issue "Through a real lens"): trials filmed
/// through a pinhole 10 ball radii away, on the axis, measured with
/// nothing said of the lens. A short take (one window) cannot pin the
/// lens, and the bench shows what that costs: |ω| reads about R/D high
/// (measured +5 to +9 %, median +6.2 %). A take of two turns lets the measurement pin it
/// from the frames, and the same trials come out within the bench's
/// tolerance (measured 1.0 % median |error|).
#[test]
fn the_bench_shows_what_an_unknown_lens_costs_and_a_long_take_recovers() {
    use spinbench::sweep::compare::median;
    let text = r#"
seed = 3
trials = 6
fps = 1000
polar_deg = [45]
azimuth_deg = [30]
deg_per_frame = [12]
sticker_count = [20]
sticker_size = [0.1]
noise_dn = [2]
radius_px = [40]
window = [5]
methods = ["auto"]
[look]
lens_share = 1.0
distance_radii = [10, 10]
off_axis_deg = [0, 0]
"#;
    let short = SweepConfig::from_toml(text).unwrap();
    let cell = short.cells()[0];
    let errors = |cfg: &SweepConfig| -> Vec<f64> {
        run_cell(cfg, &cell)
            .iter()
            .filter_map(|o| o.speed_error)
            .collect()
    };
    let e = errors(&short);
    assert!(e.len() >= 5, "{e:?}");
    let short_median = median(&e).unwrap();
    assert!(
        short_median > 0.03,
        "short takes through a lens at 10 radii: median {short_median}"
    );
    let long = SweepConfig {
        take_frames: Some(60),
        ..short.clone()
    };
    let e = errors(&long);
    assert!(e.len() >= 5, "{e:?}");
    let m = median(&e.iter().map(|x| x.abs()).collect::<Vec<_>>()).unwrap();
    // (Within the bench's 2 % tolerance, and a third of the short takes'
    // bias at most: measured 1.0 % against +6.2 %.)
    assert!(
        m <= 0.02 && m <= short_median / 3.0,
        "two-turn takes: median |error| {m} (short takes {short_median}): {e:?}"
    );
}

/// Error bars, judged on rigs drawn at random (seeded): speeds 0.5-30
/// deg/frame, radii 15-60 px, 2-20 stickers of 0.08-0.2 x the diameter,
/// any axis, noise 1-6 DN, windows of 3-7 frames, each in a randomised
/// look (marks, colours, light, walls, blur, bumps, neighbours). Over the
/// `auto` windows answered ok, the nominal 95 % intervals hold the truth
/// in 90-98 % of cases, and the answers lie within the tolerance they were
/// judged against (10 %, 10 deg) in at least 97 %.
#[test]
fn nominal_intervals_cover_the_truth_on_random_rendered_rigs() {
    use rand::{Rng, SeedableRng};
    use spinbench::sweep::grid::Cell;
    let mut cfg = SweepConfig::from_toml(QUICK_SWEEP).unwrap();
    cfg.trials = 1;
    cfg.methods = vec!["auto".into()];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(29);
    let cells: Vec<Cell> = (0..1800)
        .map(|i| Cell {
            index: i,
            scene: i,
            polar_deg: rng.gen_range(0.0..90.0),
            azimuth_deg: rng.gen_range(0.0..360.0),
            deg_per_frame: rng.gen_range(0.5..30.0),
            sticker_count: rng.gen_range(2..=20),
            sticker_size: rng.gen_range(0.08..0.2),
            noise_dn: rng.gen_range(1.0..6.0),
            radius_px: rng.gen_range(15.0..60.0),
            window: rng.gen_range(3..=7),
        })
        .collect();
    let outcomes: Vec<Outcome> = cells.par_iter().flat_map(|c| run_cell(&cfg, c)).collect();
    let judged: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| trial_ok(o) && o.covered.is_some())
        .collect();
    let n = judged.len() as f64;
    let mean = |f: &dyn Fn(&Outcome) -> f64| judged.iter().map(|o| f(o)).sum::<f64>() / n;
    let omega = mean(&|o| o.covered.map_or(0.0, |c| c.omega));
    let axis = mean(&|o| o.covered.map_or(0.0, |c| c.axis));
    let within = mean(&|o| {
        let ok = o.speed_error.is_some_and(|s| s.abs() <= 0.10)
            && o.axis_error_deg.is_some_and(|a| a <= 10.0);
        f64::from(u8::from(ok))
    });
    eprintln!(
        "{} of {} rigs answered: |w| covered {omega:.3}, axis {axis:.3}, within the tolerance {within:.3}",
        judged.len(),
        outcomes.len()
    );
    // (Measured: 832 of 1800 answered, |w| 0.977, axis 0.978, all within;
    // 3-frame windows carry their centres' error as an upper bound, which
    // took the shares from 0.971 and 0.972, and a partly seen limb's held
    // centre its outermost arc's (0.979 and 0.979 before).
    // 1800 rigs: with some 800 answered the shares are known to ±0.5 %;
    // 600 rigs left ±1 %, about the distance to the bounds.)
    assert!(judged.len() >= 500, "{} answered", judged.len());
    assert!((0.90..=0.98).contains(&omega), "|w| coverage {omega}");
    assert!((0.90..=0.98).contains(&axis), "axis coverage {axis}");
    assert!(within >= 0.97, "within the tolerance {within}");
}

/// `trials.csv`'s `radius_err_px` reads each trial's outline against the
/// truth: a light bead (ambient × albedo 0.2 at its shaded edge) on a
/// floor of 0.05 is read to its radius; on a floor of 0.2, as bright as
/// its shaded edge, that side's limb has no step and is read where the
/// shading rises, inside, and the radius comes out short (measured: median
/// −0.01 px and −0.72 px, each of 8 trials 0.5-1.6 px short on the even
/// floor; the README's table of this failure gives −0.21 px at r 40 px
/// over the default sweep's edges 0.85-1.2 × the background).
#[test]
fn a_bead_edge_as_bright_as_the_floor_reads_its_radius_short() {
    use spinbench::sweep::compare::median;
    let cfg = |floor: f64| {
        SweepConfig::from_toml(&format!(
            r#"
seed = 5
trials = 8
fps = 1000
polar_deg = [45]
azimuth_deg = [30]
deg_per_frame = [12]
sticker_count = [20]
sticker_size = [0.1]
noise_dn = [2]
radius_px = [40]
window = [5]
methods = ["auto"]
[look]
marks = ["dark"]
sphere_rgb = [0.8, 0.8, 0.8]
ambient = [0.25, 0.25]
background = [{floor}, {floor}]
light_tilt_deg = [10, 40]
wall_share = 0.0
exposure_share = [0, 0]
bump_deg = [0, 0]
"#
        ))
        .unwrap()
    };
    let radius_errors = |floor: f64| -> Vec<f64> {
        let c = cfg(floor);
        run_cell(&c, &c.cells()[0])
            .iter()
            .filter_map(|o| o.radius_error_px)
            .collect()
    };
    let dark = radius_errors(0.05);
    let even = radius_errors(0.2);
    eprintln!("radius errors, floor 0.05: {dark:?}; floor 0.2: {even:?}");
    assert!(dark.len() >= 6 && even.len() >= 6, "{dark:?} {even:?}");
    let (md, me) = (median(&dark).unwrap(), median(&even).unwrap());
    assert!(md.abs() < 0.05, "dark floor: median radius error {md} px");
    assert!(me < -0.3, "floor as bright as the edge: median {me} px");
}

/// Every sweep config shipped under `scenes/sweeps/` parses and validates
/// (they are the commands the README gives), and none is empty.
#[test]
fn every_shipped_sweep_config_loads() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            let c =
                SweepConfig::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(c.trials > 0 && !c.radius_px.is_empty(), "{}", p.display());
            n += 1;
        }
    }
    // default, fast_spin, lens, quick, small_beads.
    assert!(n >= 5, "{n} configs");
}

//! The outside check: sequences drawn by an independent renderer
//! (`../shared/foreign/`, see its README), measured by the `measure`
//! command with default flags plus what a user would say (the stickers named
//! in `truth.json`, and `--focal-px` where the user knows it), and scored as
//! its `score.py` does. They stand for any camera: nothing in the
//! measurement is tuned to them.
//!
//! Targets (issue "Measure frames that spinbench did not draw"): every case
//! ≥ 90 % of windows `ok`, median |ω| error ≤ 1 %, median axis error ≤ 1°.
//!
//! The folder lives beside the repository, not in it; set
//! `SPINBENCH_FOREIGN` to point elsewhere. The test is ignored by a plain
//! `cargo test` (it names what it needs) and fails when asked for without
//! the folder; `.ci/run` runs it whenever the folder is there.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn foreign_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("SPINBENCH_FOREIGN")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/foreign"));
    dir.is_dir().then_some(dir)
}

/// One case's score, as `score.py` computes it for the case's first
/// sphere, and the error bars' coverage.
struct Score {
    /// Fraction of rows ok.
    ok: f64,
    /// Median relative |ω| error of the ok rows.
    speed: f64,
    /// Median axis error of the ok rows, degrees.
    axis: f64,
    /// Rows.
    rows: usize,
    /// Ok rows whose true |ω| lies within 1.96 standard errors, and whose
    /// true axis lies within 2.45 of its standard errors; ok rows judged.
    covered: (usize, usize, usize),
}

fn score(truth: &Value, csv_text: &str) -> Score {
    let sp = &truth["spheres"][0];
    let w: Vec<f64> = (0..3)
        .map(|i| sp["omega_rad_s"][i].as_f64().unwrap())
        .collect();
    let wn = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    let persp = truth["camera"] == "persp";
    let (cx, cy) = (
        sp["center"][0].as_f64().unwrap(),
        sp["center"][1].as_f64().unwrap(),
    );
    let vel = |i: usize| sp["velocity_px"][i].as_f64().unwrap_or(0.0);
    let radius = sp["radius"].as_f64().unwrap();
    let mut rdr = csv::Reader::from_reader(csv_text.as_bytes());
    let header = rdr.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let num = |r: &csv::StringRecord, name: &str| r[col(name)].parse::<f64>().ok();
    let (mut rows, mut ok) = (0usize, 0usize);
    let (mut speed, mut axis) = (Vec::new(), Vec::new());
    let mut covered = (0, 0, 0);
    for r in rdr.records() {
        let r = r.unwrap();
        if let (Some(x), Some(y)) = (num(&r, "center_x_px"), num(&r, "center_y_px")) {
            let mid = 0.5 * (num(&r, "frame_start").unwrap() + num(&r, "frame_end").unwrap());
            let (tx, ty) = (cx + vel(0) * mid, cy + vel(1) * mid);
            if !persp && ((x - tx).powi(2) + (y - ty).powi(2)).sqrt() > 0.5 * radius {
                continue;
            }
        }
        rows += 1;
        let m: Option<Vec<f64>> = ["omega_x", "omega_y", "omega_z"]
            .iter()
            .map(|k| num(&r, k))
            .collect();
        if let (Some(m), "ok") = (m, &r[col("status")]) {
            ok += 1;
            let mn = m.iter().map(|x| x * x).sum::<f64>().sqrt();
            speed.push((mn - wn).abs() / wn);
            let c = m.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / (mn * wn);
            axis.push(c.clamp(-1.0, 1.0).acos().to_degrees());
            if let (Some(se_w), Some(se_a)) = (num(&r, "omega_se_rad_s"), num(&r, "axis_se_deg")) {
                covered.0 += usize::from((mn - wn).abs() <= 1.96 * se_w);
                covered.1 += usize::from(axis[axis.len() - 1] <= 2.45 * se_a);
                covered.2 += 1;
            }
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::INFINITY)
    };
    Score {
        ok: ok as f64 / rows.max(1) as f64,
        speed: med(&mut speed),
        axis: med(&mut axis),
        rows,
        covered,
    }
}

#[test]
#[ignore = "needs the foreign sequences beside the repository (../shared/foreign or SPINBENCH_FOREIGN): cargo test -- --ignored foreign_"]
fn foreign_sequences_measure_with_default_flags() {
    let dir = foreign_dir()
        .expect("foreign sequences not found (../shared/foreign or SPINBENCH_FOREIGN)");
    let cases = [
        "orange_black_dots",
        "yellow_on_blue",
        "rolling_on_wall",
        "wide_angle_corner",
        "mono_white_dots",
        "green_magenta_fast",
    ];
    let (mut report, mut scores) = (Vec::new(), Vec::new());
    for case in cases {
        let case_dir = dir.join(case);
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(case_dir.join("truth.json")).unwrap())
                .unwrap();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_spinbench"));
        cmd.arg("measure").arg(&case_dir);
        cmd.arg("--fps").arg(truth["fps"].to_string());
        match &truth["markers"] {
            Value::Array(v) => {
                for m in v {
                    cmd.arg("--markers").arg(m.as_str().unwrap());
                }
            }
            Value::String(m) => {
                cmd.arg("--markers").arg(m);
            }
            _ => {}
        }
        if let Some(f) = truth.get("focal_px") {
            cmd.arg("--focal-px").arg(f.to_string());
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{case}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let sc = score(&truth, &String::from_utf8_lossy(&out.stdout));
        report.push(format!(
            "{case}: {} rows, ok {:.0} %, |w| {:.2} %, axis {:.2} deg, covered {}/{}/{}",
            sc.rows,
            100.0 * sc.ok,
            100.0 * sc.speed,
            sc.axis,
            sc.covered.0,
            sc.covered.1,
            sc.covered.2
        ));
        scores.push(sc);
    }
    let report = report.join("\n");
    eprintln!("{report}");
    for sc in &scores {
        assert!(sc.rows >= 10, "{report}");
        assert!(sc.ok >= 0.9, "{report}");
        assert!(sc.speed <= 0.01, "{report}");
        assert!(sc.axis <= 1.0, "{report}");
    }
    // The error bars, pooled over the cases' ok rows: the nominal 95 %
    // intervals hold the truth in 90-98 % of them, as far as some 70 rows
    // can tell (the 95 % Wilson interval of the share covered meets
    // 90-98 %). (Measured: 71 and 68 of 72.)
    let (w, a, n) = scores.iter().fold((0, 0, 0), |t, s| {
        (t.0 + s.covered.0, t.1 + s.covered.1, t.2 + s.covered.2)
    });
    assert!(n >= 60, "{report}");
    for (k, what) in [(w, "|w|"), (a, "axis")] {
        let (lo, hi) = spinbench::stats::wilson(k, n);
        assert!(
            lo <= 0.98 && hi >= 0.90,
            "{what} coverage {k} of {n}\n{report}"
        );
    }
}

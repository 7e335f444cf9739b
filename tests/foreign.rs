//! The outside check: sequences drawn by an independent renderer
//! (`../shared/foreign/`, see its README), measured by the `measure`
//! command with default flags plus what a user would say (the markers named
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

/// The score of one case: fraction of rows ok, median relative |ω| error,
/// median axis error (degrees), rows; as `score.py` computes them for a
/// case's first sphere.
fn score(truth: &Value, csv_text: &str) -> (f64, f64, f64, usize) {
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
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::INFINITY)
    };
    (
        ok as f64 / rows.max(1) as f64,
        med(&mut speed),
        med(&mut axis),
        rows,
    )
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
    let mut report = Vec::new();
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
        let (ok, speed, axis, rows) = score(&truth, &String::from_utf8_lossy(&out.stdout));
        report.push(format!(
            "{case}: {rows} rows, ok {:.0} %, |w| {:.2} %, axis {axis:.2} deg",
            100.0 * ok,
            100.0 * speed
        ));
        assert!(rows >= 10, "{case}: {rows} rows");
        assert!(ok >= 0.9, "{}", report.join("\n"));
        assert!(speed <= 0.01, "{}", report.join("\n"));
        assert!(axis <= 1.0, "{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}

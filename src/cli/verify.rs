//! `spinbench verify`: render a scene in memory, measure it, and compare
//! with the truth, sphere by sphere, against the scene's tolerance.

use std::path::PathBuf;

use spinbench::sweep::compare::verify;
use spinbench::sweep::verdict::{SphereVerdict, verdicts, verify_options};

use super::args::{MethodArgs, load_scene, progress_bar, settings};
use super::error::{CliError, exit, fail};

/// `spinbench verify`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML); omit for the embedded calibration_motor scene.
    scene: Option<PathBuf>,
    /// What the marks look like, as for measure (default: the scene's sticker colours).
    #[arg(long = "markers", visible_alias = "sticker-color")]
    sticker_color: Vec<String>,
    #[command(flatten)]
    method: MethodArgs,
    /// Also write every window beside its truth (spheres matched by image position)
    /// to this CSV.
    #[arg(long, value_name = "joined.csv")]
    out: Option<PathBuf>,
}

/// Runs `verify` on the scene (default: the embedded calibration scene).
pub fn run(a: &Args) -> Result<(), CliError> {
    let (scene, colors, m, out) = (&a.scene, &a.sticker_color, &a.method, &a.out);
    let scene = match load_scene(scene) {
        Ok(s) => s,
        Err(e) => return fail(exit::SCENE, e),
    };
    let opts = match verify_options(&scene, &settings(scene.camera.fps, colors, m, None)) {
        Ok(o) => o,
        Err(e) => return fail(exit::USAGE, e),
    };
    let pb = progress_bar(scene.camera.frames as u64, "verify");
    let compared = match verify(&scene, opts, |d, _| pb.set_position(d as u64)) {
        Ok(c) => c,
        Err(e) => return fail(exit::USAGE, e),
    };
    pb.finish_and_clear();
    if let Some(path) = out {
        let written = csv::Writer::from_path(path)
            .map_err(|e| e.to_string())
            .and_then(|mut w| {
                for c in &compared {
                    w.serialize(c.joined()).map_err(|e| e.to_string())?;
                }
                w.flush().map_err(|e| e.to_string())
            });
        if let Err(e) = written {
            return fail(exit::OUTPUT, format!("{}: {e}", path.display()));
        }
    }
    let t = &scene.tolerance;
    let worst = match (t.worst_omega_rel, t.worst_axis_rad) {
        (None, None) => String::new(),
        (w, a) => format!(
            "; worst window |omega| {}, axis {}",
            w.map(|w| format!("{:.2} %", 100.0 * w))
                .unwrap_or_else(|| "-".into()),
            a.map(|a| format!("{:.2} deg", a.to_degrees()))
                .unwrap_or_else(|| "-".into())
        ),
    };
    println!(
        "scene {} ({} frames, method {}): tolerance on the medians |omega| {:.2} %, axis {:.2} deg{worst}",
        scene.name,
        scene.camera.frames,
        m.method.method().name(),
        100.0 * t.omega_rel,
        t.axis_rad.to_degrees()
    );
    println!(
        "sphere  windows  ok  median|w|err%  worst|w|err%  median_axis_deg  worst_axis_deg  failures  verdict"
    );
    let all = verdicts(&scene, &compared);
    for v in &all {
        println!("{}", line(v));
    }
    if all.iter().all(|v| v.pass) {
        println!("PASS");
        Ok(())
    } else {
        println!(
            "FAIL: at least one sphere outside its tolerance (or without a successful window), or not failing as the scene expects"
        );
        Err(CliError::quiet(exit::TOLERANCE))
    }
}

/// One sphere's line of the verify table.
fn line(v: &SphereVerdict) -> String {
    let num = |x: Option<f64>, scale: f64| {
        x.map(|x| format!("{:.3}", scale * x))
            .unwrap_or_else(|| "-".into())
    };
    let fails = if v.failures.is_empty() {
        "-".to_string()
    } else {
        v.failures
            .iter()
            .map(|(n, c)| format!("{n}:{c}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let verdict = match (v.pass, v.expected.is_empty()) {
        (true, true) => "pass".to_string(),
        (false, true) => "FAIL".to_string(),
        (true, false) => format!("pass (fails as designed: {})", v.expected.join(" or ")),
        (false, false) => format!("FAIL (expected to fail as {})", v.expected.join(" or ")),
    };
    format!(
        "{:>6}  {:>7}  {:>2}  {:>13}  {:>12}  {:>15}  {:>14}  {fails}  {verdict}",
        v.sphere,
        v.windows,
        v.ok,
        num(v.speed_error.map(|s| s.median), 100.0),
        num(v.speed_error.map(|s| s.max), 100.0),
        num(v.axis_error_deg.map(|a| a.median), 1.0),
        num(v.axis_error_deg.map(|a| a.max), 1.0),
    )
}

//! `spinbench sweep`, `advise` and `merge`: the bench.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};

use spinbench::sweep::Shard;

use super::{exit, fail};

pub fn run(
    config: &Option<PathBuf>,
    out: &std::path::Path,
    (quick, fast_spin): (bool, bool),
    threads: Option<usize>,
    shard: Option<Shard>,
) -> ExitCode {
    use spinbench::sweep::{
        FAST_SPIN_SWEEP, QUICK_SWEEP,
        grid::{DEFAULT_SWEEP, SweepConfig},
    };
    let text = match (config, quick, fast_spin) {
        (Some(p), _, _) => match std::fs::read_to_string(p) {
            Ok(t) => t,
            Err(e) => return fail(exit::SCENE, format!("{}: {e}", p.display())),
        },
        (None, true, _) => QUICK_SWEEP.to_string(),
        (None, false, true) => FAST_SPIN_SWEEP.to_string(),
        (None, false, false) => DEFAULT_SWEEP.to_string(),
    };
    let name = config
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<embedded sweep>".into());
    let cfg = match SweepConfig::from_toml(&text) {
        Ok(c) => c,
        Err(e) => return fail(exit::SCENE, format!("{name}: {e}")),
    };
    let shard = shard.unwrap_or(Shard { index: 0, count: 1 });
    if let Some(t) = threads {
        if t == 0 {
            return fail(exit::USAGE, "--threads must be >= 1");
        }
        // The global pool is set once, before any parallel work.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global();
    }
    let pb = ProgressBar::new(0);
    if let Ok(style) =
        ProgressStyle::with_template("sweep [{bar:40}] {pos}/{len} cells ({eta} left)")
    {
        pb.set_style(style);
    }
    let start = std::time::Instant::now();
    let result = spinbench::sweep::run_sweep(&cfg, out, shard, |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    });
    pb.finish_and_clear();
    // The report is the stage after the sweep: written from the folder's
    // files once they are on disk (a report that fails loses no trial).
    let result = result.map_err(|e| e.to_string()).and_then(|run| {
        spinbench::report::write(out).map_err(|e| e.to_string())?;
        Ok(run)
    });
    match result {
        Ok(run) => {
            println!(
                "{}",
                said(&cfg, out, shard, &run, start.elapsed().as_secs_f64())
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(exit::OUTPUT, e),
    }
}

/// What a finished (or already complete) sweep run says.
fn said(
    cfg: &spinbench::sweep::grid::SweepConfig,
    out: &Path,
    shard: Shard,
    run: &spinbench::sweep::SweepRun,
    seconds: f64,
) -> String {
    let of = if shard.count > 1 {
        format!(
            " (shard {}/{}: {} of the config's {} cells)",
            shard.index,
            shard.count,
            run.shard_cells,
            cfg.cells().len()
        )
    } else {
        String::new()
    };
    if run.ran == 0 {
        return format!(
            "sweep already complete in {}: {} cells{of}, nothing to run",
            out.display(),
            run.shard_cells
        );
    }
    format!(
        "sweep of {} cells x {} trials x {} methods{of} written to {} in {seconds:.1} s{}",
        run.ran,
        cfg.trials,
        cfg.methods.len(),
        out.display(),
        if run.already > 0 {
            format!(" ({} cells were already done)", run.already)
        } else {
            String::new()
        }
    )
}

pub fn advise(args: &super::AdviseCommand) -> ExitCode {
    use spinbench::sweep::advise::{Rig, advise, check};
    let look = &args.look;
    let rig = Rig {
        diameter_mm: args.sphere_diameter_mm,
        px_per_mm: args.px_per_mm,
        fps: args.fps,
        max_rpm: args.max_rpm,
        noise_dn: args.noise,
        polar_deg: args.axis,
        trials: args.trials.max(1),
        look: look.ranges(),
    };
    if let Err(e) = check(&rig) {
        return fail(exit::USAGE, e);
    }
    // (The lens is checked before the sweep: a bad value fails at once.)
    let lens = match lens_note(args) {
        Ok(l) => l,
        Err(e) => return fail(exit::USAGE, e),
    };
    let a = advise(&rig, 0.95, 0.01);
    let Rig {
        diameter_mm,
        px_per_mm,
        fps,
        max_rpm,
        noise_dn,
        polar_deg,
        ..
    } = rig;
    println!(
        "rig: {diameter_mm} mm sphere at {px_per_mm} px/mm (radius {:.1} px), {fps} fps, up to {max_rpm} rpm ({:.2} deg/frame), noise {noise_dn} DN, axis {:.0}-{:.0} deg",
        diameter_mm * px_per_mm / 2.0,
        a.speeds_deg_per_frame.last().copied().unwrap_or(0.0),
        polar_deg.0,
        polar_deg.1
    );
    println!(
        "looks: marks {}, ball {}, background {}, blur {} (each trial drawn from these; see the sweep's [look])",
        look.marker_color
            .map(|m| m.name())
            .unwrap_or_else(|| "of any kind and colour".into()),
        look.ball_color
            .map(|c| format!(
                "{:.0},{:.0},{:.0}",
                255.0 * c[0],
                255.0 * c[1],
                255.0 * c[2]
            ))
            .unwrap_or_else(|| "of any colour".into()),
        look.background,
        look.blur
    );
    print_setups(&a.setups);
    println!("{lens}");
    match &a.recommendation {
        Ok(i) => {
            let s = &a.setups[*i];
            println!(
                "recommendation: {} stickers of {:.2} mm ({:.0} % success, median |omega| error {:.2} %)",
                s.count,
                s.diameter_mm,
                100.0 * s.success,
                100.0 * s.median_error.unwrap_or(0.0)
            );
            if let Some(code) = layout_advice(args, &a, s) {
                return code;
            }
        }
        Err(why) => println!("recommendation: none. {why}"),
    }
    ExitCode::SUCCESS
}

/// What a recommendation that needs a known layout tells the user (and,
/// with `--layout-out`, the layout designed, written and guided: its exit
/// code).
fn layout_advice(
    args: &super::AdviseCommand,
    a: &spinbench::sweep::advise::Advice,
    s: &spinbench::sweep::advise::Setup,
) -> Option<ExitCode> {
    let max_rpm = args.max_rpm;
    if s.method == spinbench::measure::Method::Layout {
        let file = args
            .layout_out
            .as_ref()
            .map_or("layout.csv".into(), |p| p.display().to_string());
        let glue = if args.layout_out.is_some() {
            "Glue the markers where the guide below says".to_string()
        } else {
            format!(
                "Glue the markers where `spinbench layout --design {} --out layout.csv` says (or give advise --layout-out)",
                s.count
            )
        };
        println!(
            "this rig needs a known layout: at up to {:.1} deg/frame no setup tracks stickers from frame to frame well enough. {glue} (or learn the layout from a slow take: `spinbench layout FRAMES --fps F --out {file}`) and measure with `--layout {file} --max-rpm {max_rpm}`",
            a.speeds_deg_per_frame.last().copied().unwrap_or(0.0),
        );
        if args.layout_out.is_some() {
            return Some(super::layout::design(s.count as usize, 1, &args.layout_out));
        }
    } else if args.layout_out.is_some() {
        println!(
            "no layout written: this rig tracks stickers from frame to frame, and any placement that keeps them apart does"
        );
    }
    None
}

/// What the lens costs and what to tell `measure` (from --working-distance-mm
/// or --lens-mm with --pixel-um; without them, what to give).
fn lens_note(args: &super::AdviseCommand) -> Result<String, String> {
    use spinbench::sweep::lens_advice::{TELECENTRIC_RADII, distance_of, lens_advice};
    let focal = match (args.lens_mm, args.pixel_um) {
        (Some(l), Some(p)) if l > 0.0 && p > 0.0 => Some(l / p * 1000.0),
        (Some(_), Some(_)) => return Err("--lens-mm and --pixel-um must be > 0".into()),
        _ => None,
    };
    let distance = match (focal, args.working_distance_mm) {
        (Some(f), _) => distance_of(f, args.px_per_mm),
        (None, Some(d)) => d,
        (None, None) => {
            return Ok("lens: not given. The sweep above draws a telecentric lens; through a lens at D ball radii the orthographic lift reads |omega| about R/D high (7 % at 14 radii). Give advise --working-distance-mm (or --lens-mm with --pixel-um) to see yours".into());
        }
    };
    let a = lens_advice(
        args.sphere_diameter_mm,
        args.px_per_mm,
        distance,
        args.fps,
        args.max_rpm,
    )
    .ok_or_else(|| {
        format!("--working-distance-mm must put the camera outside the ball, got {distance} mm")
    })?;
    if a.distance_radii >= TELECENTRIC_RADII {
        return Ok(format!(
            "lens: {:.0} ball radii away, as good as telecentric (orthographic lift within {:.2} %)",
            a.distance_radii,
            100.0 * a.orthographic_error
        ));
    }
    let tell = match (args.lens_mm, args.pixel_um) {
        (Some(l), Some(p)) => format!("--lens-mm {l} --pixel-um {p}"),
        _ => format!("--focal-px {:.0}", a.focal_px),
    };
    Ok(format!(
        "lens: the camera is {:.1} ball radii away (focal length about {:.0} px): the orthographic lift would read |omega| about {:.1} % high. Tell measure {tell}; or record at least one full turn ({:.0} frames at {} rpm) and measure pins the lens from the ball's turns itself",
        a.distance_radii,
        a.focal_px,
        100.0 * a.orthographic_error,
        a.frames_per_turn.ceil(),
        args.max_rpm
    ))
}

/// The advice table, one setup per line.
fn print_setups(setups: &[spinbench::sweep::advise::Setup]) {
    println!(
        "method  stickers  diameter_mm  success (95% interval)  correct  conf.wrong  median_err  p90_err  median_axis"
    );
    for s in setups {
        let pct = |x: Option<f64>| {
            x.map(|v| format!("{:.2}%", 100.0 * v))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{:<6}  {:>8}  {:>11.2}  {:>6.0}% ({:>3.0}-{:>3.0}%)  {:>6.0}%  {:>9.0}%  {:>10}  {:>7}  {:>11}",
            s.method.name(),
            s.count,
            s.diameter_mm,
            100.0 * s.success,
            100.0 * s.success_interval.0,
            100.0 * s.success_interval.1,
            100.0 * s.correct,
            100.0 * s.confidently_wrong,
            pct(s.median_error),
            pct(s.p90_error),
            s.median_axis_deg
                .map(|a| format!("{a:.2} deg"))
                .unwrap_or_else(|| "-".into())
        );
    }
}

/// Joins sweep shard folders into `out` (with `partial`, even when cells
/// are missing).
pub fn merge(dirs: &[PathBuf], out: &Path, partial: bool) -> ExitCode {
    let merged = spinbench::sweep::merge(dirs, out, partial)
        .map_err(|e| e.to_string())
        .and_then(|m| {
            spinbench::report::write(out).map_err(|e| e.to_string())?;
            Ok(m)
        });
    match merged {
        Ok(m) => {
            let state = if m.cells == m.config_cells {
                "complete".to_string()
            } else {
                format!(
                    "partial: {} cells missing, first {}",
                    m.config_cells - m.cells,
                    m.missing
                        .iter()
                        .map(|c| c.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            println!(
                "merged {} shards: {} of the config's {} cells ({state}) into {}",
                dirs.len(),
                m.cells,
                m.config_cells,
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(exit::INPUT, e),
    }
}

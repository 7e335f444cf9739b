//! `spinbench sweep`: the bench over a config's grid, then its report.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};

use spinbench::sweep::Shard;

use super::error::{CliError, exit, fail};

/// `spinbench sweep`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Sweep config (TOML); omit for the embedded default.
    config: Option<PathBuf>,
    /// Output folder (created if missing; an existing run is resumed).
    #[arg(long, default_value = "sweep_out")]
    out: PathBuf,
    /// The small embedded quick sweep instead of the default.
    #[arg(long, conflicts_with = "config")]
    quick: bool,
    /// The embedded fast-spin sweep instead: frame-to-frame tracking against a known
    /// sticker layout and one learned from a slow take, 3 to 170 deg/frame (about 2 min).
    #[arg(long, conflicts_with_all = ["config", "quick"])]
    fast_spin: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run one slice of the cells, I/N (0-based), e.g. for a Slurm array.
    #[arg(long, value_name = "I/N")]
    #[arg(value_parser = parse_shard)]
    shard: Option<Shard>,
}

/// `I/N`, 0 <= I < N: one slice of a sweep's cells.
fn parse_shard(s: &str) -> Result<spinbench::sweep::Shard, String> {
    let parts: Vec<usize> = s.split('/').filter_map(|x| x.trim().parse().ok()).collect();
    match parts.as_slice() {
        [i, n] if *n >= 1 && i < n => Ok(spinbench::sweep::Shard {
            index: *i,
            count: *n,
        }),
        _ => Err(format!("{s}: expected I/N with 0 <= I < N")),
    }
}

/// Runs the sweep, then writes its report from the folder.
pub fn run(a: &Args) -> Result<(), CliError> {
    let Args {
        config,
        out,
        quick,
        fast_spin,
        threads,
        shard,
    } = a;
    let (out, quick, fast_spin, threads, shard) =
        (out.as_path(), *quick, *fast_spin, *threads, *shard);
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
                summary_line(&cfg, out, shard, &run, start.elapsed().as_secs_f64())
            );
            Ok(())
        }
        Err(e) => fail(exit::OUTPUT, e),
    }
}

/// What a finished (or already complete) sweep run says.
fn summary_line(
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

//! The bench: runs rigs through the renderer and the measurement and
//! compares the two — the only code that does.
//!
//! [`grid`] turns a config into cells, [`run`] runs a cell's seeded trials
//! with every method, [`compare`] pairs measured windows with the truth, and
//! [`aggregate`] turns trials into per-cell, per-method metrics.

pub mod advise;
pub mod aggregate;
pub mod compare;
pub mod grid;
pub mod lens_advice;
pub mod look;
pub mod rows;
pub mod run;
pub mod trial_scene;
pub mod verdict;

use std::collections::BTreeSet;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use rayon::prelude::*;

use crate::tables;
use grid::SweepConfig;

/// The embedded quick sweep (seconds): a small grid that still shows the
/// physics the bench is for.
pub const QUICK_SWEEP: &str = include_str!("../../scenes/sweeps/quick.toml");

/// The embedded fast-spin sweep: frame-to-frame tracking against a known
/// layout from 3 to 170 degrees per frame.
pub const FAST_SPIN_SWEEP: &str = include_str!("../../scenes/sweeps/fast_spin.toml");

/// Which slice of the cells to run: `index` of `count` (the cells whose
/// scene group has `scene % count == index`, see [`grid::Cell::scene`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Whether scene group `scene` is this shard's. Groups are dealt by a
    /// hash of their index, not in turn: a grid's axes alternate, so
    /// dealing in turn gave one of 2 shards of the default sweep twice the
    /// other's work (37 s against 73 s on one core each).
    pub fn holds(&self, scene: usize) -> bool {
        // splitmix64's finaliser: every input bit moves every output bit.
        let mut z = (scene as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        z % self.count.max(1) as u64 == self.index as u64
    }
}

/// A failure of the sweep as a whole (per-trial failures are data).
#[derive(Debug)]
pub struct SweepError {
    /// The path involved.
    pub path: std::path::PathBuf,
    /// What went wrong.
    pub message: String,
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for SweepError {}

/// Cells already in `cells.csv` (for resuming).
fn done_cells(path: &Path, header: &str) -> BTreeSet<usize> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return BTreeSet::new();
    };
    let mut lines = text.lines();
    if lines.next() != Some(header) {
        return BTreeSet::new();
    }
    lines
        .filter_map(|l| l.split(',').next()?.parse().ok())
        .collect()
}

/// What a sweep run did: cells run now, cells found already done (a
/// resumed run), and the cells of its shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepRun {
    /// Cells measured by this run.
    pub ran: usize,
    /// Cells of this shard already in the folder.
    pub already: usize,
    /// Cells of this shard in all.
    pub shard_cells: usize,
}

/// Runs the sweep into `dir`: `trials.csv` (one row per trial and method)
/// and `cells.csv` (one row per cell and method), appended and flushed a
/// chunk of cells at a time in cell order, so the files are the same on any
/// thread count, and an interrupted sweep resumes where it stopped.
/// `progress(done, total)` is called after each chunk.
///
/// # Errors
/// [`SweepError`] when the folder or its files cannot be written.
pub fn run_sweep(
    cfg: &SweepConfig,
    dir: &Path,
    shard: Shard,
    mut progress: impl FnMut(usize, usize),
) -> Result<SweepRun, SweepError> {
    let err = |p: &Path, e: std::io::Error| SweepError {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    let done = prepare_folder(cfg, dir)?;
    let (cells_path, trials_path) = (dir.join("cells.csv"), dir.join("trials.csv"));
    let mine: Vec<grid::Cell> = cfg
        .cells()
        .into_iter()
        // By scene group, so that a shard keeps the shared tracing.
        .filter(|c| shard.holds(c.scene))
        .collect();
    let shard_cells = mine.len();
    let todo: Vec<grid::Cell> = mine
        .into_iter()
        .filter(|c| !done.contains(&c.index))
        .collect();
    let already = shard_cells - todo.len();
    let total = todo.len();
    let open = |p: &Path| {
        OpenOptions::new()
            .append(true)
            .open(p)
            .map_err(|e| err(p, e))
    };
    let mut cells_file = open(&cells_path)?;
    let mut trials_file = open(&trials_path)?;
    let chunk = 4 * rayon::current_num_threads().max(1);
    // Cells of one scene group are consecutive (see `Cell::scene`) and run
    // together; a chunk is several groups.
    let groups: Vec<&[grid::Cell]> = todo.chunk_by(|a, b| a.scene == b.scene).collect();
    let mut finished = 0;
    for part in groups.chunks(chunk) {
        let results: Vec<(grid::Cell, Vec<run::Outcome>)> = part
            .par_iter()
            .flat_map_iter(|g| run::run_group(cfg, g))
            .collect();
        let (trial_rows, rows) = rows_of(cfg, &results);
        let cells_text = tables::rows_text(&rows);
        let trials_text = tables::lines(&trial_rows);
        // Trials first: a cell counts as done only once its trials are on disk.
        trials_file
            .write_all(trials_text.as_bytes())
            .and_then(|_| trials_file.flush())
            .map_err(|e| err(&trials_path, e))?;
        cells_file
            .write_all(cells_text.as_bytes())
            .and_then(|_| cells_file.flush())
            .map_err(|e| err(&cells_path, e))?;
        finished += results.len();
        progress(finished, total);
    }
    Ok(SweepRun {
        ran: total,
        already,
        shard_cells,
    })
}

/// Creates the sweep's folder, or checks that the run it holds is of the
/// same config (resume only the same sweep: cells of another config, other
/// radii say, would be mixed into this one's files under the same indices;
/// the folder is then left as it is); writes `sweep.toml` and, for a new
/// run, the tables' headers. Returns the cells already done.
fn prepare_folder(cfg: &SweepConfig, dir: &Path) -> Result<BTreeSet<usize>, SweepError> {
    let err = |p: &Path, e: std::io::Error| SweepError {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e))?;
    let cfg_path = dir.join("sweep.toml");
    let cfg_text = toml::to_string(cfg).unwrap_or_default();
    let cells_path = dir.join("cells.csv");
    let trials_path = dir.join("trials.csv");
    let cells_header = tables::header();
    let done = done_cells(&cells_path, &cells_header);
    if !done.is_empty() && std::fs::read_to_string(&cfg_path).ok().as_deref() != Some(&cfg_text) {
        return Err(SweepError {
            path: dir.to_path_buf(),
            message: format!(
                "holds {} finished cells of a different sweep (its sweep.toml is not this \
                 config); resume it with the same config, or write to another folder",
                done.len()
            ),
        });
    }
    std::fs::write(&cfg_path, &cfg_text).map_err(|e| err(&cfg_path, e))?;
    if done.is_empty() {
        std::fs::write(&cells_path, format!("{cells_header}\n"))
            .map_err(|e| err(&cells_path, e))?;
        std::fs::write(&trials_path, format!("{}\n", tables::trial_header()))
            .map_err(|e| err(&trials_path, e))?;
    }
    Ok(done)
}

/// The trial rows and the per-method cell rows of finished cells.
fn rows_of(
    cfg: &SweepConfig,
    results: &[(grid::Cell, Vec<run::Outcome>)],
) -> (Vec<tables::TrialRow>, Vec<tables::CellRow>) {
    let mut trial_rows = Vec::new();
    let mut rows = Vec::new();
    for (cell, outcomes) in results {
        trial_rows.extend(
            outcomes
                .iter()
                .map(|o| tables::TrialRow::of(cell, cfg.fps, o)),
        );
        for m in cfg.methods() {
            let mine: Vec<&run::Outcome> = outcomes.iter().filter(|o| o.method == m).collect();
            rows.push(aggregate::cell_metrics(
                cell,
                cfg.fps,
                m,
                &mine,
                &cfg.correct,
            ));
        }
    }
    (trial_rows, rows)
}

/// What a merge joined.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    /// Cells in the merged files.
    pub cells: usize,
    /// Cells the config has.
    pub config_cells: usize,
    /// The first few cells missing (at most 10).
    pub missing: Vec<usize>,
}

/// Joins the `cells.csv` and `trials.csv` of shard folders into `out`: rows
/// sorted by cell (stable, so a cell's methods and trials keep their order),
/// a cell found in several shards kept once. The result equals an unsharded
/// run's files. Shards that do not cover the config are refused, nothing
/// written, unless `partial`.
///
/// # Errors
/// [`SweepError`] when a folder is unreadable, the shards' headers or
/// configs differ, or (without `partial`) cells of the config are missing.
pub fn merge(dirs: &[std::path::PathBuf], out: &Path, partial: bool) -> Result<Merged, SweepError> {
    let err = |p: &Path, m: String| SweepError {
        path: p.to_path_buf(),
        message: m,
    };
    let config = shard_config(dirs)?;
    let (cells_header, cells) = shard_rows(dirs, "cells.csv")?;
    let cells_total = cells.iter().map(|r| r.0).collect::<BTreeSet<_>>().len();
    let all = SweepConfig::from_toml(&config)
        .map(|c| c.cells().len())
        .map_err(|e| err(&dirs[0].join("sweep.toml"), e.to_string()))?;
    let have: BTreeSet<usize> = cells.iter().map(|r| r.0).collect();
    let missing: Vec<usize> = (0..all).filter(|c| !have.contains(c)).take(10).collect();
    if !missing.is_empty() && !partial {
        let list: Vec<String> = missing.iter().map(|c| c.to_string()).collect();
        return Err(err(
            out,
            format!(
                "the shards hold {cells_total} of the config's {all} cells (missing cells {}{}): \
                 add the missing shards, or merge with --partial",
                list.join(", "),
                if all - cells_total > missing.len() {
                    ", ..."
                } else {
                    ""
                }
            ),
        ));
    }
    let (trials_header, trials) = shard_rows(dirs, "trials.csv")?;
    std::fs::create_dir_all(out).map_err(|e| err(out, e.to_string()))?;
    for (name, header, rows) in [
        ("cells.csv", cells_header, cells),
        ("trials.csv", trials_header, trials),
    ] {
        let mut text = header;
        text.push('\n');
        for (_, r) in rows {
            text.push_str(&r);
            text.push('\n');
        }
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| err(&p, e.to_string()))?;
    }
    let p = out.join("sweep.toml");
    std::fs::write(&p, &config).map_err(|e| err(&p, e.to_string()))?;
    Ok(Merged {
        cells: cells_total,
        config_cells: all,
        missing,
    })
}

/// The shards' common `sweep.toml`.
fn shard_config(dirs: &[std::path::PathBuf]) -> Result<String, SweepError> {
    let mut config: Option<String> = None;
    for d in dirs {
        let p = d.join("sweep.toml");
        let c = std::fs::read_to_string(&p).map_err(|e| SweepError {
            message: e.to_string(),
            path: p.clone(),
        })?;
        match &config {
            None => config = Some(c),
            Some(c0) if *c0 != c => {
                return Err(SweepError {
                    path: p,
                    message: "sweep config differs from the first shard's".into(),
                });
            }
            _ => {}
        }
    }
    Ok(config.unwrap_or_default())
}

/// One table of every shard: its common header, and its rows as (cell,
/// row) sorted by cell (stable, so a cell's methods and trials keep their
/// order), each cell's rows from the first shard that has it.
fn shard_rows(
    dirs: &[std::path::PathBuf],
    name: &str,
) -> Result<(String, Vec<(usize, String)>), SweepError> {
    let err = |p: &Path, m: String| SweepError {
        path: p.to_path_buf(),
        message: m,
    };
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, usize, String)> = Vec::new(); // (cell, shard, row)
    for (k, d) in dirs.iter().enumerate() {
        let p = d.join(name);
        let text = std::fs::read_to_string(&p).map_err(|e| err(&p, e.to_string()))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or_default().to_string();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(err(&p, "header differs from the first shard's".into()));
            }
            _ => {}
        }
        for l in lines {
            let cell = l
                .split(',')
                .next()
                .and_then(|c| c.parse().ok())
                .ok_or_else(|| err(&p, format!("bad row: {l}")))?;
            rows.push((cell, k, l.to_string()));
        }
    }
    let mut owner: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    for (cell, k, _) in &rows {
        owner.entry(*cell).or_insert(*k);
    }
    rows.retain(|(cell, k, _)| owner.get(cell) == Some(k));
    rows.sort_by_key(|(cell, _, _)| *cell);
    Ok((
        header.unwrap_or_default(),
        rows.into_iter().map(|(c, _, r)| (c, r)).collect(),
    ))
}

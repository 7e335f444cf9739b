//! `spinbench merge`: the folders of sweep shards joined into one, and its
//! report.

use std::path::PathBuf;

use super::error::{CliError, exit, fail};

/// `spinbench merge`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Shard folders (each from `sweep --shard I/N`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Merge even when the shards do not cover every cell of the config (the message
    /// says what is missing).
    #[arg(long)]
    partial: bool,
}

/// Joins sweep shard folders into `out` (with `partial`, even when cells
/// are missing).
pub fn run(a: &Args) -> Result<(), CliError> {
    let (dirs, out, partial) = (&a.dirs, a.out.as_path(), a.partial);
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
            Ok(())
        }
        Err(e) => fail(exit::INPUT, e),
    }
}

//! A sweep folder's report, written by itself: `report.html` and PNG copies
//! of its heatmaps from the folder's `cells.csv` and `sweep.toml`. The
//! report is the stage after the sweep; it reads the sweep's files, never
//! its code.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::measure::Tolerance;
use crate::tables;

/// A report that could not be written: the file and why.
#[derive(Debug)]
pub struct ReportError {
    /// The file involved.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for ReportError {}

/// The part of `sweep.toml` the report needs: what counted as correct.
#[derive(serde::Deserialize)]
struct Judged {
    #[serde(default)]
    correct: Tolerance,
}

/// Writes `report.html` from the folder's `cells.csv` and `sweep.toml`, and
/// PNG copies of its heatmaps under `heatmaps/` (one file per sticker
/// count, method and metric; see [`super::Figure::file_name`]).
///
/// # Errors
/// [`ReportError`] when the files cannot be read, parsed or written.
pub fn write(dir: &Path) -> Result<(), ReportError> {
    let fail = |path: PathBuf| {
        move |e: std::io::Error| ReportError {
            path,
            message: e.to_string(),
        }
    };
    let read = |n: &str| std::fs::read_to_string(dir.join(n)).map_err(fail(dir.join(n)));
    let (cells, config) = (read("cells.csv")?, read("sweep.toml")?);
    let rows = tables::read(&cells).map_err(|message| ReportError {
        path: dir.join("cells.csv"),
        message,
    })?;
    let tolerance = toml::from_str::<Judged>(&config)
        .map(|j| {
            format!(
                "{} % of |ω| and {}° of axis",
                100.0 * j.correct.omega_rel,
                j.correct.axis_deg
            )
        })
        .unwrap_or_else(|_| "the sweep's tolerance".into());
    let (page, figures) = super::page(&rows, &tolerance, &config);
    let html = dir.join("report.html");
    std::fs::write(&html, page.as_bytes()).map_err(fail(html.clone()))?;
    let maps = dir.join("heatmaps");
    std::fs::create_dir_all(&maps).map_err(fail(maps.clone()))?;
    let pngs: Vec<Result<Vec<u8>, String>> =
        figures.par_iter().map(|f| super::png(&f.svg)).collect();
    for (f, png) in figures.iter().zip(pngs) {
        let p = maps.join(f.file_name());
        let bytes = png.map_err(|message| ReportError {
            path: p.clone(),
            message,
        })?;
        std::fs::write(&p, &bytes).map_err(fail(p.clone()))?;
    }
    Ok(())
}

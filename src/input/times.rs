//! Frame numbers and times of a sequence: from the numbers in the file
//! names (frame numbers or nanosecond timestamps), from a timestamps file,
//! from the page of a TIFF stack, or from the position; with notes on gaps
//! for the user.
//!
//! The timestamps file is a CSV with a key column, `file` (the file's
//! name) or `frame` (the number in its name, or the page of a stack), a
//! `time_s` column, and optionally `x0_px,y0_px`: where the frame's pixel
//! (0, 0) lies in the full sensor frame, for sequences of crops, so that
//! centres come out in full-frame pixels.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One frame to read: its file (and page), number, time and crop origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The image file.
    pub path: PathBuf,
    /// The page of a TIFF stack (`None` for a one-image file).
    pub page: Option<u32>,
    /// Its frame number (from the name, the timestamps, or its position).
    pub number: u32,
    /// Its time, seconds from the recording's frame 0.
    pub time_s: f64,
    /// Where its pixel (0, 0) lies in the full frame, pixels (crops; `None`
    /// when not given).
    pub origin: Option<(f64, f64)>,
}

/// Where frame numbers and times come from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timing {
    /// A timestamps CSV (see the module docs).
    pub timestamps: Option<PathBuf>,
    /// The numbers in the file names are nanosecond timestamps.
    pub ns_names: bool,
}

/// One row of a timestamps file.
#[derive(Debug, Clone, Copy)]
struct Stamp {
    time_s: f64,
    origin: Option<(f64, f64)>,
}

/// A timestamps file: rows by key, and whether the key is the file name.
struct Stamps {
    path: PathBuf,
    by_file: bool,
    rows: HashMap<String, Stamp>,
}

impl Stamps {
    fn read(path: &Path) -> Result<Stamps, String> {
        let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
        let mut rdr = csv::Reader::from_path(path).map_err(|e| at(&e))?;
        let header = rdr.headers().map_err(|e| at(&e))?.clone();
        let col = |n: &str| header.iter().position(|h| h.trim() == n);
        let (key, by_file) = match (col("file"), col("frame")) {
            (Some(k), _) => (k, true),
            (None, Some(k)) => (k, false),
            _ => return Err(at(&"needs a column file or frame, and time_s")),
        };
        let tcol = col("time_s").ok_or_else(|| at(&"no column time_s"))?;
        let origin_cols = col("x0_px").zip(col("y0_px"));
        let mut rows = HashMap::new();
        for (line, r) in rdr.records().enumerate() {
            let r = r.map_err(|e| at(&e))?;
            let num = |c: usize, what: &str| {
                r.get(c)
                    .and_then(|x| x.trim().parse::<f64>().ok())
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| at(&format!("line {}: {what} is not a number", line + 2)))
            };
            let time_s = num(tcol, "time_s")?;
            let origin = match origin_cols {
                Some((x, y)) => Some((num(x, "x0_px")?, num(y, "y0_px")?)),
                None => None,
            };
            rows.insert(
                r.get(key).unwrap_or("").trim().to_string(),
                Stamp { time_s, origin },
            );
        }
        Ok(Stamps {
            path: path.to_path_buf(),
            by_file,
            rows,
        })
    }

    fn get(&self, file: &Path, number: Option<u64>) -> Result<Stamp, String> {
        let key = if self.by_file {
            super::file_name(file)
        } else {
            number.map(|n| n.to_string()).unwrap_or_default()
        };
        self.rows.get(&key).copied().ok_or_else(|| {
            let what = if self.by_file {
                file.display().to_string()
            } else {
                format!("frame {key} ({})", file.display())
            };
            format!("{}: no time for {what}", self.path.display())
        })
    }
}

/// Numbers and times for the files of a sequence: from the numbers in
/// their names (frame numbers, or nanosecond timestamps), from a
/// timestamps file, or, when the names carry no numbers, from their
/// position. Also returns notes for the user (numbering, gaps).
///
/// # Errors
/// A message for duplicate frame numbers, an unreadable or incomplete
/// timestamps file, `ns_names` with names that carry no number, and
/// numbers that do not increase with time.
pub fn plan_frames(
    files: &[PathBuf],
    fps: f64,
    t: &Timing,
) -> Result<(Vec<Planned>, Vec<String>), String> {
    let mut notes = Vec::new();
    let numbers: Option<Vec<u64>> = files.iter().map(|f| super::frame_number(f)).collect();
    if let Some(n) = &numbers {
        no_duplicates(files, n)?;
    }
    let planned = |path: &PathBuf, number: u64, time_s: f64, origin| Planned {
        path: path.clone(),
        page: None,
        number: number as u32,
        time_s,
        origin,
    };
    let plan: Vec<Planned> = match (&t.timestamps, t.ns_names, &numbers) {
        (Some(csv_path), _, _) => {
            let stamps = Stamps::read(csv_path)?;
            let mut out = Vec::new();
            for (i, f) in files.iter().enumerate() {
                let number = numbers.as_ref().map(|n| n[i]);
                let s = stamps.get(f, number)?;
                out.push(planned(f, number.unwrap_or(i as u64), s.time_s, s.origin));
            }
            out
        }
        (None, true, Some(n)) => {
            // Nanosecond timestamps: times from the first, and numbers of
            // frame periods, so dropped frames are gaps.
            let t0 = n[0];
            files
                .iter()
                .zip(n)
                .map(|(f, &k)| {
                    let time_s = (k.saturating_sub(t0)) as f64 * 1e-9;
                    planned(f, (time_s * fps).round() as u64, time_s, None)
                })
                .collect()
        }
        (None, true, None) => return Err("--names ns: some file names carry no number".into()),
        (None, _, Some(n)) if n.iter().all(|&k| k <= u32::MAX as u64) => files
            .iter()
            .zip(n)
            .map(|(f, &k)| planned(f, k, k as f64 / fps, None))
            .collect(),
        _ => {
            notes.push(
                "frames: file names carry no frame numbers; frames are numbered by position".into(),
            );
            files
                .iter()
                .enumerate()
                .map(|(i, f)| planned(f, i as u64, i as f64 / fps, None))
                .collect()
        }
    };
    finish(plan, notes)
}

/// Numbers and times for the `pages` pages of a TIFF stack: page k is
/// frame k, at k / fps or at the timestamps file's time for frame k.
///
/// # Errors
/// As [`plan_frames`]; a timestamps file keyed by file name cannot tell
/// pages apart and is refused.
pub fn plan_stack(
    path: &Path,
    pages: u32,
    fps: f64,
    t: &Timing,
) -> Result<(Vec<Planned>, Vec<String>), String> {
    let stamps = match &t.timestamps {
        Some(p) => {
            let s = Stamps::read(p)?;
            if s.by_file {
                return Err(format!(
                    "{}: a TIFF stack's pages are keyed by frame (page number), not file",
                    p.display()
                ));
            }
            Some(s)
        }
        None => None,
    };
    let mut plan = Vec::with_capacity(pages as usize);
    for k in 0..pages {
        let s = match &stamps {
            Some(s) => s.get(path, Some(k as u64))?,
            None => Stamp {
                time_s: k as f64 / fps,
                origin: None,
            },
        };
        plan.push(Planned {
            path: path.to_path_buf(),
            page: Some(k),
            number: k,
            time_s: s.time_s,
            origin: s.origin,
        });
    }
    finish(plan, vec![format!("frames: a TIFF stack of {pages} pages")])
}

fn no_duplicates(files: &[PathBuf], numbers: &[u64]) -> Result<(), String> {
    let mut seen = HashMap::new();
    for (f, k) in files.iter().zip(numbers) {
        if let Some(prev) = seen.insert(*k, f) {
            return Err(format!(
                "frame number {k} appears twice: {} and {}",
                prev.display(),
                f.display()
            ));
        }
    }
    Ok(())
}

/// Sorts a plan into time order, refuses numbers that do not increase with
/// time, and notes the gaps.
fn finish(
    mut plan: Vec<Planned>,
    mut notes: Vec<String>,
) -> Result<(Vec<Planned>, Vec<String>), String> {
    plan.sort_by(|a, b| a.time_s.total_cmp(&b.time_s).then(a.number.cmp(&b.number)));
    if plan.windows(2).any(|w| w[1].number <= w[0].number) {
        return Err(
            "frame numbers do not increase with time (check the names or the timestamps)".into(),
        );
    }
    let gaps: Vec<String> = plan
        .windows(2)
        .filter(|w| w[1].number > w[0].number + 1)
        .map(|w| {
            let at = match w[0].page {
                Some(p) => format!("page {p}"),
                None => super::file_name(&w[0].path),
            };
            format!("{} missing after {at}", w[1].number - w[0].number - 1)
        })
        .collect();
    if !gaps.is_empty() {
        let missing: u32 = plan.windows(2).map(|w| w[1].number - w[0].number - 1).sum();
        let shown: Vec<&str> = gaps.iter().take(3).map(String::as_str).collect();
        notes.push(format!(
            "frames: {missing} missing in {} gaps ({}{}); windows use the true intervals",
            gaps.len(),
            shown.join(", "),
            if gaps.len() > 3 { ", ..." } else { "" }
        ));
    }
    Ok((plan, notes))
}

//! Frame numbers and times of a sequence of files: from the numbers in
//! their names (frame numbers or nanosecond timestamps), from a timestamps
//! file, or from their position; with notes on gaps for the user.

use std::path::PathBuf;

/// One frame to read: its file, number and time.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The image file.
    pub path: PathBuf,
    /// Its frame number (from the name, the timestamps, or its position).
    pub number: u32,
    /// Its time, seconds from the recording's frame 0.
    pub time_s: f64,
}

/// Where frame numbers and times come from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timing {
    /// A CSV with columns `file,time_s` (or `frame,time_s`).
    pub timestamps: Option<PathBuf>,
    /// The numbers in the file names are nanosecond timestamps.
    pub ns_names: bool,
}

/// Numbers and times for the files of a sequence: from the numbers in
/// their names (frame numbers, or nanosecond timestamps), from a
/// timestamps file, or, when the names carry no numbers, from their
/// position. Also returns a note for the user about gaps.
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
    let name = |p: &PathBuf| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    // Duplicate numbers make the time of a frame ambiguous.
    if let Some(n) = &numbers {
        let mut seen = std::collections::HashMap::new();
        for (f, k) in files.iter().zip(n) {
            if let Some(prev) = seen.insert(*k, f) {
                return Err(format!(
                    "frame number {k} appears twice: {} and {}",
                    prev.display(),
                    f.display()
                ));
            }
        }
    }
    let mut plan: Vec<Planned> = match (&t.timestamps, t.ns_names, &numbers) {
        (Some(csv_path), _, _) => {
            let mut rdr = csv::Reader::from_path(csv_path)
                .map_err(|e| format!("{}: {e}", csv_path.display()))?;
            let header = rdr
                .headers()
                .map_err(|e| format!("{}: {e}", csv_path.display()))?
                .clone();
            let col = |n: &str| header.iter().position(|h| h.trim() == n);
            let (key, by_file) = match (col("file"), col("frame")) {
                (Some(k), _) => (k, true),
                (None, Some(k)) => (k, false),
                _ => {
                    return Err(format!(
                        "{}: needs a column file or frame, and time_s",
                        csv_path.display()
                    ));
                }
            };
            let tcol =
                col("time_s").ok_or_else(|| format!("{}: no column time_s", csv_path.display()))?;
            let mut times = std::collections::HashMap::new();
            for (line, r) in rdr.records().enumerate() {
                let r = r.map_err(|e| format!("{}: {e}", csv_path.display()))?;
                let tv: f64 = r
                    .get(tcol)
                    .and_then(|x| x.trim().parse().ok())
                    .filter(|x: &f64| x.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "{} line {}: time_s is not a number",
                            csv_path.display(),
                            line + 2
                        )
                    })?;
                times.insert(r.get(key).unwrap_or("").trim().to_string(), tv);
            }
            let mut out = Vec::new();
            for (i, f) in files.iter().enumerate() {
                let k = if by_file {
                    name(f)
                } else {
                    super::frame_number(f)
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                };
                let time_s = *times.get(&k).ok_or_else(|| {
                    format!("{}: no time for {}", csv_path.display(), f.display())
                })?;
                let number = numbers.as_ref().map_or(i as u64, |n| n[i]);
                out.push(Planned {
                    path: f.clone(),
                    number: number as u32,
                    time_s,
                });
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
                    Planned {
                        path: f.clone(),
                        number: (time_s * fps).round() as u32,
                        time_s,
                    }
                })
                .collect()
        }
        (None, true, None) => return Err("--names ns: some file names carry no number".into()),
        (None, _, Some(n)) if n.iter().all(|&k| k <= u32::MAX as u64) => files
            .iter()
            .zip(n)
            .map(|(f, &k)| Planned {
                path: f.clone(),
                number: k as u32,
                time_s: k as f64 / fps,
            })
            .collect(),
        _ => {
            notes.push(
                "frames: file names carry no frame numbers; frames are numbered by position".into(),
            );
            files
                .iter()
                .enumerate()
                .map(|(i, f)| Planned {
                    path: f.clone(),
                    number: i as u32,
                    time_s: i as f64 / fps,
                })
                .collect()
        }
    };
    // Read in time order; report gaps and out-of-order times.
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
            format!(
                "{} missing after {}",
                w[1].number - w[0].number - 1,
                name(&w[0].path)
            )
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

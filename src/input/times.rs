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
/// their names (frame numbers, or timestamps), from a timestamps file, or,
/// when the names carry no numbers, from their position. Also returns
/// notes for the user (numbering, gaps).
///
/// - With a timestamps file, the times and the order are the file's. The
///   frame numbers are the names' numbers when the file is keyed by them
///   (`frame`) and they are frame numbers; otherwise they count frame
///   periods at `fps` from the first time, so a dropped frame is a gap.
/// - With `ns_names`, the names' numbers are nanosecond timestamps
///   (numbers again count frame periods).
/// - Names whose numbers are too large for frame numbers (beyond 2^32, as
///   a camera's epoch timestamps are) are read as timestamps, their unit
///   (ms, µs or ns) the one that puts consecutive frames about one period
///   of `fps` apart, with a note; refused when none does.
///
/// # Errors
/// A message for duplicate frame numbers, an unreadable or incomplete
/// timestamps file, `ns_names` with names that carry no number, two frames
/// within one frame period of each other, timestamps whose unit cannot be
/// told, and numbers that do not increase with time.
pub fn plan_frames(
    files: &[PathBuf],
    fps: f64,
    t: &Timing,
) -> Result<(Vec<Planned>, Vec<String>), String> {
    let mut notes = Vec::new();
    let numbers: Option<Vec<u64>> = files.iter().map(|f| super::frame_number(f)).collect();
    let frame_numbers = numbers
        .as_ref()
        .filter(|n| !t.ns_names && n.iter().all(|&k| k <= u64::from(u32::MAX)));
    let plan: Vec<Planned> = match (&t.timestamps, t.ns_names, &numbers) {
        (Some(csv_path), _, _) => {
            let stamps = Stamps::read(csv_path)?;
            let mut times = Vec::with_capacity(files.len());
            for (i, f) in files.iter().enumerate() {
                times.push(stamps.get(f, numbers.as_ref().map(|n| n[i]))?);
            }
            match frame_numbers.filter(|_| !stamps.by_file) {
                Some(n) => {
                    no_duplicates(files, n)?;
                    (files.iter().zip(n).zip(&times))
                        .map(|((f, &k), s)| planned(f, k as u32, s.time_s, s.origin))
                        .collect()
                }
                None => by_time(files, &times, fps, "timestamps")?,
            }
        }
        (None, true, Some(n)) => by_time(files, &stamps_of(n, 1e9), fps, "--names ns")?,
        (None, true, None) => return Err("--names ns: some file names carry no number".into()),
        (None, false, Some(n)) if frame_numbers.is_some() => {
            no_duplicates(files, n)?;
            (files.iter().zip(n))
                .map(|(f, &k)| planned(f, k as u32, k as f64 / fps, None))
                .collect()
        }
        (None, false, Some(n)) => {
            let (unit, name) = timestamp_unit(n, fps)?;
            notes.push(format!(
                "frames: the numbers in the file names (up to {}) are too large for frame numbers; read as timestamps in {name} (--timestamps to give the times)",
                n.iter().max().copied().unwrap_or(0)
            ));
            by_time(files, &stamps_of(n, unit), fps, "the names' timestamps")?
        }
        (None, false, None) => {
            notes.push(
                "frames: file names carry no frame numbers; frames are numbered by position".into(),
            );
            files
                .iter()
                .enumerate()
                .map(|(i, f)| planned(f, i as u32, i as f64 / fps, None))
                .collect()
        }
    };
    finish(plan, notes)
}

/// A plan entry for a file.
fn planned(path: &Path, number: u32, time_s: f64, origin: Option<(f64, f64)>) -> Planned {
    Planned {
        path: path.to_path_buf(),
        page: None,
        number,
        time_s,
        origin,
    }
}

/// Timestamps `n` in `per_second` units as times from the first (the
/// smallest), s.
fn stamps_of(n: &[u64], per_second: f64) -> Vec<Stamp> {
    let t0 = n.iter().copied().min().unwrap_or(0);
    n.iter()
        .map(|&k| Stamp {
            time_s: (k - t0) as f64 / per_second,
            origin: None,
        })
        .collect()
}

/// The files at `times`, numbered by frame periods of `fps` from the
/// earliest (a dropped frame is a gap); refused when two fall within one
/// frame period (`what` names where the times came from).
fn by_time(
    files: &[PathBuf],
    times: &[Stamp],
    fps: f64,
    what: &str,
) -> Result<Vec<Planned>, String> {
    let t: Vec<f64> = times.iter().map(|s| s.time_s).collect();
    let numbers = number_by_time(&t, fps).map_err(|e| match e {
        Clash::Beyond(i) => format!(
            "{}: {what} put it {:.3} s after the first frame, beyond 2^32 frames at {fps} fps",
            files[i].display(),
            t[i] - t.iter().copied().fold(f64::INFINITY, f64::min)
        ),
        Clash::Same(i, j) => format!(
            "{} and {}: {what} put them within one frame period of each other at {fps} fps (a duplicate, or check --fps)",
            files[i].display(),
            files[j].display()
        ),
    })?;
    Ok((files.iter().zip(times).zip(numbers))
        .map(|((f, s), k)| planned(f, k, s.time_s, s.origin))
        .collect())
}

/// Why frames cannot be numbered by their times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clash {
    /// Frame `i` lies beyond 2^32 frame periods.
    Beyond(usize),
    /// Frames `i` and `j` round to one frame number.
    Same(usize, usize),
}

/// Frame numbers for `times` (s): frame periods of `fps` from the
/// earliest, rounded.
///
/// # Errors
/// The frames that cannot be numbered.
pub fn number_by_time(times: &[f64], fps: f64) -> Result<Vec<u32>, Clash> {
    let t0 = times.iter().copied().fold(f64::INFINITY, f64::min);
    let mut numbers = Vec::with_capacity(times.len());
    for (i, t) in times.iter().enumerate() {
        let k = ((t - t0) * fps).round();
        if !(0.0..=f64::from(u32::MAX)).contains(&k) {
            return Err(Clash::Beyond(i));
        }
        numbers.push(k as u32);
    }
    let mut order: Vec<usize> = (0..numbers.len()).collect();
    order.sort_by_key(|&i| numbers[i]);
    if let Some(w) = order.windows(2).find(|w| numbers[w[0]] == numbers[w[1]]) {
        return Err(Clash::Same(w[0].min(w[1]), w[0].max(w[1])));
    }
    Ok(numbers)
}

/// The unit of name timestamps `n` (counts per second, and its name): of
/// ms, µs and ns, the one whose median step between consecutive frames is
/// nearest one frame period at `fps`, within a factor of 3.
fn timestamp_unit(n: &[u64], fps: f64) -> Result<(f64, &'static str), String> {
    let mut sorted = n.to_vec();
    sorted.sort_unstable();
    let steps: Vec<f64> = sorted
        .windows(2)
        .map(|w| (w[1] - w[0]) as f64)
        .filter(|d| *d > 0.0)
        .collect();
    let step = crate::stats::median(&steps).ok_or_else(|| {
        "the numbers in the file names are too large for frame numbers and too few to tell their unit; give --timestamps or --names ns".to_string()
    })?;
    let best = [(1e3, "ms"), (1e6, "µs"), (1e9, "ns")]
        .into_iter()
        .map(|(u, name)| ((step * fps / u).ln().abs(), u, name))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .filter(|(off, _, _)| *off < 3f64.ln());
    match best {
        Some((_, u, name)) => Ok((u, name)),
        None => Err(format!(
            "the numbers in the file names are too large for frame numbers, and their median step {step} is not one frame period at {fps} fps in ms, µs or ns; give --timestamps or --names ns"
        )),
    }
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
pub(super) fn finish(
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

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use proptest::prelude::{ProptestConfig, any, prop_assert, prop_assert_eq, proptest};

    use super::{Timing, plan_frames};

    /// Numbers and times of a plan, for comparing plans.
    fn numbered(files: &[PathBuf], fps: f64, t: &Timing) -> Result<Vec<(u32, f64)>, String> {
        let (plan, _) = plan_frames(files, fps, t)?;
        Ok(plan.iter().map(|p| (p.number, p.time_s)).collect())
    }

    /// The recording of issue #27: files named by nanosecond timestamps
    /// with a timestamps file keyed by file measures as plainly numbered
    /// frames do, with the same gaps (frames 3 and 7 dropped); without the
    /// file, the names are read as ns timestamps by themselves.
    #[test]
    fn nanosecond_names_with_timestamps_plan_as_numbered_frames() {
        let d = tempfile::tempdir().unwrap();
        let fps = 1000.0;
        let kept: Vec<u64> = (0..12).filter(|k| *k != 3 && *k != 7).collect();
        let t0 = 1_700_000_000_000_000_000u64;
        let ns: Vec<PathBuf> = kept
            .iter()
            .map(|k| d.path().join(format!("{}.png", t0 + k * 1_000_000)))
            .collect();
        let mut csv = String::from("file,time_s\n");
        for (k, f) in kept.iter().zip(&ns) {
            csv += &format!(
                "{},{}\n",
                f.file_name().unwrap().to_string_lossy(),
                *k as f64 / fps
            );
        }
        let stamps = d.path().join("timestamps.csv");
        std::fs::write(&stamps, csv).unwrap();
        let plain: Vec<PathBuf> = kept
            .iter()
            .map(|k| d.path().join(format!("img{k:04}.png")))
            .collect();
        let want = numbered(&plain, fps, &Timing::default()).unwrap();
        assert_eq!(want[3], (4, 0.004));
        let with = Timing {
            timestamps: Some(stamps),
            ns_names: false,
        };
        assert_eq!(numbered(&ns, fps, &with).unwrap(), want);
        // --names ns beside --timestamps: the file's times still rule.
        let both = Timing {
            ns_names: true,
            ..with.clone()
        };
        assert_eq!(numbered(&ns, fps, &both).unwrap(), want);
        // The names alone: read as ns timestamps, with a note saying so.
        let (plan, notes) = plan_frames(&ns, fps, &Timing::default()).unwrap();
        let got: Vec<(u32, f64)> = plan.iter().map(|p| (p.number, p.time_s)).collect();
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.0, w.0);
            assert!((g.1 - w.1).abs() < 1e-12, "{g:?} {w:?}");
        }
        assert!(
            notes.iter().any(|n| n.contains("timestamps in ns")),
            "{notes:?}"
        );
        assert!(
            notes.iter().any(|n| n.contains("2 missing in 2 gaps")),
            "{notes:?}"
        );
    }

    proptest! {
        // Seeded (failures reproduce exactly); PROPTEST_CASES=N to fuzz longer.
        #![proptest_config(ProptestConfig {
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64),
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(27),
            ..ProptestConfig::default()
        })]
        /// Timestamped files, renamed at random, some dropped and some
        /// given twice (the same time under two names): the plan is the
        /// plainly numbered one, or, with a duplicate, refused with both
        /// names.
        #[test]
        fn renamed_dropped_and_duplicated_timestamped_files_plan_by_their_times(
            fps in 50.0f64..5000.0,
            kept in proptest::collection::btree_set(0u32..60, 3..40),
            seed in any::<u64>(),
            duplicate in proptest::option::of(0usize..40),
        ) {
            use rand::{Rng, SeedableRng, seq::SliceRandom};
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let d = tempfile::tempdir().unwrap();
            let kept: Vec<u32> = kept.into_iter().collect();
            // Names with no relation to the frames' order.
            let mut names: Vec<String> = (0..kept.len() + 1)
                .map(|i| format!("{:x}_{i}.png", rng.r#gen::<u32>()))
                .collect();
            names.shuffle(&mut rng);
            let mut rows: Vec<(String, f64)> = kept
                .iter()
                .zip(&names)
                .map(|(&k, n)| (n.clone(), f64::from(k) / fps))
                .collect();
            for r in rows.iter_mut() {
                r.1 += rng.gen_range(-0.2..0.2) / fps;
            }
            let dup = duplicate.filter(|&i| i < rows.len());
            if let Some(i) = dup {
                rows.push((names[kept.len()].clone(), rows[i].1));
            }
            let mut csv = String::from("file,time_s\n");
            for (n, t) in &rows {
                csv += &format!("{n},{t}\n");
            }
            let stamps = d.path().join("timestamps.csv");
            std::fs::write(&stamps, csv).unwrap();
            let files: Vec<PathBuf> = rows.iter().map(|(n, _)| d.path().join(n)).collect();
            let t = Timing { timestamps: Some(stamps), ns_names: false };
            let got = numbered(&files, fps, &t);
            match dup {
                Some(_) => {
                    let e = got.unwrap_err();
                    prop_assert!(e.contains("within one frame period"), "{}", e);
                }
                None => {
                    let first = kept[0];
                    let got = got.unwrap();
                    let numbers: Vec<u32> = got.iter().map(|g| g.0).collect();
                    let want: Vec<u32> = kept.iter().map(|k| k - first).collect();
                    prop_assert_eq!(numbers, want);
                    prop_assert!(got.windows(2).all(|w| w[1].1 > w[0].1));
                }
            }
        }
    }
}

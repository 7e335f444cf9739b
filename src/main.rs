//! The `spinbench` command line. The only code that prints or exits.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use spinbench::frame::Frame;
use spinbench::measure::lift::Lifter;
use spinbench::measure::markers::Marker;
use spinbench::measure::stickers::ColorRule;
use spinbench::measure::{CSV_HEADER, MeasureOptions, Measurer, Method};
use spinbench::scene::Scene;
use spinbench::sweep::compare::{median, verify};

/// Exit codes (also listed in `--help` and the README).
mod exit {
    /// Bad command-line usage (clap's own code), or a flag out of range.
    pub const USAGE: u8 = 2;
    /// A scene file is unreadable or invalid.
    pub const SCENE: u8 = 3;
    /// Input frames unreadable, truncated, of mixed sizes, or an empty folder.
    pub const INPUT: u8 = 4;
    /// Output could not be written.
    pub const OUTPUT: u8 = 5;
    /// `verify`: the scene's tolerance was exceeded.
    pub const TOLERANCE: u8 = 6;
    /// `measure`: no window of any sphere gave omega (rows written stay written).
    pub const NO_OMEGA: u8 = 7;
    /// A bug in spinbench (an internal panic), reported in one line.
    pub const INTERNAL: i32 = 70;
}

const EXIT_HELP: &str = "Exit codes: 0 success; 2 usage error or flag out of range; 3 bad scene file; \
4 unreadable input frames (missing, truncated, mixed sizes or bit depths, empty folder); 5 output not writable; \
6 verify tolerance exceeded; 7 measure gave no omega in any window (its rows are written); \
70 internal error (a bug: please report it).";

/// The embedded default scene (the paper's calibration rig).
const DEFAULT_SCENE: &str = include_str!("../scenes/calibration_motor.toml");

#[derive(Parser)]
#[command(
    name = "spinbench",
    version,
    about = "Validate and tune image-based 3D angular velocity measurement of spheres (Lin & Yang)",
    after_help = EXIT_HELP
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct MethodArgs {
    /// Estimator: paper (Lin & Yang eq. 1-2), tls, rigid or auto.
    #[arg(long, default_value = "auto", value_parser = ["paper", "tls", "rigid", "auto"])]
    method: String,
    /// Frames per window (the paper uses up to 5).
    #[arg(long, default_value_t = 5)]
    window: usize,
    /// Sticker pixel rule: surface (departure from the sphere's own surface, learned from the
    /// frames), chroma (fixed tolerance about the named colour) or index (the paper's
    /// R > G + C, R > B + C).
    #[arg(long, default_value = "surface", value_parser = ["surface", "chroma", "index"])]
    rule: String,
    /// Threshold C of the paper's index rule, 8-bit units.
    #[arg(long, default_value_t = 40.0)]
    index_c: f32,
    /// Sphere radius range in pixels, MIN:MAX (default 8 to half the short side).
    #[arg(long, value_name = "MIN:MAX")]
    radius_px: Option<String>,
    /// Pinhole focal length in pixels (focal length / pixel pitch): exact
    /// back-projection instead of the paper's orthographic lift.
    #[arg(long)]
    focal_px: Option<f64>,
    /// Circle detector: gradient (fast, default) or paper (full (a, b, r) votes).
    #[arg(long, default_value = "gradient", value_parser = ["gradient", "paper"])]
    hough: String,
}

#[derive(clap::Args)]
struct TimingArgs {
    /// Exact frame times: a CSV with columns file,time_s (or frame,time_s, frame being the
    /// number in the file name), for dropped frames and uneven strobes.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "names")]
    timestamps: Option<PathBuf>,
    /// What the number in the file names is: frame (default: img0010.png is frame 10, at
    /// 10 / fps s) or ns (a timestamp in nanoseconds, as some cameras and SpinDOE name files).
    #[arg(long, default_value = "frame", value_parser = ["frame", "ns"])]
    names: String,
    /// Bits the camera records (8-16); default: the file's depth, or for 16-bit files the
    /// 10, 12 or 14 bits that hold the first frame's largest sample.
    #[arg(long, value_parser = clap::value_parser!(u8).range(8..=16))]
    bit_depth: Option<u8>,
    /// Print the frames that would be read, with their numbers and times, and exit.
    #[arg(long)]
    dry_run: bool,
}

/// One frame to read: its file, number and time.
struct Planned {
    path: PathBuf,
    number: u32,
    time_s: f64,
}

/// Numbers and times for the files of a sequence: from the numbers in
/// their names (frame numbers, or nanosecond timestamps), from a
/// timestamps file, or, when the names carry no numbers, from their
/// position. Also returns a note for the user about gaps.
fn plan_frames(
    files: &[PathBuf],
    fps: f64,
    t: &TimingArgs,
) -> Result<(Vec<Planned>, Vec<String>), String> {
    let mut notes = Vec::new();
    let numbers: Option<Vec<u64>> = files
        .iter()
        .map(|f| spinbench::input::frame_number(f))
        .collect();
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
    let mut plan: Vec<Planned> = match (&t.timestamps, t.names.as_str(), &numbers) {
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
                    spinbench::input::frame_number(f)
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
        (None, "ns", Some(n)) => {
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
        (None, "ns", None) => return Err("--names ns: some file names carry no number".into()),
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

#[derive(Subcommand)]
enum Command {
    /// Render a scene to frames plus exact ground truth (default: the embedded calibration scene).
    Render {
        /// Scene file (TOML); omit for the embedded calibration_motor scene.
        scene: Option<PathBuf>,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Render only the first N frames.
        #[arg(long)]
        frames: Option<u32>,
    },
    /// Measure omega per sphere per window on a real (or rendered) image sequence.
    Measure {
        /// A folder of frames (natural order, non-images skipped) or image files.
        #[arg(required = true)]
        frames: Vec<PathBuf>,
        /// Frame rate of the recording, frames per second.
        #[arg(long)]
        fps: f64,
        /// What the marks look like: auto (learned from the first frames), dark, bright, a
        /// colour (red, orange, yellow, green, cyan, blue, magenta) or R,G,B (0-255); repeat
        /// for several kinds on one ball.
        #[arg(
            long = "markers",
            visible_alias = "sticker-color",
            default_value = "auto"
        )]
        sticker_color: Vec<String>,
        #[command(flatten)]
        method: MethodArgs,
        /// Output CSV (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write each frame annotated with circles, sticker centres and the axis.
        #[arg(long)]
        overlay: Option<PathBuf>,
        #[command(flatten)]
        timing: TimingArgs,
    },
    /// Sweep axis angle, speed, sticker count and size, noise, radius, window
    /// and method; write trials.csv and cells.csv (default: the embedded sweep).
    Sweep {
        /// Sweep config (TOML); omit for the embedded default.
        config: Option<PathBuf>,
        /// Output folder (created if missing; an existing run is resumed).
        #[arg(long, default_value = "sweep_out")]
        out: PathBuf,
        /// The small embedded quick sweep instead of the default.
        #[arg(long, conflicts_with = "config")]
        quick: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run one slice of the cells, I/N (0-based), e.g. for a Slurm array.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
    },
    /// Which sticker count and size to glue on for a rig (a focused sweep).
    Advise {
        /// Sphere diameter, mm.
        #[arg(long)]
        sphere_diameter_mm: f64,
        /// Image scale, pixels per mm.
        #[arg(long)]
        px_per_mm: f64,
        /// Frame rate, frames per second.
        #[arg(long)]
        fps: f64,
        /// Fastest expected spin, rpm.
        #[arg(long)]
        max_rpm: f64,
        /// Read noise sigma, 8-bit DN.
        #[arg(long, default_value_t = 2.0)]
        noise: f64,
        /// Axis angles from the optical axis: any, or MIN:MAX degrees.
        #[arg(long, default_value = "any")]
        axis: String,
        /// Trials per cell.
        #[arg(long, default_value_t = 8)]
        trials: u32,
    },
    /// Join the folders of sweep shards into one.
    Merge {
        /// Shard folders (each from `sweep --shard I/N`).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a scene in memory, measure it and compare with the truth.
    Verify {
        /// Scene file (TOML); omit for the embedded calibration_motor scene.
        scene: Option<PathBuf>,
        /// What the marks look like, as for measure (default: the scene's sticker colours).
        #[arg(long = "markers", visible_alias = "sticker-color")]
        sticker_color: Vec<String>,
        #[command(flatten)]
        method: MethodArgs,
    },
}

fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{what} [{{bar:40}}] {{pos}}/{{len}} ({{eta}} left)"
    )) {
        pb.set_style(style);
    }
    pb
}

fn fail(code: u8, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(code)
}

fn parse_markers(words: &[String]) -> Result<Vec<Marker>, String> {
    words.iter().map(|w| Marker::parse(w)).collect()
}

fn options(fps: f64, m: &MethodArgs, markers: Vec<Marker>) -> Result<MeasureOptions, String> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("--fps must be > 0, got {fps}"));
    }
    if m.window < 2 {
        return Err(format!("--window must be >= 2, got {}", m.window));
    }
    let mut o = MeasureOptions::new(fps);
    o.window = m.window;
    o.method = Method::parse(&m.method).ok_or_else(|| format!("unknown --method {}", m.method))?;
    if m.rule != "surface" && !markers.iter().any(|k| matches!(k, Marker::Color(_))) {
        return Err(format!(
            "--rule {} needs a marker colour (red, ..., or R,G,B); dark, bright and auto need --rule surface",
            m.rule
        ));
    }
    o.stickers.markers = markers;
    match m.rule.as_str() {
        "index" => o.stickers.rule = ColorRule::Index { c: m.index_c },
        "chroma" => {
            o.stickers.rule = ColorRule::Chroma {
                tolerance: 0.12,
                min_sum: 30.0,
            }
        }
        _ => {}
    }
    if let Some(r) = &m.radius_px {
        let parts: Vec<f64> = r
            .split(':')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("--radius-px {r}: expected MIN:MAX in pixels"))?;
        if parts.len() != 2 || !(parts[0] > 0.0 && parts[1] >= parts[0]) {
            return Err(format!("--radius-px {r}: expected 0 < MIN <= MAX"));
        }
        o.sphere.radius_px = Some((parts[0], parts[1]));
    }
    if m.hough == "paper" {
        o.sphere.method = spinbench::measure::sphere::HoughMethod::Paper;
    }
    if let Some(f) = m.focal_px {
        if !(f.is_finite() && f > 0.0) {
            return Err(format!("--focal-px must be > 0, got {f}"));
        }
        // The principal point is set per frame size below.
        o.lifter = Lifter::Pinhole {
            focal_px: f,
            cx: f64::NAN,
            cy: f64::NAN,
        };
    }
    Ok(o)
}

fn load_scene(path: &Option<PathBuf>) -> Result<Scene, String> {
    match path {
        Some(p) => Scene::load(p).map_err(|e| e.to_string()),
        None => {
            Scene::from_toml(DEFAULT_SCENE, Some("calibration_motor")).map_err(|e| e.to_string())
        }
    }
}

fn run_measure(
    frames: &[PathBuf],
    fps: f64,
    colors: &[String],
    m: &MethodArgs,
    out: &Option<PathBuf>,
    overlay: &Option<PathBuf>,
    timing: &TimingArgs,
) -> ExitCode {
    let targets = match parse_markers(colors) {
        Ok(t) => t,
        Err(e) => return fail(exit::USAGE, e),
    };
    let mut opts = match options(fps, m, targets) {
        Ok(o) => o,
        Err(e) => return fail(exit::USAGE, e),
    };
    let files = match spinbench::input::list_frames(frames) {
        Ok(f) => f,
        Err(e) => return fail(exit::INPUT, e),
    };
    let skipped = spinbench::input::skipped_files(frames);
    let mut skipped_note = None;
    if !skipped.is_empty() {
        let names: Vec<String> = skipped
            .iter()
            .take(4)
            .map(|p| {
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
            })
            .collect();
        skipped_note = Some(format!(
            "frames: skipped {} files that are not images ({}{})",
            skipped.len(),
            names.join(", "),
            if skipped.len() > 4 { ", ..." } else { "" }
        ));
    }
    let (plan, mut notes) = match plan_frames(&files, fps, timing) {
        Ok(p) => p,
        Err(e) => return fail(exit::INPUT, e),
    };
    notes.splice(0..0, skipped_note);
    if timing.dry_run {
        for n in &notes {
            eprintln!("{n}");
        }
        println!("frame,time_s,file");
        for p in &plan {
            println!("{},{:.9},{}", p.number, p.time_s, p.path.display());
        }
        return ExitCode::SUCCESS;
    }
    opts.frame_times = true;
    opts.white_level = timing.bit_depth.map(|b| ((1u32 << b) - 1) as u16);
    if let Some(dir) = overlay
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        return fail(exit::OUTPUT, format!("{}: {e}", dir.display()));
    }
    let mut sink: Box<dyn Write> = match out {
        Some(p) => match File::create(p) {
            Ok(f) => Box::new(BufWriter::new(f)),
            Err(e) => return fail(exit::OUTPUT, format!("{}: {e}", p.display())),
        },
        None => Box::new(BufWriter::new(std::io::stdout())),
    };
    let write_err = |e: std::io::Error| {
        // A closed standard output (`measure ... | head`) is the reader's
        // choice, not an error.
        if out.is_none() && e.kind() == std::io::ErrorKind::BrokenPipe {
            return ExitCode::SUCCESS;
        }
        let name = out
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "stdout".into());
        fail(exit::OUTPUT, format!("{name}: {e}"))
    };
    if let Err(e) = writeln!(sink, "{CSV_HEADER}").and_then(|_| sink.flush()) {
        return write_err(e);
    }
    // (What was skipped and the gaps, once the output is known writable.)
    for n in &notes {
        eprintln!("{n}");
    }
    let pb = progress_bar(plan.len() as u64, "measure");
    if out.is_none() || plan.len() < 50 {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut measurer: Option<Measurer> = None;
    let mut tally = Tally::default();
    for (i, planned) in plan.iter().enumerate() {
        let path = &planned.path;
        let frame = match Frame::load(path, planned.number, planned.time_s) {
            Ok(f) => f,
            Err(e) => {
                pb.finish_and_clear();
                return fail(exit::INPUT, e);
            }
        };
        if measurer.is_none() {
            if let Lifter::Pinhole { focal_px, .. } = opts.lifter {
                let (cx, cy) = spinbench::geom::principal_point(frame.width, frame.height);
                opts.lifter = Lifter::Pinhole { focal_px, cx, cy };
            }
            measurer = match Measurer::new(opts.clone()) {
                Ok(m) => Some(m),
                Err(e) => return fail(exit::USAGE, e),
            };
        }
        let Some(m) = measurer.as_mut() else { continue };
        let rows = match m.push(&frame) {
            Ok(r) => r,
            Err(e) => {
                pb.finish_and_clear();
                return fail(exit::INPUT, format!("{}: {e}", path.display()));
            }
        };
        if let Some(dir) = overlay {
            let name = path
                .file_stem()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| format!("{i:05}"));
            if let Err(e) = spinbench::overlay::save(
                &frame,
                &m.latest(),
                &dir.join(format!("{name}_overlay.png")),
            ) {
                pb.finish_and_clear();
                return fail(exit::OUTPUT, e);
            }
        }
        // Each row is written and flushed as soon as it exists.
        for r in rows {
            tally.add(&r);
            if let Err(e) = writeln!(sink, "{}", r.csv_row()).and_then(|_| sink.flush()) {
                return write_err(e);
            }
        }
        pb.inc(1);
    }
    if let Some(m) = &measurer {
        for r in m.finish() {
            tally.add(&r);
            if let Err(e) = writeln!(sink, "{}", r.csv_row()).and_then(|_| sink.flush()) {
                return write_err(e);
            }
        }
    }
    pb.finish_and_clear();
    if let Some(m) = &measurer {
        if let Some((w, true)) = m.white_level() {
            let bits = 32 - (w as u32).leading_zeros();
            eprintln!(
                "frames: 16-bit files holding {bits}-bit data (largest sample of the first frame <= {w}); \
                 read as {bits}-bit (--bit-depth to say otherwise)"
            );
        }
        let learned = m.markers_learned();
        if !learned.is_empty() {
            let mut kinds: Vec<&str> = learned.iter().map(|(_, d)| d.as_str()).collect();
            kinds.dedup();
            let per = m
                .stickers_per_frame()
                .map(|(lo, hi)| format!(", {lo}-{hi} blobs per sphere and frame"))
                .unwrap_or_default();
            eprintln!("markers: {}{per}", kinds.join("; "));
        }
    }
    eprintln!("{}", tally.summary(plan.len()));
    if tally.ok == 0 {
        return ExitCode::from(exit::NO_OMEGA);
    }
    ExitCode::SUCCESS
}

/// Rows of a measurement counted by outcome, for the closing stderr line.
#[derive(Default)]
struct Tally {
    spheres: std::collections::BTreeSet<usize>,
    ok: usize,
    failed: std::collections::BTreeMap<&'static str, usize>,
}

impl Tally {
    fn add(&mut self, r: &spinbench::measure::WindowResult) {
        if let Some(s) = r.sphere {
            self.spheres.insert(s);
        }
        match &r.outcome {
            Ok(_) => self.ok += 1,
            Err(f) => *self.failed.entry(f.name()).or_default() += 1,
        }
    }

    fn summary(&self, frames: usize) -> String {
        let failed: usize = self.failed.values().sum();
        let mut by: Vec<(&&str, &usize)> = self.failed.iter().collect();
        by.sort_by(|a, b| b.1.cmp(a.1));
        let reasons: Vec<String> = by.iter().map(|(k, v)| format!("{k} {v}")).collect();
        format!(
            "measured {frames} frames: {} spheres, {} windows ok, {failed} failed{}",
            self.spheres.len(),
            self.ok,
            if reasons.is_empty() {
                String::new()
            } else {
                format!(" ({})", reasons.join(", "))
            }
        )
    }
}

fn run_verify(scene: &Option<PathBuf>, colors: &[String], m: &MethodArgs) -> ExitCode {
    let scene = match load_scene(scene) {
        Ok(s) => s,
        Err(e) => return fail(exit::SCENE, e),
    };
    let mut targets = match parse_markers(colors) {
        Ok(t) => t,
        Err(e) => return fail(exit::USAGE, e),
    };
    if targets.is_empty() {
        // The experimentalist knows the colours glued on: take the scene's.
        for s in &scene.spheres {
            for k in &s.stickers {
                let c = Marker::from_rgb([
                    (k.color.x * 255.0) as f32,
                    (k.color.y * 255.0) as f32,
                    (k.color.z * 255.0) as f32,
                ]);
                if !targets.contains(&c) {
                    targets.push(c);
                }
            }
        }
    }
    let mut opts = match options(scene.camera.fps, m, targets) {
        Ok(o) => o,
        Err(e) => return fail(exit::USAGE, e),
    };
    // The rig's intrinsics are known to the experimentalist: a pinhole scene
    // is lifted by exact back-projection unless --focal-px says otherwise.
    let (cx, cy) = spinbench::geom::principal_point(scene.camera.width, scene.camera.height);
    match (opts.lifter, scene.camera.projection) {
        (Lifter::Pinhole { focal_px, .. }, _) => opts.lifter = Lifter::Pinhole { focal_px, cx, cy },
        (
            Lifter::Orthographic,
            spinbench::scene::Projection::Perspective {
                focal_length_mm,
                pixel_pitch_mm,
            },
        ) => {
            opts.lifter = Lifter::Pinhole {
                focal_px: focal_length_mm / pixel_pitch_mm,
                cx,
                cy,
            }
        }
        _ => {}
    }
    let pb = progress_bar(scene.camera.frames as u64, "verify");
    let compared = match verify(&scene, opts, |d, _| pb.set_position(d as u64)) {
        Ok(c) => c,
        Err(e) => return fail(exit::USAGE, e),
    };
    pb.finish_and_clear();
    println!(
        "scene {} ({} frames, method {}): tolerance |omega| {:.2} %, axis {:.2} deg",
        scene.name,
        scene.camera.frames,
        m.method,
        100.0 * scene.tolerance.omega_rel,
        scene.tolerance.axis_rad.to_degrees()
    );
    println!(
        "sphere  windows  ok  median|w|err%  worst|w|err%  median_axis_deg  worst_axis_deg  failures"
    );
    let mut pass = true;
    for k in 0..scene.spheres.len() {
        let mine: Vec<_> = compared
            .iter()
            .filter(|c| c.truth_sphere == Some(k))
            .cloned()
            .collect();
        let speed: Vec<f64> = mine
            .iter()
            .filter_map(|c| c.speed_error.map(f64::abs))
            .collect();
        let axis: Vec<f64> = mine
            .iter()
            .filter_map(|c| c.axis_error.map(f64::to_degrees))
            .collect();
        let fails = spinbench::sweep::compare::failure_counts(&mine);
        let worst = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
        let (ms, ma) = (median(&speed), median(&axis));
        let ok = matches!((ms, ma), (Some(s), Some(a)) if s <= scene.tolerance.omega_rel && a <= scene.tolerance.axis_rad.to_degrees());
        pass &= ok;
        println!(
            "{k:>6}  {:>7}  {:>2}  {:>13}  {:>12}  {:>15}  {:>14}  {}",
            mine.len(),
            speed.len(),
            ms.map(|x| format!("{:.3}", 100.0 * x))
                .unwrap_or_else(|| "-".into()),
            if speed.is_empty() {
                "-".into()
            } else {
                format!("{:.3}", 100.0 * worst(&speed))
            },
            ma.map(|x| format!("{x:.3}")).unwrap_or_else(|| "-".into()),
            if axis.is_empty() {
                "-".into()
            } else {
                format!("{:.3}", worst(&axis))
            },
            if fails.is_empty() {
                "-".to_string()
            } else {
                fails
                    .iter()
                    .map(|(n, c)| format!("{n}:{c}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            }
        );
    }
    if pass {
        println!("PASS");
        ExitCode::SUCCESS
    } else {
        println!("FAIL: tolerance exceeded (or no successful window) for at least one sphere");
        ExitCode::from(exit::TOLERANCE)
    }
}

fn run_sweep(
    config: &Option<PathBuf>,
    out: &std::path::Path,
    quick: bool,
    threads: Option<usize>,
    shard: &Option<String>,
) -> ExitCode {
    use spinbench::sweep::{
        QUICK_SWEEP, Shard,
        grid::{DEFAULT_SWEEP, SweepConfig},
    };
    let text = match (config, quick) {
        (Some(p), _) => match std::fs::read_to_string(p) {
            Ok(t) => t,
            Err(e) => return fail(exit::SCENE, format!("{}: {e}", p.display())),
        },
        (None, true) => QUICK_SWEEP.to_string(),
        (None, false) => DEFAULT_SWEEP.to_string(),
    };
    let name = config
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<embedded sweep>".into());
    let cfg = match SweepConfig::from_toml(&text) {
        Ok(c) => c,
        Err(e) => return fail(exit::SCENE, format!("{name}: {e}")),
    };
    let shard = match shard {
        None => Shard { index: 0, count: 1 },
        Some(s) => {
            let parts: Vec<usize> = s.split('/').filter_map(|x| x.trim().parse().ok()).collect();
            match parts.as_slice() {
                [i, n] if *n >= 1 && i < n => Shard {
                    index: *i,
                    count: *n,
                },
                _ => {
                    return fail(
                        exit::USAGE,
                        format!("--shard {s}: expected I/N with 0 <= I < N"),
                    );
                }
            }
        }
    };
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
    match result {
        Ok(()) => {
            println!(
                "sweep of {} cells x {} trials x {} methods written to {} in {:.1} s",
                cfg.cells().len(),
                cfg.trials,
                cfg.methods.len(),
                out.display(),
                start.elapsed().as_secs_f64()
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(exit::OUTPUT, e),
    }
}

fn run_advise(
    diameter_mm: f64,
    px_per_mm: f64,
    fps: f64,
    max_rpm: f64,
    noise_dn: f64,
    axis: &str,
    trials: u32,
) -> ExitCode {
    use spinbench::sweep::advise::{Rig, advise, check};
    let polar_deg = if axis == "any" {
        (0.0, 90.0)
    } else {
        let v: Vec<f64> = axis
            .split(':')
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        match v.as_slice() {
            [a, b] => (*a, *b),
            _ => {
                return fail(
                    exit::USAGE,
                    format!("--axis {axis}: expected any or MIN:MAX"),
                );
            }
        }
    };
    let rig = Rig {
        diameter_mm,
        px_per_mm,
        fps,
        max_rpm,
        noise_dn,
        polar_deg,
        trials: trials.max(1),
    };
    if let Err(e) = check(&rig) {
        return fail(exit::USAGE, e);
    }
    let a = advise(&rig, 0.95, 0.01);
    println!(
        "rig: {diameter_mm} mm sphere at {px_per_mm} px/mm (radius {:.1} px), {fps} fps, up to {max_rpm} rpm ({:.2} deg/frame), noise {noise_dn} DN, axis {:.0}-{:.0} deg",
        diameter_mm * px_per_mm / 2.0,
        a.speeds_deg_per_frame.last().copied().unwrap_or(0.0),
        polar_deg.0,
        polar_deg.1
    );
    println!("stickers  diameter_mm  success  median_err  p90_err");
    for s in &a.setups {
        let pct = |x: Option<f64>| {
            x.map(|v| format!("{:.2}%", 100.0 * v))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{:>8}  {:>11.2}  {:>6.0}%  {:>10}  {:>7}",
            s.count,
            s.diameter_mm,
            100.0 * s.success,
            pct(s.median_error),
            pct(s.p90_error)
        );
    }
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
        }
        Err(why) => println!("recommendation: none. {why}"),
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    // A panic is a bug, never the input's fault: one line naming it as such
    // (rows already written are complete, each is flushed as it is made).
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("spinbench: internal error (a bug, please report it): {msg}{at}");
        std::process::exit(exit::INTERNAL);
    }));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { exit::USAGE } else { 0 });
        }
    };
    match cli.command {
        Command::Render { scene, out, frames } => {
            let mut scene = match load_scene(&scene) {
                Ok(s) => s,
                Err(e) => return fail(exit::SCENE, e),
            };
            if let Some(n) = frames {
                scene.camera.frames = n.clamp(1, scene.camera.frames);
            }
            let pb = progress_bar(scene.camera.frames as u64, "render");
            let result = spinbench::sequence::write_sequence(&scene, &out, |done, _| {
                pb.set_position(done as u64)
            });
            pb.finish_and_clear();
            match result {
                Ok(()) => {
                    println!(
                        "wrote {} frames, truth.csv, stickers.csv and scene.toml to {}",
                        scene.camera.frames,
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => fail(exit::OUTPUT, e),
            }
        }
        Command::Measure {
            frames,
            fps,
            sticker_color,
            method,
            out,
            overlay,
            timing,
        } => run_measure(
            &frames,
            fps,
            &sticker_color,
            &method,
            &out,
            &overlay,
            &timing,
        ),
        Command::Verify {
            scene,
            sticker_color,
            method,
        } => run_verify(&scene, &sticker_color, &method),
        Command::Sweep {
            config,
            out,
            quick,
            threads,
            shard,
        } => run_sweep(&config, &out, quick, threads, &shard),
        Command::Advise {
            sphere_diameter_mm,
            px_per_mm,
            fps,
            max_rpm,
            noise,
            axis,
            trials,
        } => run_advise(
            sphere_diameter_mm,
            px_per_mm,
            fps,
            max_rpm,
            noise,
            &axis,
            trials,
        ),
        Command::Merge { dirs, out } => match spinbench::sweep::merge(&dirs, &out) {
            Ok(n) => {
                println!(
                    "merged {} shards ({n} cells) into {}",
                    dirs.len(),
                    out.display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => fail(exit::INPUT, e),
        },
    }
}

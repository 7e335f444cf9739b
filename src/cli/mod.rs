//! The `spinbench` command line: arguments, one file per command, and the
//! few helpers they share. The only code that prints or exits; every
//! judgement (marker words, lift choice, frame times, verdicts) is a
//! library function.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use spinbench::measure::markers::Marker;
use spinbench::measure::stickers::ColorRule;
use spinbench::measure::{MeasureOptions, Method};
use spinbench::scene::Scene;

mod layout;
mod measure;
mod render;
mod sweep;
mod verify;

/// Exit codes (also listed in `--help` and the README).
pub mod exit {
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
const DEFAULT_SCENE: &str = include_str!("../../scenes/calibration_motor.toml");

#[derive(Parser)]
#[command(
    name = "spinbench",
    version,
    about = "Validate and tune image-based 3D angular velocity measurement of spheres (Lin & Yang)",
    after_help = EXIT_HELP
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(clap::Args)]
pub struct MethodArgs {
    /// Estimator: paper (Lin & Yang eq. 1-2), tls, rigid, auto, or layout (absolute
    /// orientation per frame against --layout; given a layout, measure uses it whatever
    /// the method).
    #[arg(long, default_value = "auto", value_parser = ["paper", "tls", "rigid", "auto", "layout"])]
    pub method: String,
    /// Frames per window (the paper uses up to 5).
    #[arg(long, default_value_t = 5)]
    pub window: usize,
    /// The error an answer may have, as |omega| and axis: a window whose 95 % interval
    /// reaches past it is written with status `uncertain` (its value and standard errors
    /// still given); `none` writes every answer as ok.
    #[arg(long, default_value = "10%,10deg", value_name = "P%,Ddeg")]
    pub tolerance: String,
    /// Sticker pixel rule: surface (departure from the sphere's own surface, learned from the
    /// frames), chroma (fixed tolerance about the named colour) or index (the paper's
    /// R > G + C, R > B + C).
    #[arg(long, default_value = "surface", value_parser = ["surface", "chroma", "index"])]
    pub rule: String,
    /// Threshold C of the paper's index rule, 8-bit units.
    #[arg(long, default_value_t = 40.0)]
    pub index_c: f32,
    /// Sphere radius range in pixels, MIN:MAX (default 8 to half the short side).
    #[arg(long, value_name = "MIN:MAX")]
    #[arg(value_parser = parse_radius_range)]
    pub radius_px: Option<(f64, f64)>,
    /// Pinhole focal length in pixels (focal length / pixel pitch): exact
    /// back-projection instead of the paper's orthographic lift.
    /// Without it (and without --lens-mm), `measure` estimates the focal
    /// length from the frames (the ball's turns, the marks' rigidity) and
    /// says so.
    #[arg(long, conflicts_with_all = ["lens_mm", "telecentric"])]
    pub focal_px: Option<f64>,
    /// The lens's focal length in mm (with --pixel-um, the sensor's pixel
    /// pitch): the same as --focal-px LENS_MM / PIXEL_UM * 1000.
    #[arg(long, requires = "pixel_um", conflicts_with = "telecentric")]
    pub lens_mm: Option<f64>,
    /// The sensor's pixel pitch in µm (with --lens-mm).
    #[arg(long, requires = "lens_mm")]
    pub pixel_um: Option<f64>,
    /// A telecentric lens: keep the paper's orthographic lift and do not
    /// estimate the focal length.
    #[arg(long)]
    pub telecentric: bool,
    /// Circle detector: gradient (fast, default) or paper (full (a, b, r) votes).
    #[arg(long, default_value = "gradient", value_parser = ["gradient", "paper"])]
    pub hough: String,
}

#[derive(clap::Args)]
pub struct TimingArgs {
    /// Exact frame times: a CSV with columns file,time_s (or frame,time_s, frame being the
    /// number in the file name or the page of a TIFF stack), for dropped frames and uneven
    /// strobes; optional columns x0_px,y0_px give each crop's origin (see --crops).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "names")]
    pub timestamps: Option<PathBuf>,
    /// What the number in the file names is: frame (default: img0010.png is frame 10, at
    /// 10 / fps s) or ns (a timestamp in nanoseconds, as some cameras and SpinDOE name files).
    #[arg(long, default_value = "frame", value_parser = ["frame", "ns"])]
    pub names: String,
    /// Bits the camera records (8-16); default: the file's depth, or for 16-bit files the
    /// 10, 12 or 14 bits that hold the first frame's largest sample.
    #[arg(long, value_parser = clap::value_parser!(u8).range(8..=16))]
    pub bit_depth: Option<u8>,
    /// The frames are crops of a larger frame (one per ball, say) and may differ in size;
    /// with columns x0_px,y0_px in --timestamps (where each crop's pixel 0,0 lies), centres
    /// come out in full-frame pixels.
    #[arg(long)]
    pub crops: bool,
    /// Each frame is a crop around one ball that the ball fills (its limb
    /// at or past the crop's edges, as a ball detector writes them): take
    /// the circle inscribed in each crop as the ball instead of searching
    /// for its limb. Implies --crops.
    #[arg(long)]
    pub ball_fills_crop: bool,
    /// Print the frames that would be read, with their numbers and times, and exit.
    #[arg(long)]
    pub dry_run: bool,
}

#[derive(clap::Args)]
pub struct LayoutArgs {
    /// The ball's marker layout (CSV marker,x,y,z[,diameter_deg][,color]: body-frame
    /// directions; `render` writes layout_0.csv): orient every frame against it and take
    /// omega from the orientations, for spins too fast for frame-to-frame tracking.
    #[arg(long, value_name = "FILE.csv")]
    pub layout: Option<PathBuf>,
    /// With --layout: the fastest spin to consider, rpm (bounds the aliases of a fast
    /// spin; default: at most half a turn per frame).
    #[arg(long, requires = "layout")]
    pub max_rpm: Option<f64>,
    /// With --layout: write each frame's orientation (frame, sphere, time_s, qw, qx, qy,
    /// qz as camera_from_body, rms_deg, markers, seen, rivals, status) to this CSV.
    #[arg(long, value_name = "FILE.csv", requires = "layout")]
    pub orientations: Option<PathBuf>,
}

/// `spinbench advise`'s arguments.
#[derive(clap::Args)]
pub struct AdviseCommand {
    /// Sphere diameter, mm.
    #[arg(long)]
    pub sphere_diameter_mm: f64,
    /// Image scale, pixels per mm.
    #[arg(long)]
    pub px_per_mm: f64,
    /// Frame rate, frames per second.
    #[arg(long)]
    pub fps: f64,
    /// Fastest expected spin, rpm.
    #[arg(long)]
    pub max_rpm: f64,
    /// Read noise sigma, 8-bit DN.
    #[arg(long, default_value_t = 2.0)]
    pub noise: f64,
    /// Axis angles from the optical axis: any, or MIN:MAX degrees.
    #[arg(long, default_value = "any", value_parser = parse_axis)]
    pub axis: (f64, f64),
    /// Trials per cell.
    #[arg(long, default_value_t = 8)]
    pub trials: u32,
    #[command(flatten)]
    pub look: LookArgs,
    /// When the rig needs a known layout: design one of the recommended count
    /// (no rotation carries more than a third of its markers onto markers), write it
    /// to this CSV and print its placement guide.
    #[arg(long, value_name = "FILE.csv")]
    pub layout_out: Option<PathBuf>,
    /// Camera (lens) to ball distance, mm: says what the lens costs the
    /// orthographic lift and what to tell `measure`.
    #[arg(long, conflicts_with = "lens_mm")]
    pub working_distance_mm: Option<f64>,
    /// Your lens's focal length, mm (with --pixel-um): the working distance
    /// follows from --px-per-mm.
    #[arg(long, requires = "pixel_um")]
    pub lens_mm: Option<f64>,
    /// Your sensor's pixel pitch, µm (with --lens-mm).
    #[arg(long, requires = "lens_mm")]
    pub pixel_um: Option<f64>,
}

/// `spinbench layout`'s arguments.
#[derive(clap::Args)]
pub struct LayoutCommand {
    /// Frames to learn from (a folder, image files or a TIFF stack, as for measure);
    /// or one layout CSV (marker,x,y,z[,diameter_deg][,color]) to check.
    pub inputs: Vec<PathBuf>,
    /// A layout CSV to check for symmetries.
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["inputs", "design"])]
    pub check: Option<PathBuf>,
    /// Design a layout of N markers instead.
    #[arg(long, value_name = "N", conflicts_with = "inputs")]
    pub design: Option<usize>,
    /// Seed of the design.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the learned or designed layout (CSV).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frame rate of the frames to learn from, frames per second.
    #[arg(long)]
    pub fps: Option<f64>,
    /// What the marks look like, as for measure.
    #[arg(long = "markers", default_value = "auto")]
    pub sticker_color: Vec<String>,
    /// A known layout of the ball (e.g. a rendered ball's layout_0.csv): say how well
    /// the learned one recovers it.
    #[arg(long, value_name = "FILE.csv")]
    pub truth: Option<PathBuf>,
    /// A known layout to refine from the frames instead of learning one (a
    /// printed pattern whose dots were drawn through a stencil or glued by
    /// hand, a few degrees off): each marker moved to where the frames see
    /// it; write it with --out and measure with it.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "truth")]
    pub refine: Option<PathBuf>,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub timing: TimingArgs,
}

#[derive(Subcommand)]
pub enum Command {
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
        /// A folder of frames (natural order, non-images skipped), image files, or one
        /// multi-page TIFF stack (read page by page).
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
        #[command(flatten)]
        layout: LayoutArgs,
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
        /// The embedded fast-spin sweep instead: frame-to-frame tracking against a known
        /// marker layout and one learned from a slow take, 3 to 170 deg/frame (about 2 min).
        #[arg(long, conflicts_with_all = ["config", "quick"])]
        fast_spin: bool,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run one slice of the cells, I/N (0-based), e.g. for a Slurm array.
        #[arg(long, value_name = "I/N")]
        #[arg(value_parser = parse_shard)]
        shard: Option<spinbench::sweep::Shard>,
    },
    /// Which sticker count and size to glue on for a rig (a focused sweep).
    Advise(AdviseCommand),
    /// Learn a ball's marker layout from frames of it spinning slowly enough to track
    /// (30 frames at up to 15 deg/frame do), check a layout for symmetries (views that
    /// fit more than one orientation), or design one without them, with a placement guide.
    Layout(LayoutCommand),
    /// Join the folders of sweep shards into one.
    Merge {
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
        /// Also write every window beside its truth (spheres matched by image position)
        /// to this CSV.
        #[arg(long, value_name = "joined.csv")]
        out: Option<PathBuf>,
    },
}

pub fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{what} [{{bar:40}}] {{pos}}/{{len}} ({{eta}} left)"
    )) {
        pb.set_style(style);
    }
    pb
}

pub fn fail(code: u8, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(code)
}

pub fn parse_markers(words: &[String]) -> Result<Vec<Marker>, String> {
    words.iter().map(|w| Marker::parse(w)).collect()
}

pub fn options(fps: f64, m: &MethodArgs, markers: Vec<Marker>) -> Result<MeasureOptions, String> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("--fps must be > 0, got {fps}"));
    }
    if m.window < 2 {
        return Err(format!("--window must be >= 2, got {}", m.window));
    }
    let mut o = MeasureOptions::new(fps);
    o.window = m.window;
    o.tolerance = parse_tolerance(&m.tolerance)?;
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
    if let Some(r) = m.radius_px {
        o.sphere.radius_px = Some(r);
    }
    if m.hough == "paper" {
        o.sphere.method = spinbench::measure::sphere::HoughMethod::Paper;
    }
    // (A pinhole lift needs the frames' size for its principal point: the
    // commands set it, from the frames or the scene.)
    m.focal()?;
    o.estimate_focal = !m.telecentric;
    Ok(o)
}

impl MethodArgs {
    /// The focal length in pixels the user gave (--focal-px, or --lens-mm
    /// with --pixel-um), checked.
    pub fn focal(&self) -> Result<Option<f64>, String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("--{name} must be > 0, got {v}"))
            }
        };
        if let Some(f) = self.focal_px {
            return positive("focal-px", f).map(Some);
        }
        match (self.lens_mm, self.pixel_um) {
            (Some(l), Some(p)) => Ok(Some(
                positive("lens-mm", l)? / positive("pixel-um", p)? * 1000.0,
            )),
            _ => Ok(None),
        }
    }
}

pub fn load_scene(path: &Option<PathBuf>) -> Result<Scene, String> {
    match path {
        Some(p) => Scene::load(p).map_err(|e| e.to_string()),
        None => {
            Scene::from_toml(DEFAULT_SCENE, Some("calibration_motor")).map_err(|e| e.to_string())
        }
    }
}

/// What a rig's frames look like, for `advise` (default: the sweep's
/// randomised looks).
#[derive(Debug, Clone, clap::Args)]
pub struct LookArgs {
    /// Your marks: a colour name or R,G,B (0-255) of your stickers, or dark
    /// (black dots) or bright (white dots). Default: any of them.
    #[arg(long, value_parser = parse_marker)]
    pub marker_color: Option<Marker>,
    /// Your ball's colour: a colour name or R,G,B (0-255). Default: drawn.
    #[arg(long, value_parser = parse_rgb)]
    pub ball_color: Option<[f64; 3]>,
    /// Behind the ball: plain, wall (a grainy surface) or any.
    #[arg(long, default_value = "any", value_parser = ["plain", "wall", "any"])]
    pub background: String,
    /// Motion blur: none (a short shutter) or any (up to half the frame period).
    #[arg(long, default_value = "any", value_parser = ["none", "any"])]
    pub blur: String,
}

impl LookArgs {
    /// The sweep's default look ranges narrowed by these flags.
    pub fn ranges(&self) -> spinbench::sweep::look::LookRanges {
        let mut r = spinbench::sweep::look::LookRanges::default();
        match self.marker_color {
            Some(Marker::Dark) => r.marks = vec!["dark".into()],
            Some(Marker::Bright) => r.marks = vec!["bright".into()],
            Some(Marker::Color(c)) => {
                r.marks = vec!["color".into()];
                r.mark_rgb = Some(c.map(|x| (x / 255.0) as f64));
            }
            Some(Marker::Auto) | None => {}
        }
        r.sphere_rgb = self.ball_color;
        match self.background.as_str() {
            "plain" => r.wall_share = 0.0,
            "wall" => r.wall_share = 1.0,
            _ => {}
        }
        if self.blur == "none" {
            r.blur_share = 0.0;
        }
        r
    }
}

/// `MIN:MAX` pixels, 0 < MIN <= MAX.
fn parse_radius_range(s: &str) -> Result<(f64, f64), String> {
    let v: Result<Vec<f64>, _> = s.split(':').map(|x| x.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([a, b]) if *a > 0.0 && b >= a => Ok((*a, *b)),
        Ok([_, _]) => Err(format!("{s}: expected 0 < MIN <= MAX")),
        _ => Err(format!("{s}: expected MIN:MAX in pixels")),
    }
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

/// `any` or `MIN:MAX` degrees (0-90).
fn parse_axis(s: &str) -> Result<(f64, f64), String> {
    if s == "any" {
        return Ok((0.0, 90.0));
    }
    let v: Vec<f64> = s.split(':').filter_map(|x| x.trim().parse().ok()).collect();
    match v.as_slice() {
        [a, b] if (0.0..=90.0).contains(a) && (0.0..=90.0).contains(b) && a <= b => Ok((*a, *b)),
        _ => Err(format!(
            "{s}: expected any or MIN:MAX with 0 <= MIN <= MAX <= 90"
        )),
    }
}

/// A marker word (see `measure --markers`), not `auto`.
fn parse_marker(s: &str) -> Result<Marker, String> {
    match Marker::parse(s)? {
        Marker::Auto => Err("auto is not a colour: name your marks, or leave the flag out".into()),
        m => Ok(m),
    }
}

/// A colour name or R,G,B (0-255) as linear albedo 0-1.
fn parse_rgb(s: &str) -> Result<[f64; 3], String> {
    match Marker::parse(s)? {
        Marker::Color(c) => Ok(c.map(|x| (x / 255.0) as f64)),
        Marker::Dark => Ok([0.05; 3]),
        Marker::Bright => Ok([0.9; 3]),
        Marker::Auto => Err("auto is not a colour".into()),
    }
}

/// Parses the command line and runs the command.
pub fn run() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { exit::USAGE } else { 0 });
        }
    };
    match cli.command {
        Command::Render { scene, out, frames } => render::run(&scene, &out, frames),
        Command::Measure {
            frames,
            fps,
            sticker_color,
            method,
            out,
            overlay,
            timing,
            layout,
        } => measure::run(
            &frames,
            fps,
            &sticker_color,
            &method,
            &out,
            &overlay,
            &layout,
            &timing,
        ),
        Command::Verify {
            scene,
            sticker_color,
            method,
            out,
        } => verify::run(&scene, &sticker_color, &method, &out),
        Command::Sweep {
            config,
            out,
            quick,
            fast_spin,
            threads,
            shard,
        } => sweep::run(&config, &out, (quick, fast_spin), threads, shard),
        Command::Advise(args) => sweep::advise(&args),
        Command::Merge { dirs, out, partial } => sweep::merge(&dirs, &out, partial),
        Command::Layout(args) => layout::run(&args),
    }
}

/// `--tolerance P%,Ddeg` (or `none`).
fn parse_tolerance(text: &str) -> Result<Option<spinbench::measure::Tolerance>, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let bad = || format!("--tolerance wants P%,Ddeg (e.g. 5%,5deg) or none, got {text:?}");
    let (w, a) = text.split_once(',').ok_or_else(bad)?;
    let w: f64 = w
        .trim()
        .strip_suffix('%')
        .ok_or_else(bad)?
        .trim()
        .parse()
        .map_err(|_| bad())?;
    let a: f64 = a
        .trim()
        .strip_suffix("deg")
        .ok_or_else(bad)?
        .trim()
        .parse()
        .map_err(|_| bad())?;
    if !(w > 0.0 && w.is_finite() && a > 0.0 && a.is_finite()) {
        return Err(bad());
    }
    Ok(Some(spinbench::measure::Tolerance {
        omega_rel: w / 100.0,
        axis_deg: a,
    }))
}

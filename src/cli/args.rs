//! The flags several commands share (the estimator, the lens, the frames'
//! timing) and the few helpers they need: the options they make, the
//! scene they load, the progress bar they draw.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};

use spinbench::measure::Method;
use spinbench::measure::settings::{PixelRule, Settings};
use spinbench::measure::sphere::HoughMethod;
use spinbench::scene::Scene;

/// The embedded default scene (the paper's calibration rig).
const DEFAULT_SCENE: &str = include_str!("../../scenes/calibration_motor.toml");

/// `--method`'s choices (the variants' help is the flag's: `//` comments
/// keep `--help` to one line of possible values) (the library's [`Method`]s by their CLI names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodChoice {
    // Lin & Yang's plane fit (eq. 1-2).
    Paper,
    // Total least squares plane per track.
    Tls,
    // One rigid rotation for all tracks.
    Rigid,
    // The best of the estimators for the window.
    Auto,
    // Absolute orientation per frame against --layout.
    Layout,
}

impl MethodChoice {
    // The library's method.
    pub fn method(self) -> Method {
        match self {
            MethodChoice::Paper => Method::Paper,
            MethodChoice::Tls => Method::Tls,
            MethodChoice::Rigid => Method::Rigid,
            MethodChoice::Auto => Method::Auto,
            MethodChoice::Layout => Method::Layout,
        }
    }
}

/// `--rule`'s choices: how sticker pixels are told from the ball.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RuleChoice {
    // Departure from the sphere's own surface, learned from the frames.
    Surface,
    // A fixed tolerance about the named colour.
    Chroma,
    // The paper's R > G + C, R > B + C.
    Index,
}

impl RuleChoice {
    // The library's rule.
    pub fn rule(self) -> PixelRule {
        match self {
            RuleChoice::Surface => PixelRule::Surface,
            RuleChoice::Chroma => PixelRule::Chroma,
            RuleChoice::Index => PixelRule::Index,
        }
    }
}

/// `--hough`'s choices: the circle detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HoughChoice {
    // Gradient-directed votes (fast).
    Gradient,
    // The paper's full (a, b, r) votes.
    Paper,
}

/// `--names`'s choices: what the number in a file name is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NamesChoice {
    // A frame number.
    Frame,
    // A timestamp in nanoseconds.
    Ns,
}

/// The estimator, its window and tolerance, the sticker rule, the radius
/// range, the lens and the circle detector.
#[derive(clap::Args)]
pub struct MethodArgs {
    /// Estimator: paper (Lin & Yang eq. 1-2), tls, rigid, auto, or layout (absolute
    /// orientation per frame against --layout; given a layout, measure uses it whatever
    /// the method).
    #[arg(long, value_enum, default_value_t = MethodChoice::Auto)]
    pub method: MethodChoice,
    /// Frames per window (the paper uses up to 5).
    #[arg(long, default_value_t = 5)]
    pub window: usize,
    /// The longest a window may grow to, frames: a window that cannot answer within the
    /// tolerance (one sticker, collinear tracks, a wide interval) is tried again over more
    /// of the frames before it (a sphere's first windows: after it, rows naming the same
    /// frames written once), and its frame_start..frame_end say which it used (default
    /// 3 x --window; --max-window equal to --window never grows; the paper's method and
    /// the layout mode never grow)
    #[arg(long)]
    pub max_window: Option<usize>,
    /// The error an answer may have, as |omega| and axis: a window whose 99 % interval
    /// reaches past it is written with status `uncertain` (its value and standard errors
    /// still given); `none` writes every answer as ok.
    #[arg(long, default_value = "10%,10deg", value_name = "P%,Ddeg")]
    pub tolerance: String,
    /// Sticker pixel rule: surface (departure from the sphere's own surface, learned from the
    /// frames), chroma (fixed tolerance about the named colour) or index (the paper's
    /// R > G + C, R > B + C).
    #[arg(long, value_enum, default_value_t = RuleChoice::Surface)]
    pub rule: RuleChoice,
    /// Threshold C of the paper's index rule, 8-bit units.
    #[arg(long, default_value_t = 40.0)]
    pub index_c: f32,
    /// Sphere radius range in pixels, MIN:MAX (default 8 to half the short side).
    #[arg(long, value_name = "MIN:MAX")]
    #[arg(value_parser = spinbench::measure::settings::parse_radius_range)]
    pub radius_px: Option<(f64, f64)>,
    /// Pinhole focal length in pixels (focal length / pixel pitch): exact
    /// back-projection instead of the paper's orthographic lift.
    /// Without it (and without --lens-mm), `measure` estimates the focal
    /// length from the frames (the ball's turns, the marks' rigidity) and
    /// says so.
    #[arg(long, conflicts_with_all = ["lens_mm", "telecentric"])]
    pub focal_px: Option<f64>,
    /// Where the lens's optical axis meets the full frame, pixels (with
    /// --focal-px or --lens-mm): the sensor's centre for most cameras.
    /// Default the first frame's centre; for crops (--crops with their
    /// origins, --ball-fills-crop) give it, or the ball is taken to lie on
    /// the axis (the axis then turns by the ball's angle off it, and |omega|
    /// may move by a few %).
    #[arg(long, value_name = "X,Y", value_parser = spinbench::measure::settings::parse_point)]
    pub principal_px: Option<(f64, f64)>,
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
    #[arg(long, value_enum, default_value_t = HoughChoice::Gradient)]
    pub hough: HoughChoice,
}

/// How the frames are timed, their bit depth and crops.
#[derive(clap::Args)]
pub struct TimingArgs {
    /// Exact frame times: a CSV with columns file,time_s (or frame,time_s, frame being the
    /// number in the file name or the page of a TIFF stack), for dropped frames and uneven
    /// strobes; optional columns x0_px,y0_px give each crop's origin (see --crops). The
    /// times and the order are the file's; frames are numbered by frame periods of --fps
    /// from the first time (or, keyed by frame, by the names' frame numbers), so a dropped
    /// frame is a gap.
    #[arg(long, value_name = "FILE.csv")]
    pub timestamps: Option<PathBuf>,
    /// What the number in the file names is: frame (default: img0010.png is frame 10, at
    /// 10 / fps s; numbers too large for frame numbers, such as 1700000000000000000.png, are
    /// read as timestamps in the unit that puts frames one period apart) or ns (a timestamp
    /// in nanoseconds, as some cameras and SpinDOE name files; beside --timestamps, a key
    /// only).
    #[arg(long, value_enum, default_value_t = NamesChoice::Frame)]
    pub names: NamesChoice,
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
    /// Read only frames numbered from N on (the frame numbers as planned: the file
    /// names', the timestamps', or the pages').
    #[arg(long, value_name = "N")]
    pub start: Option<u32>,
    /// Read only frames numbered up to N (inclusive).
    #[arg(long, value_name = "N")]
    pub end: Option<u32>,
    /// Read every K-th of those frames (a fast camera's slow spin: K times the angle per
    /// window); frames keep their numbers and times.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub every: u32,
}

/// A progress bar of `total` steps labelled `what`.
pub fn progress_bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{what} [{{bar:40}}] {{pos}}/{{len}} ({{eta}} left)"
    )) {
        pb.set_style(style);
    }
    pb
}

/// The settings the shared flags make: the library's [`Settings`], which
/// checks them (`timing` for the commands that read frames).
pub fn settings(
    fps: f64,
    markers: &[String],
    m: &MethodArgs,
    timing: Option<&TimingArgs>,
) -> Settings {
    let mut s = Settings::new(fps);
    s.markers = markers.to_vec();
    s.method = m.method.method();
    s.window = m.window;
    s.max_window = m.max_window;
    s.tolerance = m.tolerance.clone();
    s.rule = m.rule.rule();
    s.index_c = m.index_c;
    s.radius_px = m.radius_px;
    s.focal_px = m.focal_px;
    s.principal_px = m.principal_px;
    s.lens_mm = m.lens_mm;
    s.pixel_um = m.pixel_um;
    s.telecentric = m.telecentric;
    s.hough = match m.hough {
        HoughChoice::Gradient => HoughMethod::Gradient,
        HoughChoice::Paper => HoughMethod::Paper,
    };
    if let Some(t) = timing {
        s.timestamps = t.timestamps.clone();
        s.ns_names = t.names == NamesChoice::Ns;
        s.bit_depth = t.bit_depth;
        s.crops = t.crops;
        s.ball_fills_crop = t.ball_fills_crop;
        s.start = t.start;
        s.end = t.end;
        s.every = t.every;
    }
    s
}

/// The scene file, or the embedded calibration scene.
pub fn load_scene(path: &Option<PathBuf>) -> Result<Scene, String> {
    match path {
        Some(p) => Scene::load(p).map_err(|e| e.to_string()),
        None => {
            Scene::from_toml(DEFAULT_SCENE, Some("calibration_motor")).map_err(|e| e.to_string())
        }
    }
}

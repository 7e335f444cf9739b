//! The flags several commands share (the estimator, the lens, the frames'
//! timing) and the few helpers they need: the options they make, the
//! scene they load, the progress bar they draw.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};

use spinbench::measure::stickers::ColorRule;
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::{MeasureOptions, Method};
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
    // The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            RuleChoice::Surface => "surface",
            RuleChoice::Chroma => "chroma",
            RuleChoice::Index => "index",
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
    /// of the frames before it, and its frame_start..frame_end say which it used (default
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

/// The `--markers` words as stickers.
pub fn parse_stickers(words: &[String]) -> Result<Vec<StickerKind>, String> {
    words.iter().map(|w| StickerKind::parse(w)).collect()
}

/// The measurement's options from the shared flags.
pub fn options(
    fps: f64,
    m: &MethodArgs,
    kinds: Vec<StickerKind>,
) -> Result<MeasureOptions, String> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("--fps must be > 0, got {fps}"));
    }
    if m.window < 2 {
        return Err(format!("--window must be >= 2, got {}", m.window));
    }
    let mut o = MeasureOptions::new(fps);
    o.window = m.window;
    if let Some(n) = m.max_window {
        if n < m.window {
            return Err(format!(
                "--max-window must be >= --window ({}), got {n}",
                m.window
            ));
        }
        o.max_window = Some(n);
    }
    o.tolerance = parse_tolerance(&m.tolerance)?;
    o.method = m.method.method();
    if m.rule != RuleChoice::Surface && !kinds.iter().any(|k| matches!(k, StickerKind::Color(_))) {
        return Err(format!(
            "--rule {} needs a sticker colour (red, ..., or R,G,B); dark, bright and auto need --rule surface",
            m.rule.name()
        ));
    }
    o.stickers.kinds = kinds;
    match m.rule {
        RuleChoice::Index => o.stickers.rule = ColorRule::Index { c: m.index_c },
        RuleChoice::Chroma => {
            o.stickers.rule = ColorRule::Chroma {
                tolerance: 0.12,
                min_sum: 30.0,
            }
        }
        RuleChoice::Surface => {}
    }
    if let Some(r) = m.radius_px {
        o.sphere.radius_px = Some(r);
    }
    if m.hough == HoughChoice::Paper {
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

/// The scene file, or the embedded calibration scene.
pub fn load_scene(path: &Option<PathBuf>) -> Result<Scene, String> {
    match path {
        Some(p) => Scene::load(p).map_err(|e| e.to_string()),
        None => {
            Scene::from_toml(DEFAULT_SCENE, Some("calibration_motor")).map_err(|e| e.to_string())
        }
    }
}

/// `MIN:MAX` pixels, 0 < MIN <= MAX.
pub fn parse_radius_range(s: &str) -> Result<(f64, f64), String> {
    let v: Result<Vec<f64>, _> = s.split(':').map(|x| x.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([a, b]) if *a > 0.0 && b >= a => Ok((*a, *b)),
        Ok([_, _]) => Err(format!("{s}: expected 0 < MIN <= MAX")),
        _ => Err(format!("{s}: expected MIN:MAX in pixels")),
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

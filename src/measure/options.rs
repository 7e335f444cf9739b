//! What a measurement is asked to do: the estimator and every stage's
//! options.

use super::lift::Lifter;
use super::link::TrackOptions;
use super::sphere::SphereOptions;
use super::stickers::StickerOptions;

/// Which estimator turns tracks into ω.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Lin & Yang: plane fit `z' = A x' + B y' + C` on one sticker, eq. (1)–(2).
    Paper,
    /// Total least squares: one plane normal shared by all tracks.
    Tls,
    /// Rigid rotation between consecutive frames (Kabsch).
    Rigid,
    /// The best estimator the window's data supports.
    Auto,
    /// Each frame's absolute orientation against the ball's known sticker
    /// layout ([`MeasureOptions::layout`]), ω through the orientations: for
    /// spins too fast to track (our addition). Any method given with a
    /// layout measures this way.
    Layout,
}

impl Method {
    /// Parses `paper`, `tls`, `rigid`, `auto` or `layout`.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "paper" => Some(Method::Paper),
            "tls" => Some(Method::Tls),
            "rigid" => Some(Method::Rigid),
            "auto" => Some(Method::Auto),
            "layout" => Some(Method::Layout),
            _ => None,
        }
    }

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Tls => "tls",
            Method::Rigid => "rigid",
            Method::Auto => "auto",
            Method::Layout => "layout",
        }
    }
}

/// Options of the whole measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureOptions {
    /// Frame rate, frames per second (> 0).
    pub fps: f64,
    /// Frames per window, k ≥ 2 (the paper uses 1–5). Default 5.
    pub window: usize,
    /// The longest a window may grow to, frames (our addition; the paper's
    /// windows are fixed). A window of `window` frames that cannot answer
    /// certainly (its fit degenerate, one sticker, stickers only at the
    /// limb, or an interval wider than the tolerance) is tried again over
    /// more of the frames before it, `window − 1` more at a time, up to
    /// this many; the first that answers within the tolerance stands, with
    /// the frames it used as its `frame_start`..`frame_end`. Otherwise the
    /// `window`-frame answer or refusal stands. A window of a sphere's
    /// first frames, with fewer than this many before it, is grown over
    /// the frames after it too (windows from the sphere's first frame, in
    /// the same steps), and the measurer holds it until they arrive;
    /// windows that come to the same frames are given once. Only the tracking
    /// estimators grow (`tls`, `rigid`, `auto`; the paper's method and the
    /// layout mode keep `window` frames). `None`: 3 × `window` (15 frames
    /// by default: the avalanche bead of #25 with 2-3 stickers in view
    /// was answered in 57-86 % of 13-frame windows against 17-38 % of
    /// 5-frame ones, and a slowly changing spin stays near constant over
    /// 15 frames at 1000 fps). `Some(window)` never grows.
    pub max_window: Option<usize>,
    /// Estimator. Default [`Method::Auto`].
    pub method: Method,
    /// Sphere detection.
    pub sphere: SphereOptions,
    /// Further estimators run on the same tracks, reported in
    /// [`WindowResult::also`](super::WindowResult::also) (the sweep measures every method at the cost
    /// of one detection). Default none.
    pub also: Vec<Method>,
    /// The estimator whose latest ω predicts where stickers go next when
    /// they are linked between frames (default `auto`). Separate from
    /// `method`, so that asking for the paper's estimate does not also
    /// change which stickers are linked.
    pub link_method: Method,
    /// The frames are crops of a larger sensor frame and may differ in
    /// size from one another (see [`super::Measurer::push_at`]); without
    /// it a size change is an error. Default false.
    pub crops: bool,
    /// Sticker segmentation.
    pub stickers: StickerOptions,
    /// Track linking.
    pub track: TrackOptions,
    /// Pixel → sphere lift. Default orthographic (the paper's).
    pub lifter: Lifter,
    /// Where a given focal length's optical axis meets the full frame,
    /// pixels ([`super::recording::options_for_frame`]); `None`: the first
    /// frame's centre (of a crop: the ball taken to lie on the axis).
    pub principal_px: Option<glam::DVec2>,
    /// Paper method: largest fitted axis angle from the optical axis, degrees.
    /// Default 85.
    pub paper_limit_deg: f64,
    /// Run a full Hough detection every this many frames even when every
    /// sphere is tracked, to pick up spheres entering the view. Default 25.
    pub redetect_every: usize,
    /// Smallest credible error of a sticker centre, pixels (segmentation
    /// quantisation, shading): sets when a `tls` plane counts as resolved.
    /// Default 0.05.
    pub centroid_floor_px: f64,
    /// Largest sample value the camera records (its white level). Default
    /// `None`: the file's bit depth, except that 16-bit files whose first
    /// frame's largest sample fits 10, 12 or 14 bits are taken as such (high
    /// speed cameras store their 10–12-bit data in 16-bit TIFFs).
    pub white_level: Option<u16>,
    /// Take each frame's time from [`Frame::time_s`](crate::frame::Frame::time_s) (timestamps, frame
    /// numbers from file names) instead of `index / fps`. Default false.
    pub frame_times: bool,
    /// Frames that may be missing between two observations for their
    /// stickers still to be linked (the rotation is predicted over the real
    /// interval). Default 2.
    pub max_gap_frames: u32,
    /// The ball's sticker layout: each frame is oriented against it and ω
    /// comes from the orientations (fast spin; no frame-to-frame links).
    /// Default none.
    pub layout: Option<std::sync::Arc<super::known_layout::Layout>>,
    /// Fastest spin to consider with a layout, rad/s: bounds the aliases
    /// of a fast spin. Default none (at most half a turn per frame).
    pub max_speed_rad_s: Option<f64>,
    /// Keep every frame's whole stickers with their track ids (for learning
    /// a layout from the recording: [`Measurer::take_sightings`]). Default
    /// false.
    ///
    /// [`Measurer::take_sightings`]: super::Measurer::take_sightings
    pub sightings: bool,
    /// With the orthographic lifter: estimate the camera's focal length
    /// from the first [`LENS_FRAMES`](super::LENS_FRAMES) frames (the
    /// rigidity of the marks' motion, see [`lens`](super::lens)) and lift
    /// through that pinhole when the frames pin it, the principal point at
    /// the image centre. The windows of those frames are held until it is
    /// decided, so a streaming caller gets them late (from `push` at that
    /// frame, or from `finish`). Not for crops (their principal point is
    /// unknown). Default false here (the paper's orthographic lift, and
    /// windows as soon as they are complete); `spinbench measure` and the
    /// sweep turn it on unless the lens is given.
    pub estimate_focal: bool,
    /// Each frame is a crop that a ball detector cut around one ball, the
    /// ball filling it (its limb at or past the crop's edges, as SpinDOE's
    /// crops are): the sphere is the circle inscribed in the frame, not
    /// searched for. Default false.
    pub ball_fills_frame: bool,
    /// The error a window's answer may have: a window whose 99 % interval
    /// reaches past it (1.96 standard errors of |ω| beyond `omega_rel` of
    /// |ω|, or the axis's 95 % cone, 2.45 standard errors, beyond
    /// `axis_deg`) is `uncertain`, its value and errors still written.
    /// `None`: every answer is `ok`. Default 10 % and 10°: measured on the
    /// default sweep (`auto`, 24 000 trials, 15 395 answered), it costs the
    /// region where auto is correct 0.3 points of its correct share and
    /// takes the trials answered `ok` but off by 10 % or 10° from 12.1 % to
    /// 1.4 % of those answered. (5 % and 5°: 0.7 %, at 1.4 points; 2 % and
    /// 2°, the bench's bound of correct: 0.8 % at 8.8 points. The standard
    /// errors are still conservative where a window has 2-3 marks: on a
    /// foreign sequence of a bead with 2 stickers they read 2-4 × the
    /// windows' own scatter, and 5 % called a quarter of its right answers
    /// uncertain.)
    pub tolerance: Option<Tolerance>,
}

impl MeasureOptions {
    /// The frames a window may grow to (see [`MeasureOptions::max_window`]):
    /// `window` for the paper's method and the layout mode.
    pub fn longest_window(&self) -> usize {
        match self.method {
            Method::Paper | Method::Layout => self.window,
            _ => self.max_window.unwrap_or(3 * self.window).max(self.window),
        }
    }

    /// Defaults at frame rate `fps`.
    pub fn new(fps: f64) -> MeasureOptions {
        MeasureOptions {
            fps,
            window: 5,
            max_window: None,
            method: Method::Auto,
            also: Vec::new(),
            link_method: Method::Auto,
            crops: false,
            sphere: SphereOptions::default(),
            stickers: StickerOptions::default(),
            track: TrackOptions::default(),
            lifter: Lifter::Orthographic,
            principal_px: None,
            paper_limit_deg: 85.0,
            redetect_every: 25,
            centroid_floor_px: 0.05,
            white_level: None,
            frame_times: false,
            max_gap_frames: 2,
            layout: None,
            max_speed_rad_s: None,
            sightings: false,
            estimate_focal: false,
            ball_fills_frame: false,
            tolerance: Some(Tolerance {
                omega_rel: 0.10,
                axis_deg: 10.0,
            }),
        }
    }
}

/// An error bound on |ω| (relative) and on the axis (degrees).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Relative |ω| error.
    pub omega_rel: f64,
    /// Axis error, degrees.
    pub axis_deg: f64,
}

impl Default for Tolerance {
    /// 2 % and 2°: what a rig is built to measure.
    fn default() -> Self {
        Tolerance {
            omega_rel: 0.02,
            axis_deg: 2.0,
        }
    }
}

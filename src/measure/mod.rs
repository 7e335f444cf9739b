//! The measurement: frames in, ω per sphere per window out (or a typed
//! failure that says why). Never sees ground truth.
//!
//! Stages (each a module with its options struct):
//! [`sphere`] (Hough, peaks, sub-pixel limb fit, tracking) →
//! [`stickers`] (colour mask, labels, blob centres) → [`lift`] (pixel →
//! sphere point) → [`track`] (link stickers across frames) → [`axis`]
//! (paper / tls / rigid estimators and the speed fit).
//!
//! [`Measurer`] streams: push frames one at a time; it keeps only the
//! current window's observations, so memory does not grow with the
//! sequence. Windows of `k` frames slide by one frame; each finished window
//! yields one [`WindowResult`] per sphere.
//!
//! Choices where the paper is silent (Lin & Yang stop after eq. 2):
//! - the swept angle is measured about the fitted axis between consecutive
//!   positions and |ω| is the least-squares slope over the window;
//! - the paper's method uses the paper's 2D pixel-mean centre and the single
//!   longest track in the window; our estimators use the sphere-surface centre
//!   and every track;
//! - stickers cut by the limb are left out of every fit (their centres are
//!   biased whatever the estimator);
//! - `auto` takes `tls` (it pools every position of the window), else
//!   `rigid` (two frames suffice), never `paper` (a one-track tls, so it
//!   cannot succeed where tls finds the data degenerate). With few stickers per frame
//!   pair, `rigid`'s per-pair rotations are noisy (a seeded case: 9.6 % for
//!   rigid against 1.5 % for tls), which is why `tls` comes first.

pub mod axis;
pub mod constant_rate;
pub mod lift;
pub mod markers;
pub mod planes;
pub mod sphere;
pub mod stickers;
pub mod track;

use std::collections::VecDeque;
use std::fmt;

use glam::{DQuat, DVec2, DVec3};

use crate::frame::Frame;
use axis::{FitError, Track};
use lift::Lifter;
use planes::Image;
use sphere::{Circle, SphereError, SphereOptions};
use stickers::{Blob, StickerOptions};
use track::TrackOptions;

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
}

impl Method {
    /// Parses `paper`, `tls`, `rigid` or `auto`.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "paper" => Some(Method::Paper),
            "tls" => Some(Method::Tls),
            "rigid" => Some(Method::Rigid),
            "auto" => Some(Method::Auto),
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
    /// Estimator. Default [`Method::Auto`].
    pub method: Method,
    /// Sphere detection.
    pub sphere: SphereOptions,
    /// Further estimators run on the same tracks, reported in
    /// [`WindowResult::also`] (the sweep measures every method at the cost
    /// of one detection). Default none.
    pub also: Vec<Method>,
    /// Sticker segmentation.
    pub stickers: StickerOptions,
    /// Track linking.
    pub track: TrackOptions,
    /// Pixel → sphere lift. Default orthographic (the paper's).
    pub lifter: Lifter,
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
    /// Take each frame's time from [`Frame::time_s`] (timestamps, frame
    /// numbers from file names) instead of `index / fps`. Default false.
    pub frame_times: bool,
    /// Frames that may be missing between two observations for their
    /// stickers still to be linked (the rotation is predicted over the real
    /// interval). Default 2.
    pub max_gap_frames: u32,
}

impl MeasureOptions {
    /// Defaults at frame rate `fps`.
    pub fn new(fps: f64) -> MeasureOptions {
        MeasureOptions {
            fps,
            window: 5,
            method: Method::Auto,
            also: Vec::new(),
            sphere: SphereOptions::default(),
            stickers: StickerOptions::default(),
            track: TrackOptions::default(),
            lifter: Lifter::Orthographic,
            paper_limit_deg: 85.0,
            redetect_every: 25,
            centroid_floor_px: 0.05,
            white_level: None,
            frame_times: false,
            max_gap_frames: 2,
        }
    }
}

/// Why a window gave no ω. Each variant carries its numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// Occurs when the sphere is not found in a frame of the window (or no
    /// sphere at all is found in the frame).
    SphereNotFound {
        /// Frame where it was missing.
        frame: u32,
        /// Best limb support reached (0 if no candidate).
        best_support: f64,
        /// Required support.
        min_support: f64,
        /// The best candidate refused in that frame and why, if any.
        best: Option<sphere::Refused>,
    },
    /// Occurs when no frame of the window holds a sticker blob of at least
    /// the minimum area.
    TooFewStickerPixels {
        /// Largest blob found, pixels.
        count: usize,
        /// Minimum blob area, pixels.
        minimum: usize,
    },
    /// Occurs when no pixel of the sphere departs from its surface the way
    /// the markers asked for would (a colour not on the sphere, say).
    NoMarkers {
        /// The markers looked for, as the user named them.
        looked_for: String,
    },
    /// Occurs when every sticker in the window is cut by the limb.
    StickerAtLimb {
        /// Stickers seen, all at the limb.
        count: usize,
    },
    /// Occurs when the stickers could not be linked across frames without
    /// guessing (aliasing: they move about as far as they are apart).
    TrackAmbiguous {
        /// Ambiguous links in the window.
        count: usize,
        /// Links attempted (stickers of each frame but the last, matched
        /// forward).
        attempted: usize,
        /// When the links fitted one rotation badly: the RMS misfit (arc on
        /// the unit sphere), which is what aliased links look like.
        misfit: Option<f64>,
    },
    /// Occurs when the sequence is shorter than the window, or no sticker is
    /// tracked over enough frames of it.
    TooFewFrames {
        /// Frames (or track length) available.
        got: usize,
        /// Needed.
        need: usize,
    },
    /// Occurs when positions are nearly coincident or collinear.
    DegenerateFit {
        /// Numerical rank of the fit.
        rank: usize,
    },
    /// Occurs when the paper's method meets an axis near the image plane,
    /// which its plane form `z' = Ax' + By' + C` cannot represent.
    AxisInImagePlane {
        /// Fitted axis angle from the optical axis, degrees.
        polar_deg: f64,
        /// Limit, degrees.
        limit_deg: f64,
    },
}

impl Failure {
    /// The snake_case name used in the CSV `status` column.
    pub fn name(&self) -> &'static str {
        match self {
            Failure::SphereNotFound { .. } => "sphere_not_found",
            Failure::TooFewStickerPixels { .. } => "too_few_sticker_pixels",
            Failure::NoMarkers { .. } => "no_markers",
            Failure::StickerAtLimb { .. } => "sticker_at_limb",
            Failure::TrackAmbiguous { .. } => "track_ambiguous",
            Failure::TooFewFrames { .. } => "too_few_frames",
            Failure::DegenerateFit { .. } => "degenerate_fit",
            Failure::AxisInImagePlane { .. } => "axis_in_image_plane",
        }
    }

    fn from_fit(e: FitError) -> Failure {
        match e {
            FitError::TooFewPoints { got, need } => Failure::TooFewFrames { got, need },
            FitError::Degenerate { rank } => Failure::DegenerateFit { rank },
            FitError::AxisNearImagePlane {
                polar_deg,
                limit_deg,
            } => Failure::AxisInImagePlane {
                polar_deg,
                limit_deg,
            },
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::SphereNotFound {
                frame,
                best: Some(b),
                ..
            } => write!(f, "frame {frame}: sphere not found ({b})"),
            Failure::SphereNotFound {
                frame,
                best_support,
                min_support,
                best: None,
            } => write!(
                f,
                "frame {frame}: sphere not found (limb support {best_support:.2} < {min_support:.2})"
            ),
            Failure::TooFewStickerPixels { count, minimum } => {
                write!(
                    f,
                    "too few sticker pixels (largest blob {count} px, minimum {minimum} px)"
                )
            }
            Failure::NoMarkers { looked_for } => {
                write!(
                    f,
                    "no marker pixels ({looked_for}) depart from the sphere's surface"
                )
            }
            Failure::StickerAtLimb { count } => {
                write!(f, "all {count} stickers are cut by the limb")
            }
            Failure::TrackAmbiguous {
                count,
                attempted,
                misfit: None,
            } => write!(f, "{count} of {attempted} sticker links ambiguous"),
            Failure::TrackAmbiguous {
                misfit: Some(m), ..
            } => write!(
                f,
                "sticker links disagree with one rotation by {m:.3} sphere radii (aliasing: \
                 stickers move about their spacing per frame)"
            ),
            Failure::TooFewFrames { got, need } => write!(f, "too few frames ({got}, need {need})"),
            Failure::DegenerateFit { rank } => write!(f, "degenerate fit (rank {rank})"),
            Failure::AxisInImagePlane {
                polar_deg,
                limit_deg,
            } => write!(
                f,
                "axis {polar_deg:.1} deg from the optical axis (paper form limit {limit_deg:.1} deg)"
            ),
        }
    }
}

impl std::error::Error for Failure {}

/// A successful window estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Angular velocity, rad/s, camera frame.
    pub omega: DVec3,
    /// Stickers (tracks) used.
    pub stickers: usize,
    /// RMS misfit of the sticker positions about the fitted rotation, as an
    /// arc on the unit sphere (rad, i.e. sphere radii).
    pub residual: f64,
    /// The estimator that produced it (for `auto`, the one chosen).
    pub method: Method,
}

/// One sphere's result for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowResult {
    /// Sphere id, stable across frames; `None` when no sphere was found at all.
    pub sphere: Option<usize>,
    /// First frame index of the window.
    pub frame_start: u32,
    /// Last frame index of the window.
    pub frame_end: u32,
    /// Middle of the window, s.
    pub time_s: f64,
    /// Mean detected centre over the window, pixels.
    pub center: Option<DVec2>,
    /// Mean detected radius, pixels.
    pub radius: Option<f64>,
    /// ω or why not.
    pub outcome: Result<Estimate, Failure>,
    /// The outcomes of [`MeasureOptions::also`]'s methods on the same tracks.
    pub also: Vec<(Method, Result<Estimate, Failure>)>,
}

/// CSV header of `spinbench measure` (column names shared with `truth.csv`).
pub const CSV_HEADER: &str = "sphere,frame_start,frame_end,time_s,center_x_px,center_y_px,radius_px,omega_x,omega_y,omega_z,omega_rad_s,stickers,residual,status,detail";

impl WindowResult {
    /// One CSV row (no newline); ω fields empty on failure, whose `detail`
    /// says why with its numbers.
    pub fn csv_row(&self) -> String {
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
        let head = format!(
            "{},{},{},{:.9},{},{},{}",
            self.sphere.map(|s| s.to_string()).unwrap_or_default(),
            self.frame_start,
            self.frame_end,
            self.time_s,
            opt(self.center.map(|c| c.x)),
            opt(self.center.map(|c| c.y)),
            opt(self.radius),
        );
        match &self.outcome {
            Ok(e) => format!(
                "{head},{:.9},{:.9},{:.9},{:.9},{},{:.6e},ok,",
                e.omega.x,
                e.omega.y,
                e.omega.z,
                e.omega.length(),
                e.stickers,
                e.residual
            ),
            // The failure's numbers in words (quoted: they hold commas).
            Err(f) => format!(
                "{head},,,,,,,{},\"{}\"",
                f.name(),
                f.to_string().replace('"', "\"\"")
            ),
        }
    }
}

/// One sphere as seen in the latest frame (see [`Measurer::latest`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SphereView {
    /// Sphere id.
    pub id: usize,
    /// Detected circle.
    pub circle: Circle,
    /// Stickers: (track id, blob).
    pub stickers: Vec<(usize, Blob)>,
    /// Latest ω estimate (rad/s, camera frame), if any window succeeded.
    pub omega: Option<DVec3>,
}

/// One frame's observation of one sphere.
#[derive(Debug, Clone)]
struct FrameObs {
    index: u32,
    time_s: f64,
    circle: Result<Circle, f64>,
    /// When the sphere was not found: the best candidate refused, if any.
    refused: Option<sphere::Refused>,
    /// (track id, blob).
    blobs: Vec<(usize, Blob)>,
    largest_blob: usize,
    ambiguous: usize,
    /// No marker class has been learned for the sphere yet.
    no_markers: bool,
}

#[derive(Debug, Clone)]
struct SphereState {
    id: usize,
    last: Circle,
    velocity: DVec2,
    history: VecDeque<FrameObs>,
    omega: Option<DVec3>,
    next_track: usize,
    missing: u32,
    /// The sphere's surface and marker classes, once learned.
    model: Option<markers::SurfaceModel>,
    /// Free-fit radii of the latest frames (at most 2 windows), pixels: the
    /// sphere's size for frames that see only part of its limb.
    radii: VecDeque<f64>,
}

/// Streaming measurement over a sequence.
#[derive(Debug, Clone)]
pub struct Measurer {
    opts: MeasureOptions,
    spheres: Vec<SphereState>,
    next_id: usize,
    frames_seen: usize,
    /// The first frame's size and bit depth.
    size: Option<((u32, u32), u8)>,
    /// Marker classes learned, per sphere id, in the order learned.
    learned: Vec<(usize, String)>,
    /// Fewest and most stickers seen on a sphere in one frame.
    blob_range: Option<(usize, usize)>,
    /// The white level in use, and whether it was detected from the data.
    white: Option<(u16, bool)>,
}

/// Errors that stop a measurement (as opposed to per-window failures).
#[derive(Debug, Clone, PartialEq)]
pub enum MeasureError {
    /// Occurs when a frame's size differs from the first frame's.
    FrameSizeMismatch {
        /// Frame index.
        frame: u32,
        /// Expected width × height.
        expected: (u32, u32),
        /// Found width × height.
        found: (u32, u32),
    },
    /// Occurs when a frame's bit depth differs from the first frame's (a
    /// folder mixing two exports of a recording, say).
    BitDepthMismatch {
        /// Frame index.
        frame: u32,
        /// The first frame's bits per sample.
        expected: u8,
        /// This frame's.
        found: u8,
    },
    /// Occurs when a frame's samples do not match its size (a [`Frame`]
    /// built by hand).
    BadFrame {
        /// Frame index.
        frame: u32,
        /// What is wrong.
        message: String,
    },
    /// Occurs when the options are out of range.
    BadOptions(String),
}

impl fmt::Display for MeasureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeasureError::FrameSizeMismatch {
                frame,
                expected,
                found,
            } => write!(
                f,
                "frame {frame}: size {}x{} differs from the first frame's {}x{}",
                found.0, found.1, expected.0, expected.1
            ),
            MeasureError::BitDepthMismatch {
                frame,
                expected,
                found,
            } => write!(
                f,
                "frame {frame}: {found}-bit samples differ from the first frame's {expected}-bit"
            ),
            MeasureError::BadFrame { frame, message } => write!(f, "frame {frame}: {message}"),
            MeasureError::BadOptions(m) => write!(f, "bad options: {m}"),
        }
    }
}

impl std::error::Error for MeasureError {}

impl Measurer {
    /// A measurer with the given options.
    ///
    /// # Errors
    /// [`MeasureError::BadOptions`] for a non-positive fps or a window < 2.
    pub fn new(opts: MeasureOptions) -> Result<Measurer, MeasureError> {
        if !(opts.fps.is_finite() && opts.fps > 0.0) {
            return Err(MeasureError::BadOptions(format!(
                "fps must be > 0, got {}",
                opts.fps
            )));
        }
        if opts.window < 2 {
            return Err(MeasureError::BadOptions(format!(
                "window must be >= 2, got {}",
                opts.window
            )));
        }
        Ok(Measurer {
            opts,
            spheres: Vec::new(),
            next_id: 0,
            frames_seen: 0,
            size: None,
            learned: Vec::new(),
            blob_range: None,
            white: None,
        })
    }

    /// The options.
    pub fn options(&self) -> &MeasureOptions {
        &self.opts
    }

    /// The marker classes learned so far, per sphere id (one entry per
    /// sphere, made the frame its model was learned), e.g. `(0, "red + dark")`.
    pub fn markers_learned(&self) -> &[(usize, String)] {
        &self.learned
    }

    /// Fewest and most stickers found on one sphere in one frame, over the
    /// frames where its markers were known.
    pub fn stickers_per_frame(&self) -> Option<(usize, usize)> {
        self.blob_range
    }

    /// The white level in use (the largest sample value, which maps to 255
    /// in 8-bit units) and whether it was detected from the first frame
    /// rather than given or implied by the bit depth; `None` before the
    /// first frame.
    pub fn white_level(&self) -> Option<(u16, bool)> {
        self.white
    }

    /// Frames of observations held (summed over spheres): bounded by
    /// `window × spheres in view`, whatever the sequence length.
    pub fn held_frames(&self) -> usize {
        self.spheres.iter().map(|s| s.history.len()).sum()
    }

    /// Processes the next frame; returns the windows it completes.
    /// Frame times are `index / fps` (the frame's own `time_s` is ignored so
    /// files and renders are treated alike).
    ///
    /// # Errors
    /// [`MeasureError::FrameSizeMismatch`], [`MeasureError::BitDepthMismatch`]
    /// or [`MeasureError::BadFrame`]; the measurer is unchanged by a refused
    /// frame.
    pub fn push(&mut self, frame: &Frame) -> Result<Vec<WindowResult>, MeasureError> {
        let size = (frame.width, frame.height);
        let samples = frame.width as u64 * frame.height as u64 * 3;
        if frame.data.len() as u64 != samples {
            return Err(MeasureError::BadFrame {
                frame: frame.index,
                message: format!(
                    "{} samples for {}x{} RGB (need {samples})",
                    frame.data.len(),
                    frame.width,
                    frame.height,
                ),
            });
        }
        let bits = frame.bit_depth();
        match self.size {
            None => self.size = Some((size, bits)),
            Some((s, _)) if s != size => {
                return Err(MeasureError::FrameSizeMismatch {
                    frame: frame.index,
                    expected: s,
                    found: size,
                });
            }
            Some((_, first)) if first != bits => {
                return Err(MeasureError::BitDepthMismatch {
                    frame: frame.index,
                    expected: first,
                    found: bits,
                });
            }
            _ => {}
        }
        let time_s = if self.opts.frame_times {
            frame.time_s
        } else {
            frame.index as f64 / self.opts.fps
        };
        if !time_s.is_finite() {
            return Err(MeasureError::BadFrame {
                frame: frame.index,
                message: format!("time {time_s} s is not a number"),
            });
        }
        let (white, _) = *self
            .white
            .get_or_insert_with(|| match self.opts.white_level {
                Some(w) => (w.max(1), false),
                None => detect_white(frame),
            });
        let planes = Image::with_white(frame, white);
        let circles = self.locate(&planes, frame.index, time_s);
        let mut out = Vec::new();
        if self.spheres.is_empty() {
            let (best_support, best) = circles.err().unwrap_or((0.0, None));
            out.push(WindowResult {
                sphere: None,
                frame_start: frame.index,
                frame_end: frame.index,
                time_s,
                center: None,
                radius: None,
                also: Vec::new(),
                outcome: Err(Failure::SphereNotFound {
                    frame: frame.index,
                    best_support,
                    min_support: self.opts.sphere.min_support,
                    best,
                }),
            });
        }
        self.frames_seen += 1;
        for s in 0..self.spheres.len() {
            self.observe(s, &planes, frame.index);
            if let Some(w) = self.window(s) {
                out.push(w);
            }
        }
        Ok(out)
    }

    /// What was found in the latest frame, for drawing an overlay: per
    /// sphere its id, circle, stickers (track id, blob) and latest ω.
    pub fn latest(&self) -> Vec<SphereView> {
        self.spheres
            .iter()
            .filter_map(|s| {
                let h = s.history.back()?;
                Some(SphereView {
                    id: s.id,
                    circle: h.circle.ok()?,
                    stickers: h.blobs.clone(),
                    omega: s.omega,
                })
            })
            .collect()
    }

    /// Call after the last frame: reports spheres whose sequence was shorter
    /// than one window.
    pub fn finish(&self) -> Vec<WindowResult> {
        if self.frames_seen >= self.opts.window {
            return Vec::new();
        }
        self.spheres
            .iter()
            .map(|s| WindowResult {
                sphere: Some(s.id),
                frame_start: s.history.front().map(|h| h.index).unwrap_or(0),
                frame_end: s.history.back().map(|h| h.index).unwrap_or(0),
                time_s: 0.0,
                center: Some(s.last.center),
                radius: Some(s.last.radius),
                also: Vec::new(),
                outcome: Err(Failure::TooFewFrames {
                    got: self.frames_seen,
                    need: self.opts.window,
                }),
            })
            .collect()
    }

    /// Tracks known spheres, runs full detection when needed, and records
    /// each sphere's circle for this frame in its pending state. Returns the
    /// best support reached when nothing at all was found.
    fn locate(
        &mut self,
        planes: &Image,
        index: u32,
        time_s: f64,
    ) -> Result<(), (f64, Option<sphere::Refused>)> {
        let o = &self.opts.sphere;
        let mut tracked: Vec<Option<(Circle, f64)>> = self
            .spheres
            .iter()
            .map(|s| {
                let predicted = Circle {
                    center: s.last.center + s.velocity,
                    ..s.last
                };
                // (The median: a frame whose free fit a sticker at the limb
                // pulled does not shift the size of the next ones.)
                let size = (!s.radii.is_empty()).then(|| {
                    let mut r: Vec<f64> = s.radii.iter().copied().collect();
                    let mid = r.len() / 2;
                    *r.select_nth_unstable_by(mid, f64::total_cmp).1
                });
                sphere::track_sized(planes, &predicted, size, o)
            })
            .collect();
        let need_full = self.spheres.is_empty()
            || tracked.iter().any(Option::is_none)
            || self
                .frames_seen
                .is_multiple_of(self.opts.redetect_every.max(1));
        let mut best_support = 0.0;
        let mut refused: Option<sphere::Refused> = None;
        if need_full {
            match sphere::detect(planes, o) {
                Ok(found) => {
                    for c in found {
                        // Same sphere as a known one (tracked or lost)?
                        let near = self.spheres.iter().position(|s| {
                            (s.last.center + s.velocity - c.center).length() < 0.5 * s.last.radius
                        });
                        match near {
                            Some(k) if tracked[k].is_none() => tracked[k] = Some((c, c.radius)),
                            Some(_) => {}
                            None => {
                                self.spheres.push(SphereState {
                                    id: self.next_id,
                                    last: c,
                                    velocity: DVec2::ZERO,
                                    history: VecDeque::new(),
                                    omega: None,
                                    next_track: 0,
                                    missing: 0,
                                    model: None,
                                    radii: VecDeque::new(),
                                });
                                self.next_id += 1;
                                tracked.push(Some((c, c.radius)));
                            }
                        }
                    }
                }
                Err(SphereError::NotFound {
                    best_support: b,
                    best,
                    ..
                }) => {
                    best_support = b;
                    refused = best;
                }
                Err(_) => {}
            }
        }
        for (s, c) in self.spheres.iter_mut().zip(tracked) {
            let circle = match c {
                Some((c, free)) => {
                    s.radii.push_back(free);
                    while s.radii.len() > 2 * self.opts.window {
                        s.radii.pop_front();
                    }
                    if s.missing == 0 && !s.history.is_empty() {
                        s.velocity = c.center - s.last.center;
                    }
                    s.last = c;
                    s.missing = 0;
                    Ok(c)
                }
                None => {
                    s.missing += 1;
                    Err(best_support)
                }
            };
            s.history.push_back(FrameObs {
                index,
                time_s,
                circle,
                blobs: Vec::new(),
                largest_blob: 0,
                ambiguous: 0,
                no_markers: false,
                refused: if circle.is_err() { refused } else { None },
            });
            while s.history.len() > self.opts.window {
                s.history.pop_front();
            }
        }
        // Forget spheres lost for a whole window.
        let window = self.opts.window as u32;
        self.spheres.retain(|s| s.missing <= window);
        if self.spheres.is_empty() {
            Err((best_support, refused))
        } else {
            Ok(())
        }
    }

    /// Segments sphere `s`'s stickers in this frame and links them to the
    /// previous frame's.
    fn observe(&mut self, s: usize, planes: &Image, index: u32) {
        let opts = &self.opts;
        let learned = &mut self.learned;
        let range = &mut self.blob_range;
        let st = &mut self.spheres[s];
        let n = st.history.len();
        let Some(cur) = st.history.back_mut() else {
            return;
        };
        let Ok(circle) = cur.circle else { return };
        debug_assert_eq!(cur.index, index);
        let cur_time = cur.time_s;
        // With pinhole intrinsics the lift comes from a cone fitted to the
        // limb rays (a circle is not a perspective outline, least of all
        // part of one cut by the frame edge); else from the circle.
        let pinhole = matches!(opts.lifter, Lifter::Pinhole { .. });
        let lift = pinhole
            .then(|| sphere::limb_points(planes, &circle, &opts.sphere))
            .flatten()
            .and_then(|limb| lift::fit_cone_to_limb(&opts.lifter, &circle, &limb))
            .and_then(|cone| opts.lifter.for_cone(&cone))
            .unwrap_or_else(|| opts.lifter.for_circle(&circle));
        // The surface model is learned once per sphere, on the first frame
        // where a marker class is found (the fixed-colour rules need none).
        if st.model.is_none() && opts.stickers.rule == stickers::ColorRule::Surface {
            st.model = stickers::learn(planes, &circle, &lift, &opts.stickers)
                .filter(|m| !m.classes.is_empty());
            if let Some(m) = &st.model {
                learned.push((st.id, m.describe()));
            }
        }
        let all =
            stickers::stickers_lifted(planes, &circle, &lift, st.model.as_ref(), &opts.stickers);
        cur.largest_blob = all.iter().map(|b| b.area_px).max().unwrap_or(0);
        cur.no_markers = opts.stickers.rule == stickers::ColorRule::Surface && st.model.is_none();
        if !cur.no_markers {
            let (lo, hi) = range.unwrap_or((usize::MAX, 0));
            *range = Some((lo.min(all.len()), hi.max(all.len())));
        }
        // Link to the previous observation, if it is at most
        // `max_gap_frames` frames before (a dropped frame), predicting the
        // rotation over the real interval.
        let mut dt = 0.0;
        let prev: Option<Vec<(usize, DVec3, u8)>> = if n >= 2 {
            let p = &st.history[n - 2];
            dt = cur_time - p.time_s;
            let near = p.index < index && index - p.index <= 1 + opts.max_gap_frames;
            (near && p.circle.is_ok() && dt > 0.0).then(|| {
                p.blobs
                    .iter()
                    .map(|(id, b)| (*id, b.surface_dir, b.class))
                    .collect()
            })
        } else {
            None
        };
        let dirs: Vec<DVec3> = all.iter().map(|b| b.surface_dir).collect();
        let classes: Vec<u8> = all.iter().map(|b| b.class).collect();
        let rotation = st
            .omega
            .map(|w| DQuat::from_scaled_axis(w * dt))
            .unwrap_or(DQuat::IDENTITY);
        let (ids, ambiguous) = match prev {
            Some(prev) => {
                let pdirs: Vec<DVec3> = prev.iter().map(|(_, d, _)| *d).collect();
                let pclasses: Vec<u8> = prev.iter().map(|(_, _, c)| *c).collect();
                let links = track::link(
                    (&pdirs, &pclasses),
                    (&dirs, &classes),
                    rotation,
                    &opts.track,
                );
                let ids: Vec<usize> = links
                    .from
                    .iter()
                    .map(|f| match f {
                        Some(i) => prev[*i].0,
                        None => {
                            st.next_track += 1;
                            st.next_track - 1
                        }
                    })
                    .collect();
                (ids, links.ambiguous)
            }
            None => {
                let ids = (0..dirs.len())
                    .map(|_| {
                        st.next_track += 1;
                        st.next_track - 1
                    })
                    .collect();
                (ids, 0)
            }
        };
        let Some(cur) = st.history.back_mut() else {
            return;
        };
        cur.blobs = ids.into_iter().zip(all).collect();
        cur.ambiguous = ambiguous;
    }

    /// The window ending at sphere `s`'s latest frame, once it is full.
    fn window(&mut self, s: usize) -> Option<WindowResult> {
        let k = self.opts.window;
        let st = &self.spheres[s];
        if st.history.len() < k {
            return None;
        }
        let h = &st.history;
        let (first, last) = (h[0].index, h[k - 1].index);
        let time_s = 0.5 * (h[0].time_s + h[k - 1].time_s);
        let circles: Vec<Circle> = h.iter().filter_map(|o| o.circle.ok()).collect();
        let center = (!circles.is_empty())
            .then(|| circles.iter().map(|c| c.center).sum::<DVec2>() / circles.len() as f64);
        let radius = (!circles.is_empty())
            .then(|| circles.iter().map(|c| c.radius).sum::<f64>() / circles.len() as f64);
        let outcome = self.estimate(s, self.opts.method);
        let also = self
            .opts
            .also
            .iter()
            .map(|&m| (m, self.estimate(s, m)))
            .collect();
        let st = &mut self.spheres[s];
        if let Ok(e) = &outcome {
            st.omega = Some(e.omega);
        }
        Some(WindowResult {
            sphere: Some(st.id),
            frame_start: first,
            frame_end: last,
            time_s,
            center,
            radius,
            outcome,
            also,
        })
    }

    fn estimate(&self, s: usize, method: Method) -> Result<Estimate, Failure> {
        let o = &self.opts;
        let h = &self.spheres[s].history;
        if let Some(miss) = h.iter().find(|f| f.circle.is_err()) {
            return Err(Failure::SphereNotFound {
                frame: miss.index,
                best_support: miss.circle.err().unwrap_or(0.0),
                min_support: o.sphere.min_support,
                best: miss.refused,
            });
        }
        let seen: usize = h.iter().map(|f| f.blobs.len()).sum();
        if seen == 0 && h.iter().all(|f| f.no_markers) {
            return Err(Failure::NoMarkers {
                looked_for: o
                    .stickers
                    .markers
                    .iter()
                    .map(|m| m.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        if seen == 0 {
            return Err(Failure::TooFewStickerPixels {
                count: h.iter().map(|f| f.largest_blob).max().unwrap_or(0),
                minimum: o.stickers.min_area_px,
            });
        }
        let usable: usize = h
            .iter()
            .map(|f| f.blobs.iter().filter(|(_, b)| b.usable()).count())
            .sum();
        if usable == 0 {
            return Err(Failure::StickerAtLimb { count: seen });
        }
        let ambiguous: usize = h.iter().map(|f| f.ambiguous).sum();
        let attempted: usize = h
            .iter()
            .take(h.len().saturating_sub(1))
            .map(|f| f.blobs.len())
            .sum();
        let too_ambiguous = Failure::TrackAmbiguous {
            count: ambiguous,
            attempted,
            misfit: None,
        };
        // Aliasing: when stickers move about as far per frame as they are
        // apart, nearest-neighbour links turn ambiguous in numbers (measured:
        // none at 7°/frame, 30 % at 50°/frame with 37° spacing). Past the
        // threshold the surviving links are as likely wrong as right, and a
        // fit on them gives a confident, wrong ω; refuse the window instead.
        if ambiguous > 0
            && ambiguous as f64 > o.track.max_ambiguous_fraction * attempted.max(1) as f64
        {
            return Err(too_ambiguous);
        }
        // Tracks over the window: surface centres, and the paper's lifted 2D means.
        let mut ids: Vec<usize> = h
            .iter()
            .flat_map(|f| f.blobs.iter().map(|(id, _)| *id))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        let build = |paper: bool| -> Vec<Track> {
            ids.iter()
                .map(|id| {
                    h.iter()
                        .filter_map(|f| {
                            f.blobs
                                .iter()
                                .find(|(i, b)| i == id && b.usable())
                                .map(|(_, b)| {
                                    (f.time_s, if paper { b.mean_dir } else { b.surface_dir })
                                })
                        })
                        .collect::<Track>()
                })
                .filter(|t| t.len() >= 2)
                .collect()
        };
        let tracks = build(false);

        if tracks.is_empty() {
            return Err(if ambiguous > 0 {
                too_ambiguous
            } else {
                Failure::TooFewFrames { got: 1, need: 2 }
            });
        }
        let tls = |tracks: &[Track]| -> Result<Estimate, Failure> {
            let r = h
                .iter()
                .filter_map(|f| f.circle.ok())
                .map(|c| c.radius)
                .fold(0.0, f64::max);
            let floor = o.centroid_floor_px / r.max(1.0);
            let (axis, kept) = axis::tls_fit(tracks, floor).map_err(Failure::from_fit)?;
            let kept: Vec<Track> = kept.into_iter().map(|i| tracks[i].clone()).collect();
            let (w, res) = axis::speed(axis, &kept).map_err(Failure::from_fit)?;
            Ok(Estimate {
                omega: axis * w,
                stickers: kept.len(),
                residual: res,
                method: Method::Tls,
            })
        };
        let rigid = |tracks: &[Track]| -> Result<Estimate, Failure> {
            let (w, res) = axis::rigid_omega(tracks).map_err(Failure::from_fit)?;
            // One constant ω through every frame (the average above is its start).
            let (w, res) = constant_rate::refine(tracks, w).unwrap_or((w, res));
            Ok(Estimate {
                omega: w,
                stickers: tracks.len(),
                residual: res,
                method: Method::Rigid,
            })
        };
        let paper = || -> Result<Estimate, Failure> {
            let t = build(true);
            let Some(longest) = t.iter().max_by_key(|t| t.len()) else {
                return Err(Failure::TooFewFrames { got: 1, need: 3 });
            };
            if longest.len() < 3 {
                return Err(Failure::TooFewFrames {
                    got: longest.len(),
                    need: 3,
                });
            }
            let axis = axis::paper_axis(longest, o.paper_limit_deg).map_err(Failure::from_fit)?;
            let (w, res) =
                axis::speed(axis, std::slice::from_ref(longest)).map_err(Failure::from_fit)?;
            Ok(Estimate {
                omega: axis * w,
                stickers: 1,
                residual: res,
                method: Method::Paper,
            })
        };
        let result = match method {
            Method::Paper => paper(),
            Method::Tls => tls(&tracks),
            Method::Rigid => rigid(&tracks),
            // The paper's fit is tls restricted to one track: where tls finds
            // the data degenerate, the paper's answer would only look precise.
            Method::Auto => tls(&tracks).or_else(|e| rigid(&tracks).map_err(|_| e)),
        };
        // Links that join different stickers (aliasing) still give an ω, a
        // confident wrong one; they betray themselves by fitting badly.
        let result = result.and_then(|e| {
            if e.residual > o.track.max_misfit {
                Err(Failure::TrackAmbiguous {
                    count: ambiguous,
                    attempted,
                    misfit: Some(e.residual),
                })
            } else {
                Ok(e)
            }
        });
        result.map_err(|e| match e {
            Failure::TooFewFrames { .. } | Failure::DegenerateFit { .. } if ambiguous > 0 => {
                too_ambiguous
            }
            other => other,
        })
    }
}

/// The white level of a sequence from its first frame: the bit depth's
/// largest value, except 16-bit samples whose largest fits 10, 12 or 14
/// bits (a camera's 10–14-bit data in a 16-bit file). Returns it and
/// whether it was detected (narrower than the file's depth).
fn detect_white(frame: &Frame) -> (u16, bool) {
    let full = frame.max_value();
    if frame.bit_depth() != 16 {
        return (full, false);
    }
    let top = match &frame.data {
        crate::frame::Samples::Sixteen(d) => d.iter().copied().max().unwrap_or(0),
        crate::frame::Samples::Eight(_) => return (full, false),
    };
    for bits in [10u32, 12, 14] {
        let w = ((1u32 << bits) - 1) as u16;
        if top <= w {
            return (w, true);
        }
    }
    (full, false)
}

/// Measures a whole in-memory sequence; a convenience over [`Measurer`].
///
/// # Errors
/// [`MeasureError`] for bad options or mismatched frame sizes.
pub fn measure_frames(
    frames: &[Frame],
    opts: MeasureOptions,
) -> Result<Vec<WindowResult>, MeasureError> {
    let mut m = Measurer::new(opts)?;
    let mut out = Vec::new();
    for f in frames {
        out.extend(m.push(f)?);
    }
    out.extend(m.finish());
    Ok(out)
}

//! Measuring a recording ([`crate::input::Recording`]) frame by frame:
//! the loop the CLI, a Rust program and Python share. A [`RecordingRun`]
//! reads each planned frame, pushes it at its crop origin and yields the
//! windows it finished and the orientations it found, then, last, what the
//! measurer still held. Only one frame is in memory at a time.
//!
//! What it decides for the caller: the frames' times are the plan's
//! (file names, timestamps, pages), crops are allowed when the timing
//! gave origins, and a focal length given in pixels becomes a pinhole
//! about the centre of the first frame (its size is known only then).

use std::path::PathBuf;

use glam::DVec2;

use crate::frame::{Frame, FrameError};
use crate::geom::{Pinhole, principal_point};
use crate::input::{Frames, Planned, Recording};

use super::lift::Lifter;
use super::{MeasureError, MeasureOptions, Measurer, OrientationRow, WindowResult};

/// What one step of a run gave: the frame read (none for the closing
/// step), the windows finished and the orientations found.
pub struct Step {
    /// The frame's plan (none for the closing step).
    pub planned: Option<Planned>,
    /// The frame (none for the closing step).
    pub frame: Option<Frame>,
    /// Windows finished by this frame (or, closing, all still held).
    pub rows: Vec<WindowResult>,
    /// Per-frame orientations found (with a sticker layout).
    pub orientations: Vec<OrientationRow>,
}

/// Why a run stopped early, with the windows measured before it (to be
/// written first: nothing measured is lost).
#[derive(Debug)]
pub struct RunError {
    /// The windows the measurer held when the run stopped.
    pub rows: Vec<WindowResult>,
    /// What stopped it.
    pub kind: RunErrorKind,
}

/// What stopped a run.
#[derive(Debug)]
pub enum RunErrorKind {
    /// The options were refused (before any frame).
    Options(MeasureError),
    /// A frame could not be read.
    Frame(FrameError),
    /// A frame could not be measured (a size that does not match, say).
    Measure {
        /// The frame's file.
        path: PathBuf,
        /// Why.
        error: MeasureError,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            RunErrorKind::Options(e) => e.fmt(f),
            RunErrorKind::Frame(e) => e.fmt(f),
            RunErrorKind::Measure { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for RunError {}

/// A recording being measured: iterate it for its [`Step`]s.
pub struct RecordingRun<'a> {
    frames: Frames<'a>,
    opts: MeasureOptions,
    focal_px: Option<f64>,
    measurer: Option<Measurer>,
    done: bool,
}

impl<'a> RecordingRun<'a> {
    /// A run of `recording` with `opts` (its frame times and crops set from
    /// the recording), through a pinhole of `focal_px` pixels about the
    /// frames' centre when given.
    pub fn new(recording: &'a Recording, mut opts: MeasureOptions, focal_px: Option<f64>) -> Self {
        opts.frame_times = true;
        opts.crops |= recording.has_origins();
        RecordingRun {
            frames: recording.frames(),
            opts,
            focal_px,
            measurer: None,
            done: false,
        }
    }

    /// The measurer (none before the first frame): its lens, white level
    /// and stickers learned, for the closing notes.
    pub fn measurer(&self) -> Option<&Measurer> {
        self.measurer.as_ref()
    }

    /// Gives back a step's frame once it is no longer needed, so that
    /// the next frames are decoded into its buffer (optional: a frame
    /// dropped is only freed).
    pub fn recycle(&mut self, frame: Frame) {
        self.frames.recycle(frame);
    }

    /// The measurer, for what only the whole run knows (sightings).
    pub fn into_measurer(self) -> Option<Measurer> {
        self.measurer
    }

    fn stop(&mut self, kind: RunErrorKind) -> RunError {
        self.done = true;
        RunError {
            rows: self
                .measurer
                .as_mut()
                .map(Measurer::release)
                .unwrap_or_default(),
            kind,
        }
    }

    /// The measurer, made at the first frame (whose size places a given
    /// focal length's principal point).
    fn measurer_for(&mut self, frame: &Frame, origin: DVec2) -> Result<&mut Measurer, RunError> {
        let m = match self.measurer.take() {
            Some(m) => m,
            None => {
                let opts = options_for_frame(self.opts.clone(), self.focal_px, frame, origin);
                Measurer::new(opts).map_err(|e| self.stop(RunErrorKind::Options(e)))?
            }
        };
        Ok(self.measurer.insert(m))
    }
}

/// `opts` for frames like `frame`, whose pixel (0, 0) lies at `origin` of
/// the full frame (a crop's origin; zero for whole frames): a focal length
/// given in pixels becomes a pinhole about `opts.principal_px`, or else
/// about the frame's centre (the principal point needs its size; of a
/// crop, the ball is then taken to lie on the axis); else the options stay
/// as they are.
pub fn options_for_frame(
    mut opts: MeasureOptions,
    focal_px: Option<f64>,
    frame: &Frame,
    origin: DVec2,
) -> MeasureOptions {
    if let Some(f) = focal_px {
        let (cx, cy) = principal_point(frame.width, frame.height);
        let principal = opts.principal_px.unwrap_or(origin + DVec2::new(cx, cy));
        opts.lifter = Lifter::Pinhole(Pinhole::from_focal_px(f, principal));
    }
    opts
}

impl Iterator for RecordingRun<'_> {
    type Item = Result<Step, RunError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let Some((planned, frame)) = self.frames.next() else {
            self.done = true;
            let m = self.measurer.as_mut()?;
            return Some(Ok(Step {
                planned: None,
                frame: None,
                rows: m.finish(),
                orientations: m.take_orientations(),
            }));
        };
        let frame = match frame {
            Ok(f) => f,
            Err(e) => return Some(Err(self.stop(RunErrorKind::Frame(e)))),
        };
        let origin = planned
            .origin
            .map_or(DVec2::ZERO, |(x, y)| DVec2::new(x, y));
        let m = match self.measurer_for(&frame, origin) {
            Ok(m) => m,
            Err(e) => return Some(Err(e)),
        };
        match m.push_at(&frame, origin) {
            Ok(rows) => {
                let orientations = m.take_orientations();
                Some(Ok(Step {
                    planned: Some(planned),
                    frame: Some(frame),
                    rows,
                    orientations,
                }))
            }
            Err(error) => {
                let path = planned.path.clone();
                Some(Err(self.stop(RunErrorKind::Measure { path, error })))
            }
        }
    }
}

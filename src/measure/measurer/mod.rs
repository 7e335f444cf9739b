//! The streaming state: frames in one at a time, one window of
//! observations per sphere held, windows out.

use std::collections::VecDeque;

use glam::{DVec2, DVec3};

use super::image::Image;
use super::lift::Lifter;
pub(super) use super::observation::FrameObs;
use super::sphere::Circle;
use super::stickers;
use super::{Failure, MeasureError, MeasureOptions, Method, SphereView, WindowResult};
use crate::frame::Frame;

mod forward;
mod lens;
mod locate;
mod observe;
mod windows;

use windows::window;
pub(super) use windows::window_of;

pub use lens::LENS_FRAMES;

#[derive(Debug, Clone)]
pub(super) struct SphereState {
    id: usize,
    last: Circle,
    velocity: DVec2,
    history: VecDeque<FrameObs>,
    omega: Option<DVec3>,
    next_track: usize,
    missing: u32,
    /// The sphere's surface and sticker classes, once learned.
    model: Option<stickers::SurfaceModel>,
    /// Free-fit radii of the latest frames (at most 2 windows), pixels: the
    /// sphere's size for frames that see only part of its limb.
    radii: VecDeque<f64>,
    /// Found (and tracked) in the frame's chroma, not its luminance: a
    /// coloured bead as bright as the grey wall behind it.
    chroma: bool,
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
    /// Sticker classes learned, per sphere id, in the order learned.
    learned: Vec<(usize, String)>,
    /// Fewest and most stickers seen on a sphere in one frame.
    blob_range: Option<(usize, usize)>,
    /// The white level in use, and whether it was detected from the data.
    white: Option<WhiteLevel>,
    /// The latest frame's crop origin in the full frame, pixels.
    origin: DVec2,
    /// Per-frame orientations against the layout, not yet taken.
    orientations: Vec<OrientationRow>,
    /// Per-frame whole stickers (with `opts.sightings`), not yet taken.
    sightings: Vec<super::known_layout::Sighting>,
    /// The lens: known, being estimated from the first frames, or decided.
    lens: lens::LensState,
    /// Full detections run so far (the chroma is searched every few).
    full_detections: u32,
    /// Each sphere's appearance in its first [`RECURRENCE_FRAMES`] frames
    /// (by id), for the recurrence check.
    appearances: std::collections::BTreeMap<usize, Vec<super::recurrence::Appearance>>,
    /// Windows made but not yet given out: growing over the frames after
    /// them, or behind one that is.
    waiting: std::collections::VecDeque<forward::Waiting>,
    /// Each sphere's last answer given out (ω's bits), so that a window
    /// grown over frames that added no mark is not given again.
    given: std::collections::BTreeMap<usize, [u64; 3]>,
}

/// Frames per sphere kept for the recurrence check: 400 frames of a
/// 21 × 21 grid (about 0.6 MB per sphere) hold two turns down to
/// 2°/frame.
pub const RECURRENCE_FRAMES: usize = 400;

/// One frame's orientation of one sphere against the sticker layout (see
/// [`Measurer::take_orientations`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationRow {
    /// Frame number.
    pub frame: u32,
    /// Sphere id.
    pub sphere: usize,
    /// Frame time, s.
    pub time_s: f64,
    /// `camera_from_body`, when the frame was oriented.
    pub orientation: Option<super::known_layout::Orientation>,
    /// Whole stickers seen.
    pub seen: usize,
}

impl Measurer {
    /// A measurer with the given options.
    ///
    /// # Errors
    /// [`MeasureError::BadOptions`] for a non-positive fps, a window < 2, or
    /// method `layout` without a layout.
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
        let layout_named = opts.method == Method::Layout
            || opts.also.contains(&Method::Layout)
            || opts.link_method == Method::Layout;
        if layout_named && opts.layout.is_none() {
            return Err(MeasureError::BadOptions(
                "method layout needs the ball's marker layout (MeasureOptions::layout)".into(),
            ));
        }
        let lens = lens::LensState::new(&opts);
        let mut opts = opts;
        // (The outlines' ellipses are lens evidence: fitted while it is
        // estimated.)
        opts.sphere.axes = matches!(lens, lens::LensState::Estimating(_));
        Ok(Measurer {
            opts,
            spheres: Vec::new(),
            next_id: 0,
            frames_seen: 0,
            size: None,
            learned: Vec::new(),
            blob_range: None,
            orientations: Vec::new(),
            sightings: Vec::new(),
            white: None,
            origin: DVec2::ZERO,
            lens,
            appearances: Default::default(),
            full_detections: 0,
            waiting: forward::none(),
            given: Default::default(),
        })
    }

    /// The options.
    pub fn options(&self) -> &MeasureOptions {
        &self.opts
    }

    /// The sticker classes learned so far, per sphere id (one entry per
    /// sphere, made the frame its model was learned), e.g. `(0, "red + dark")`.
    pub fn stickers_learned(&self) -> &[(usize, String)] {
        &self.learned
    }

    /// Fewest and most stickers found on one sphere in one frame, over the
    /// frames where its stickers were known.
    pub fn stickers_per_frame(&self) -> Option<(usize, usize)> {
        self.blob_range
    }

    /// The white level in use; `None` before the first frame.
    pub fn white_level(&self) -> Option<WhiteLevel> {
        self.white
    }

    /// Frames of observations held (summed over spheres): bounded by
    /// the longest window ([`MeasureOptions::longest_window`]) × spheres in
    /// view, whatever the sequence length.
    pub fn held_frames(&self) -> usize {
        self.spheres.iter().map(|s| s.history.len()).sum()
    }

    /// Processes the next frame; returns the windows it completes (a
    /// window of a sphere's first frames that cannot answer waits for the
    /// frames after it, and the windows made after it wait with it: see
    /// [`MeasureOptions::max_window`]).
    /// Frame times are `index / fps` (the frame's own `time_s` is ignored so
    /// files and renders are treated alike).
    ///
    /// # Errors
    /// [`MeasureError::FrameSizeMismatch`], [`MeasureError::BitDepthMismatch`]
    /// or [`MeasureError::BadFrame`]; the measurer is unchanged by a refused
    /// frame.
    pub fn push(&mut self, frame: &Frame) -> Result<Vec<WindowResult>, MeasureError> {
        self.push_at(frame, DVec2::ZERO)
    }

    /// [`push`](Self::push) for a frame that is a crop of the full sensor
    /// frame whose pixel (0, 0) lies at `origin` (full-frame pixels): the
    /// spheres are tracked, and their centres reported, in full-frame
    /// pixels, and a pinhole lift keeps its principal point in the full
    /// frame. With [`MeasureOptions::crops`] the crops may differ in size.
    ///
    /// # Errors
    /// As [`push`](Self::push).
    pub fn push_at(
        &mut self,
        frame: &Frame,
        origin: DVec2,
    ) -> Result<Vec<WindowResult>, MeasureError> {
        let (time_s, white) = self.admit(frame, origin)?;
        let image = Image::with_white(frame, white);
        // Work in this frame's pixels, keep state in full-frame ones.
        self.shift(-origin, false);
        self.origin = origin;
        let circles = self.locate(&image, frame.index, time_s);
        let mut out = Vec::new();
        if self.spheres.is_empty() {
            let (best_support, best) = circles.err().unwrap_or((0.0, None));
            out.push(WindowResult {
                sphere: None,
                frame_start: frame.index,
                frame_end: frame.index,
                time_s,
                reach: (frame.index, frame.index),
                center: None,
                radius: None,
                velocity: None,
                also: Vec::new(),
                lens: None,
                uncertain: false,
                outcome: Err(Failure::SphereNotFound {
                    frame: frame.index,
                    best_support,
                    min_support: self.opts.sphere.min_support,
                    best,
                }),
            });
        }
        self.frames_seen += 1;
        let lifter = match self.opts.lifter {
            Lifter::Pinhole(camera) => Lifter::Pinhole(camera.cropped(origin)),
            other => other,
        };
        self.observe_all(&image, frame.index, &lifter);
        self.shift(origin, true);
        out.extend(self.windows());
        if let Some(WindowResult {
            outcome: Err(Failure::SphereNotFound { best: Some(b), .. }),
            ..
        }) = out.first_mut()
        {
            b.circle.center += origin;
        }
        let out = self.hold_while_estimating(frame, out);
        let out = self.forward(out);
        Ok(self.stamp(out))
    }

    /// Checks a frame before it changes anything: a finite crop origin,
    /// samples for its size, the first frame's size (unless crops) and bit
    /// depth, a finite time. Returns its time and the white level in use
    /// (detected from the first frame unless given).
    fn admit(&mut self, frame: &Frame, origin: DVec2) -> Result<(f64, u16), MeasureError> {
        let bad = |message: String| MeasureError::BadFrame {
            frame: frame.index,
            message,
        };
        if !origin.is_finite() {
            return Err(bad(format!("crop origin {origin} is not a number")));
        }
        let size = (frame.width, frame.height);
        let samples = frame.width as u64 * frame.height as u64 * 3;
        if frame.data.len() as u64 != samples {
            return Err(bad(format!(
                "{} samples for {}x{} RGB (need {samples})",
                frame.data.len(),
                frame.width,
                frame.height,
            )));
        }
        let bits = frame.bit_depth();
        match self.size {
            Some((s, _)) if s != size && !self.opts.crops => {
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
            return Err(bad(format!("time {time_s} s is not a number")));
        }
        self.size.get_or_insert((size, bits));
        let white = self
            .white
            .get_or_insert_with(|| match self.opts.white_level {
                Some(w) => WhiteLevel {
                    level: w.max(1),
                    inferred: false,
                },
                None => detect_white(frame),
            })
            .level;
        Ok((time_s, white))
    }

    /// Moves each sphere's last circle (and with `latest`, this frame's
    /// observation) by `d` pixels: between full-frame pixels and the
    /// current frame's.
    fn shift(&mut self, d: DVec2, latest: bool) {
        for s in &mut self.spheres {
            s.last.center += d;
            if let Some(obs) = s.history.back_mut().filter(|_| latest) {
                if let Ok(c) = &mut obs.circle {
                    c.center += d;
                }
                if let Some(r) = &mut obs.refused {
                    r.circle.center += d;
                }
            }
        }
    }

    /// The ids of the spheres found in the latest frame.
    pub fn found(&self) -> Vec<usize> {
        (self.spheres.iter())
            .filter(|s| s.history.back().is_some_and(|h| h.circle.is_ok()))
            .map(|s| s.id)
            .collect()
    }

    /// What was found in the latest frame, for drawing an overlay: per
    /// sphere its id, circle, stickers (track id, blob) and latest ω.
    pub fn latest(&self) -> Vec<SphereView> {
        self.spheres
            .iter()
            .filter_map(|s| {
                let h = s.history.back()?;
                let mut circle = h.circle.ok()?;
                // (In the latest frame's own pixels, for drawing on it.)
                circle.center -= self.origin;
                Some(SphereView {
                    id: s.id,
                    circle,
                    stickers: h.blobs.clone(),
                    omega: s.omega,
                })
            })
            .collect()
    }

    /// Call after the last frame: the windows still held while the lens
    /// was being estimated or waiting for frames after them, and the
    /// spheres whose sequence was shorter than one window.
    pub fn finish(&mut self) -> Vec<WindowResult> {
        let held = self.decide_lens();
        let mut out = self.forward(held);
        out.extend(self.flush());
        if self.frames_seen < self.opts.window {
            out.extend(self.too_short());
        }
        self.stamp(out)
    }

    /// The spheres whose sequence was shorter than one window.
    fn too_short(&self) -> Vec<WindowResult> {
        self.spheres
            .iter()
            .map(|s| {
                let index = |o: Option<&FrameObs>| o.map_or(0, |h| h.index);
                let (first, last) = (index(s.history.front()), index(s.history.back()));
                WindowResult {
                    sphere: Some(s.id),
                    frame_start: first,
                    frame_end: last,
                    time_s: 0.0,
                    reach: (first, last),
                    center: Some(s.last.center),
                    radius: Some(s.last.radius),
                    velocity: None,
                    also: Vec::new(),
                    lens: None,
                    uncertain: false,
                    outcome: Err(Failure::TooFewFrames {
                        got: self.frames_seen,
                        need: self.opts.window,
                    }),
                }
            })
            .collect()
    }

    /// The last frame of sphere `id`'s appearances once all
    /// `RECURRENCE_FRAMES` of them are gathered (`None` before): the turns
    /// of [`Measurer::turns`] end by then, so windows that start later are
    /// not compared with them and need not be kept for it.
    pub fn recurrence_last_frame(&self, id: usize) -> Option<u32> {
        let a = self.appearances.get(&id)?;
        (a.len() >= RECURRENCE_FRAMES)
            .then(|| a.last().map(|x| x.index))
            .flatten()
    }

    /// Each sphere's turns (by id): the lags after which its image repeats,
    /// from its first `RECURRENCE_FRAMES` frames (empty for a sphere seen
    /// for less than a turn). See [`recurrence`](super::recurrence).
    pub fn turns(&self) -> Vec<(usize, Vec<super::recurrence::Turn>)> {
        self.appearances
            .iter()
            .map(|(id, a)| (*id, super::recurrence::turns(a)))
            .collect()
    }

    /// The per-frame orientations found since the last call (with a sticker
    /// layout; empty without one), in frame order.
    pub fn take_orientations(&mut self) -> Vec<OrientationRow> {
        std::mem::take(&mut self.orientations)
    }

    /// The whole stickers seen per frame and sphere since the last call,
    /// with their track ids (with [`MeasureOptions::sightings`]; empty
    /// without), in frame order: the input of
    /// [`learn`](super::known_layout::learn::learn).
    pub fn take_sightings(&mut self) -> Vec<super::known_layout::Sighting> {
        std::mem::take(&mut self.sightings)
    }

    /// The windows ending at each sphere's latest frame, once full (in
    /// parallel when there are several spheres), in sphere order.
    fn windows(&mut self) -> Vec<WindowResult> {
        use rayon::prelude::{IntoParallelRefMutIterator, ParallelIterator};
        let opts = &self.opts;
        if self.spheres.len() >= observe::PARALLEL_SPHERES {
            let done: Vec<Option<WindowResult>> = self
                .spheres
                .par_iter_mut()
                .map(|st| window(st, opts))
                .collect();
            done.into_iter().flatten().collect()
        } else {
            self.spheres
                .iter_mut()
                .filter_map(|st| window(st, opts))
                .collect()
        }
    }
}

/// The white level in use: the largest sample value, which maps to 255 in
/// 8-bit units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WhiteLevel {
    /// The level.
    pub level: u16,
    /// Detected from the first frame (narrower than the file's depth)
    /// rather than given or implied by the bit depth.
    pub inferred: bool,
}

/// The white level of a sequence from its first frame: the bit depth's
/// largest value, except 16-bit samples whose largest fits 10, 12 or 14
/// bits (a camera's 10–14-bit data in a 16-bit file), inferred.
fn detect_white(frame: &Frame) -> WhiteLevel {
    let full = WhiteLevel {
        level: frame.max_value(),
        inferred: false,
    };
    if frame.bit_depth() != 16 {
        return full;
    }
    let top = match &frame.data {
        crate::frame::Samples::Sixteen(d) => d.iter().copied().max().unwrap_or(0),
        crate::frame::Samples::Eight(_) => return full,
    };
    for bits in [10u32, 12, 14] {
        let level = ((1u32 << bits) - 1) as u16;
        if top <= level {
            return WhiteLevel {
                level,
                inferred: true,
            };
        }
    }
    full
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
        // (Orientations, found with a layout, are the caller's to take;
        // unasked for here, they are dropped so memory stays flat.)
        m.take_orientations();
    }
    out.extend(m.finish());
    Ok(out)
}

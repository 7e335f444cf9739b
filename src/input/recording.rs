//! A recording as the user names it: paths (a folder, image files, or one
//! multi-page TIFF stack) and their timing, planned once into the frames
//! to read, with their numbers, times and crop origins, and read one frame
//! at a time (a stack stays open, one page in memory). The one path the
//! CLI, a Rust program and Python take from files to frames.

use std::path::{Path, PathBuf};

use crate::frame::{Frame, FrameError, FrameErrorKind};

use super::ahead::Ahead;
use super::photron::{PhotronFile, is_photron};
use super::times::{Clash, number_by_time};
use super::video::{VideoInfo, VideoReader, is_video};
use super::{
    InputError, Plan, PlanIter, Planned, TiffStack, Timing, file_name, list_frames, plan_frames,
    plan_stack, skipped_files,
};

/// Why a recording could not be opened.
#[derive(Debug)]
pub enum RecordingError {
    /// The paths name no readable image (see [`InputError`]).
    Input(InputError),
    /// A TIFF stack's pages could not be counted.
    Frame(FrameError),
    /// The frames cannot be timed (duplicate numbers, an incomplete
    /// timestamps file, times that do not increase).
    Timing(String),
}

impl std::fmt::Display for RecordingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordingError::Input(e) => e.fmt(f),
            RecordingError::Frame(e) => e.fmt(f),
            RecordingError::Timing(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for RecordingError {}

/// The frames of a recording, planned: what to read, in order, and what
/// the user should know about them.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The frames to read, in time order.
    pub plan: Plan,
    /// Notes for the user: files skipped as not images, the numbering, gaps.
    pub notes: Vec<String>,
}

impl Recording {
    /// Plans the frames of `paths` (a folder in natural order, non-images
    /// skipped; image files in the order given; or one TIFF stack, page by
    /// page) at `fps`, their numbers and times from `timing`.
    ///
    /// # Errors
    /// [`RecordingError`] for missing or image-less paths, an unreadable
    /// stack, or frames that cannot be timed.
    pub fn open(paths: &[PathBuf], fps: f64, timing: &Timing) -> Result<Recording, RecordingError> {
        if let Some(camera) = photron_of(paths) {
            return Recording::photron(&camera, fps, timing);
        }
        if let [one] = paths
            && is_video(one)
        {
            return Recording::video(one, fps, timing);
        }
        let files = list_frames(paths).map_err(RecordingError::Input)?;
        let skipped = skipped_files(paths);
        let stack_pages = match files.as_slice() {
            [one] if is_tiff(one) => TiffStack::count_pages(one).map_err(RecordingError::Frame)?,
            _ => 1,
        };
        let (plan, mut notes) = if stack_pages > 1 {
            plan_stack(&files[0], stack_pages, fps, timing)
        } else {
            plan_frames(&files, fps, timing)
        }
        .map_err(RecordingError::Timing)?;
        if !skipped.is_empty() {
            let names: Vec<String> = skipped.iter().take(4).map(|p| file_name(p)).collect();
            notes.insert(
                0,
                format!(
                    "frames: skipped {} files that are not images ({}{})",
                    skipped.len(),
                    names.join(", "),
                    if skipped.len() > 4 { ", ..." } else { "" }
                ),
            );
        }
        Ok(Recording {
            plan: Plan::listed(plan),
            notes,
        })
    }

    /// A Photron recording (`.cihx`/`.cih` with its `.mraw`): frame `k`
    /// of the file is the camera's frame `start + k` counted from the
    /// trigger, at `(start + k) / rate` s from it (numbered from 0 when the
    /// first saved frame is before the trigger).
    fn photron(path: &Path, fps: f64, timing: &Timing) -> Result<Recording, RecordingError> {
        let h = PhotronFile::open(path)
            .map_err(RecordingError::Frame)?
            .header;
        if timing.timestamps.is_some() || timing.ns_names {
            return Err(RecordingError::Timing(format!(
                "{}: a Photron recording's times come from its header, not --timestamps or --names",
                path.display()
            )));
        }
        if ((fps - h.fps) / h.fps).abs() > 1e-3 {
            return Err(RecordingError::Timing(format!(
                "{}: the camera recorded at {} fps; give --fps {}",
                path.display(),
                h.fps,
                h.fps
            )));
        }
        let offset = if h.start_frame >= 0 {
            h.start_frame as u64
        } else {
            0
        };
        let plan = Plan::pages(path.to_path_buf(), h.frames, offset, h.start_frame, h.fps);
        let notes = vec![format!(
            "frames: a Photron recording ({}), {} frames of {}x{} at {} bits ({} used), {} fps, the first saved {} frames from the trigger",
            if h.camera.is_empty() {
                "camera unnamed"
            } else {
                &h.camera
            },
            h.frames,
            h.width,
            h.height,
            h.bits,
            h.effective_bits,
            h.fps,
            h.start_frame
        )];
        Ok(Recording { plan, notes })
    }

    /// A video file (through ffmpeg): its frames in presentation order at
    /// the container's timestamps, numbered by frame periods of `fps` (a
    /// dropped frame is a gap). A video whose frames are not `1 / fps`
    /// apart in the median (a phone's slow motion, stored to play at 30
    /// fps) has its times scaled so that they are, and a note says so; a
    /// variable frame rate is noted too.
    fn video(path: &Path, fps: f64, timing: &Timing) -> Result<Recording, RecordingError> {
        if timing.timestamps.is_some() || timing.ns_names {
            return Err(RecordingError::Timing(format!(
                "{}: a video's times come from its container, not --timestamps or --names",
                path.display()
            )));
        }
        let info = VideoInfo::probe(path).map_err(RecordingError::Frame)?;
        let mut notes = vec![format!(
            "frames: a video of {} frames, {}x{}, {:.3} s by its timestamps",
            info.times_s.len(),
            info.width,
            info.height,
            info.times_s.last().copied().unwrap_or(0.0)
        )];
        let dt: Vec<f64> = info.times_s.windows(2).map(|w| w[1] - w[0]).collect();
        let mut times = info.times_s.clone();
        if let Some(med) = crate::stats::median(&dt).filter(|m| *m > 0.0) {
            let scale = 1.0 / (med * fps);
            if (scale - 1.0).abs() > 0.05 {
                notes.push(format!(
                    "frames: the video's timestamps are {:.3} ms apart ({:.2} fps), --fps says {fps}: read as slow motion, times scaled by {scale:.3}",
                    med * 1e3,
                    1.0 / med
                ));
                times.iter_mut().for_each(|t| *t *= scale);
            }
        }
        if let Some(v) = info.variable_rate() {
            notes.push(format!("frames: {v}"));
        }
        let numbers = number_by_time(&times, fps).map_err(|e| {
            RecordingError::Timing(match e {
                Clash::Beyond(i) => {
                    format!("{}: frame {i} lies beyond 2^32 frames", path.display())
                }
                Clash::Same(i, j) => format!(
                    "{}: frames {i} and {j} are within one frame period at {fps} fps (check --fps)",
                    path.display()
                ),
            })
        })?;
        let plan = (0..times.len())
            .map(|k| Planned {
                path: path.to_path_buf(),
                page: Some(k as u32),
                number: numbers[k],
                time_s: times[k],
                origin: None,
            })
            .collect();
        super::times::finish(plan, notes)
            .map(|(plan, notes)| Recording {
                plan: Plan::listed(plan),
                notes,
            })
            .map_err(RecordingError::Timing)
    }

    /// Keeps the planned frames numbered `start..=end` (either end open),
    /// and of those every `every`-th, in order; the frames keep their
    /// numbers and times. Adds a note when it drops any.
    ///
    /// # Errors
    /// A message when no frame is left, or `every` is 0.
    pub fn select(
        &mut self,
        start: Option<u32>,
        end: Option<u32>,
        every: u32,
    ) -> Result<(), String> {
        if every == 0 {
            return Err("--every must be at least 1".into());
        }
        let before = self.plan.len();
        let (lo, hi) = (start.unwrap_or(0), end.unwrap_or(u32::MAX));
        self.plan.select(lo, hi, every as usize);
        if self.plan.is_empty() {
            return Err(format!(
                "no frame left of {before}: --start {lo}, --end {hi}, --every {every} select none"
            ));
        }
        if self.plan.len() < before {
            let number = |i: usize| self.plan.get(i).map_or(0, |p| p.number);
            self.notes.push(format!(
                "frames: {} of {before} selected (frames {}..{}, every {every})",
                self.plan.len(),
                number(0),
                number(self.plan.len() - 1)
            ));
        }
        Ok(())
    }

    /// Whether the timing gave crop origins (the frames are crops of a
    /// larger frame).
    pub fn has_origins(&self) -> bool {
        (self.plan.as_listed()).is_some_and(|v| v.iter().any(|p| p.origin.is_some()))
    }

    /// The frames, read in plan order, each with its plan. Image files are
    /// decoded ahead by up to [`DECODERS`](super::ahead::DECODERS)
    /// threads (at most three frames ahead each, so memory stays flat), a
    /// stack page by page.
    pub fn frames(&self) -> Frames<'_> {
        let files = (self.plan.shared_list()).filter(|v| v.iter().all(|p| p.page.is_none()));
        Frames {
            plan: self.plan.iter(),
            stack: None,
            camera: None,
            video: None,
            ahead: files.and_then(Ahead::start),
        }
    }
}

/// The Photron header or frames file `paths` name: one such file, or a
/// folder holding one header and no images.
fn photron_of(paths: &[PathBuf]) -> Option<PathBuf> {
    let [one] = paths else { return None };
    if one.is_file() {
        return is_photron(one).then(|| one.clone());
    }
    let entries: Vec<PathBuf> = std::fs::read_dir(one)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    if entries.iter().any(|p| super::is_image(p)) {
        return None;
    }
    let headers: Vec<&PathBuf> = (entries.iter())
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("cihx") || e.eq_ignore_ascii_case("cih"))
        })
        .collect();
    match headers.as_slice() {
        [h] => Some((*h).clone()),
        _ => None,
    }
}

/// Whether `p` names a TIFF file.
fn is_tiff(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"))
}

/// The frames of a [`Recording`], read as they are asked for.
pub struct Frames<'a> {
    plan: PlanIter<'a>,
    stack: Option<TiffStack>,
    camera: Option<PhotronFile>,
    video: Option<VideoReader>,
    ahead: Option<Ahead>,
}

impl Iterator for Frames<'_> {
    type Item = (Planned, Result<Frame, FrameError>);

    fn next(&mut self) -> Option<Self::Item> {
        let p = self.plan.next()?;
        let frame = match self.ahead.as_mut().and_then(Ahead::next) {
            Some(f) => f,
            None => self.read(&p),
        };
        Some((p, frame))
    }
}

impl Frames<'_> {
    /// Gives back a frame read and no longer needed: its buffer is decoded
    /// into again (image files decoded ahead; otherwise it is freed).
    pub fn recycle(&mut self, frame: Frame) {
        if let Some(a) = &self.ahead {
            a.recycle(frame);
        }
    }

    fn read(&mut self, p: &Planned) -> Result<Frame, FrameError> {
        let Some(page) = p.page else {
            return Frame::load(&p.path, p.number, p.time_s);
        };
        if is_video(&p.path) {
            let video = match &mut self.video {
                Some(v) => v,
                None => self.video.insert(VideoReader::open(&p.path)?),
            };
            return video.frame(page, p.number, p.time_s);
        }
        if is_photron(&p.path) {
            let camera = match &mut self.camera {
                Some(c) => c,
                None => self.camera.insert(PhotronFile::open(&p.path)?),
            };
            return camera.frame(page, p.number, p.time_s);
        }
        let stack = match &mut self.stack {
            Some(s) => s,
            None => self.stack.insert(TiffStack::open(&p.path)?),
        };
        // Pages are planned in page order (times increase with the page).
        loop {
            let (next, frame) = (stack.next_page(), stack.next_frame(p.number, p.time_s));
            match frame {
                Some(Err(e)) => return Err(e),
                Some(Ok(f)) if next == Some(page) => return Ok(f),
                Some(Ok(_)) => continue,
                None => {
                    return Err(FrameError {
                        path: p.path.clone(),
                        kind: FrameErrorKind::Decode(format!(
                            "page {page} is past the stack's end"
                        )),
                    });
                }
            }
        }
    }
}

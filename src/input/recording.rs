//! A recording as the user names it: paths (a folder, image files, or one
//! multi-page TIFF stack) and their timing, planned once into the frames
//! to read, with their numbers, times and crop origins, and read one frame
//! at a time (a stack stays open, one page in memory). The one path the
//! CLI, a Rust program and Python take from files to frames.

use std::path::{Path, PathBuf};

use crate::frame::{Frame, FrameError, FrameErrorKind};

use super::{
    InputError, Planned, TiffStack, Timing, file_name, list_frames, plan_frames, plan_stack,
    skipped_files,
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
    pub plan: Vec<Planned>,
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
        Ok(Recording { plan, notes })
    }

    /// Whether the timing gave crop origins (the frames are crops of a
    /// larger frame).
    pub fn has_origins(&self) -> bool {
        self.plan.iter().any(|p| p.origin.is_some())
    }

    /// The frames, read one at a time in plan order, each with its plan.
    pub fn frames(&self) -> Frames<'_> {
        Frames {
            plan: self.plan.iter(),
            stack: None,
        }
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
    plan: std::slice::Iter<'a, Planned>,
    stack: Option<TiffStack>,
}

impl<'a> Iterator for Frames<'a> {
    type Item = (&'a Planned, Result<Frame, FrameError>);

    fn next(&mut self) -> Option<Self::Item> {
        let p = self.plan.next()?;
        Some((p, self.read(p)))
    }
}

impl Frames<'_> {
    fn read(&mut self, p: &Planned) -> Result<Frame, FrameError> {
        let Some(page) = p.page else {
            return Frame::load(&p.path, p.number, p.time_s);
        };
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

//! One frame's observation of one sphere: what the measurer keeps of each
//! frame (its circle, its marks lifted onto the sphere and linked, their
//! orientation against a layout) and what a window's estimate reads. A
//! room of its own, below both (the measurer fills it, the estimators
//! read it).

use super::sphere::{self, Circle};
use super::stickers::Blob;

/// One frame's observation of one sphere.
#[derive(Debug, Clone)]
pub(super) struct FrameObs {
    pub(super) index: u32,
    pub(super) time_s: f64,
    pub(super) circle: Result<Circle, f64>,
    /// When the sphere was not found: the best candidate refused, if any.
    pub(super) refused: Option<Box<sphere::Refused>>,
    /// (track id, blob).
    pub(super) blobs: Vec<(usize, Blob)>,
    pub(super) largest_blob: usize,
    pub(super) ambiguous: usize,
    /// No sticker class has been learned for the sphere yet.
    pub(super) no_markers: bool,
    /// With a sticker layout: the frame's orientation, found once when the
    /// frame is observed (each window it belongs to reuses it).
    pub(super) orientation: Option<super::known_layout::Orientation>,
}

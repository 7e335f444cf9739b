//! Why a window gave no ω ([`Failure`], per window, in the output) and
//! what stops a measurement altogether ([`MeasureError`]).

use std::fmt;

use super::estimators::FitError;
use super::sphere;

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
        best: Option<Box<sphere::Refused>>,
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
    /// the stickers asked for would (a colour not on the sphere, say).
    NoMarkers {
        /// The stickers looked for, as the user named them.
        looked_for: String,
    },
    /// Occurs when every sticker in the window is cut by the limb.
    StickerAtLimb {
        /// Stickers seen, all at the limb.
        count: usize,
    },
    /// Occurs when the motion cannot be followed without guessing: the
    /// stickers' links across frames, or (with a sticker layout) the spin
    /// between oriented frames.
    TrackAmbiguous(Ambiguity),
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
    /// Occurs, with a sticker layout, when fewer than two frames of the
    /// window could be oriented against it (too few whole stickers seen, or
    /// none matching the layout).
    LayoutUnmatched {
        /// Frames of the window oriented.
        oriented: usize,
        /// Frames in the window.
        frames: usize,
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

/// What [`Failure::TrackAmbiguous`] could not tell apart.
#[derive(Debug, Clone, PartialEq)]
pub enum Ambiguity {
    /// The stickers could not be linked across frames without guessing
    /// (aliasing: they move about as far as they are apart).
    Links {
        /// Ambiguous links in the window.
        count: usize,
        /// Links attempted (stickers of each frame but the last, matched
        /// forward).
        attempted: usize,
        /// When the links fitted one rotation badly: the RMS misfit (arc on
        /// the unit sphere), which is what aliased links look like.
        misfit: Option<f64>,
    },
    /// With a sticker layout: several spins under the top speed explain the
    /// window's orientations equally well (equal frame steps cannot tell
    /// aliases apart).
    Spins {
        /// The candidate speeds, rpm, best first.
        candidates_rpm: Vec<f64>,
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
            Failure::TrackAmbiguous(_) => "track_ambiguous",
            Failure::TooFewFrames { .. } => "too_few_frames",
            Failure::DegenerateFit { .. } => "degenerate_fit",
            Failure::AxisInImagePlane { .. } => "axis_in_image_plane",
            Failure::LayoutUnmatched { .. } => "layout_unmatched",
        }
    }

    pub(super) fn from_fit(e: FitError) -> Failure {
        match e {
            FitError::TooFewPoints { got, need } => Failure::TooFewFrames { got, need },
            FitError::Degenerate { rank } => Failure::DegenerateFit { rank },
            FitError::AxisInImagePlane {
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
            // (Nothing to refine: no circle in the radius range at all, as
            // when a crop cuts the ball's limb off on every side.)
            Failure::SphereNotFound {
                frame,
                best_support,
                best: None,
                ..
            } if *best_support <= 0.0 => write!(
                f,
                "frame {frame}: sphere not found (no circle candidate in the radius range)"
            ),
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
            Failure::TrackAmbiguous(Ambiguity::Links {
                count,
                attempted,
                misfit: None,
            }) => write!(f, "{count} of {attempted} sticker links ambiguous"),
            Failure::TrackAmbiguous(Ambiguity::Links {
                misfit: Some(m), ..
            }) => write!(
                f,
                "sticker links disagree with one rotation by {m:.3} sphere radii (aliasing: \
                 stickers move about their spacing per frame)"
            ),
            Failure::TooFewFrames { got, need } => write!(f, "too few frames ({got}, need {need})"),
            Failure::DegenerateFit { rank } => write!(f, "degenerate fit (rank {rank})"),
            Failure::LayoutUnmatched { oriented, frames } => write!(
                f,
                "{oriented} of {frames} frames matched the marker layout (need {})",
                super::estimate::MIN_ORIENTED
            ),
            Failure::TrackAmbiguous(Ambiguity::Spins { candidates_rpm }) => write!(
                f,
                "spin aliased: {} speeds under the top speed fit as well ({} rpm); give a lower --max-rpm or uneven frame times",
                candidates_rpm.len(),
                candidates_rpm
                    .iter()
                    .map(|c| format!("{c:.0}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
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
    /// Occurs when a frame's samples do not match its size (a [`Frame`](crate::frame::Frame)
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
                "frame {frame}: size {}x{} differs from the first frame's {}x{} \
                 (for a sequence of crops, say so: --crops)",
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

#[cfg(test)]
mod tests {
    use super::Failure;

    /// A frame with no circle at all says so, rather than "support 0.00".
    #[test]
    fn a_frame_without_any_circle_says_so() {
        let none = Failure::SphereNotFound {
            frame: 3,
            best_support: 0.0,
            min_support: 0.3,
            best: None,
        };
        assert_eq!(
            none.to_string(),
            "frame 3: sphere not found (no circle candidate in the radius range)"
        );
        let weak = Failure::SphereNotFound {
            frame: 3,
            best_support: 0.12,
            min_support: 0.3,
            best: None,
        };
        assert_eq!(
            weak.to_string(),
            "frame 3: sphere not found (limb support 0.12 < 0.30)"
        );
    }
}

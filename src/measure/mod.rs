//! The measurement: frames in, ω per sphere per window out (or a typed
//! failure that says why). Never sees ground truth.
//!
//! Stages (each a module with its options struct):
//! [`sphere`] (Hough, peaks, sub-pixel limb fit, tracking) →
//! [`stickers`] (colour mask, labels, blob centres) → [`lift`] (pixel →
//! sphere point) → [`link`] (link stickers across frames) → [`estimators`]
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

pub mod beads;
mod drift;
mod estimate;
pub mod estimators;
mod failure;
pub mod image;
pub mod jumps;
pub mod known_layout;
pub mod lens;
pub mod lift;
pub mod link;
mod measurer;
mod observation;
mod options;
pub mod recording;
pub mod recurrence;
pub mod settings;
pub mod sphere;
mod spread;
pub mod stickers;
mod window;

pub use failure::{Ambiguity, Failure, MeasureError};
pub use measurer::{LENS_FRAMES, Measurer, OrientationRow, WhiteLevel, measure_frames};
pub use options::{MeasureOptions, Method, Tolerance};
pub use recording::{RecordingRun, RunError, RunErrorKind, Step, options_for_frame};
pub use settings::{PrepareError, SettingError, Settings};
pub use window::{
    CSV_HEADER, Estimate, Interval, LensUsed, MeasureRow, SphereView, Spread, WindowResult,
};

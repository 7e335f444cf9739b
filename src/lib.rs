//! # spinbench
//!
//! Validates and tunes the image-based method of Lin & Yang for measuring the
//! 3D angular velocity of a sphere from the coloured stickers glued on it.
//!
//! The crate follows the data flow:
//! scene → render → frames → measure → sweep → report.
//! - [`scene`]: a rig as an experimentalist describes it (TOML), validated.
//! - [`render`]: a ray tracer turning a scene into the frames a high-speed
//!   camera would record; [`truth`] gives the exact ground truth beside them,
//!   and [`sequence`] writes both to a folder.
//! - [`frame`]: one image plus its time, and image file formats.
//! - [`measure`]: the paper's algorithm and better estimators beside it,
//!   from frames (rendered or from a real camera) to ω per sphere per window.
//! - [`overlay`]: frames annotated with what was found, for a person to check.
//! - [`input`]: a real camera's image sequence (folder or file list).
//! - [`sweep`]: the only code that compares measurements with the truth;
//!   [`report`] turns its `cells.csv` into a self-contained HTML page.
//!
//! Conventions (pixels, frames, units) are in [`geom`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod frame;
pub mod geom;
pub mod input;
pub mod measure;
pub mod overlay;
pub mod render;
pub mod report;
pub mod scene;
pub mod sequence;
pub mod sweep;
pub mod truth;

pub use frame::Frame;
pub use render::Renderer;
pub use scene::Scene;

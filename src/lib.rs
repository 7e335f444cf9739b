//! # spinbench
//!
//! Validates and tunes the image-based method of Lin & Yang for measuring the
//! 3D angular velocity of a sphere from the coloured stickers glued on it:
//! C.-C. Lin and F.-L. Yang, "A new image processing algorithm for
//! three-dimensional angular velocity measurement and its application in a
//! granular avalanche" (Department of Mechanical Engineering, National
//! Taiwan University; original research paper; our copy of the text names
//! neither venue nor year). Our copy stops after its eq. 2; where it is
//! silent, the choices made are written beside the code that makes them.
//!
//! Measuring frames takes a [`Measurer`]: push frames one at a time, get
//! one [`WindowResult`] per sphere per finished window:
//!
//! ```
//! use spinbench::{MeasureOptions, Measurer, Renderer, Scene};
//!
//! let scene = Scene::from_toml(r#"
//!     [camera]
//!     kind = "orthographic"
//!     width = 200
//!     height = 160
//!     mm_per_px = 0.25
//!     fps = 500
//!     frames = 6
//!     [[spheres]]
//!     diameter_mm = 30
//!     spin = { polar_deg = 30, deg_per_frame = 6 }
//!     [[spheres.stickers]]
//!     count = 16
//!     diameter_mm = 4
//!     color = [0.8, 0.2, 0.6]
//! "#, None).unwrap();
//! let frames = Renderer::new(&scene);
//! let mut m = Measurer::new(MeasureOptions::new(500.0)).unwrap();
//! let mut windows = Vec::new();
//! for k in 0..6 {
//!     windows.extend(m.push(&frames.frame(k)).unwrap());
//! }
//! // Frames 0-4 and 1-5: two windows, each with ω or a typed failure.
//! assert_eq!(windows.len(), 2);
//! let truth = scene.omega_camera(0, 0.0);
//! let w = windows[0].outcome.as_ref().unwrap().omega;
//! assert!((w.length() - truth.length()).abs() < 0.02 * truth.length());
//! ```
//!
//! A recording on disk (a folder, image files, a TIFF stack, a camera
//! file or a video, timed by its file names, a timestamps file or `fps`)
//! takes the path `spinbench measure` and the Python package take:
//! [`measure::Settings`] holds the flags (with their defaults) and makes
//! the options and the planned [`input::Recording`],
//! [`measure::RecordingRun`] reads and measures its frames one at a time:
//!
//! ```
//! use spinbench::Scene;
//! use spinbench::measure::{RecordingRun, Settings};
//!
//! # let scene = Scene::from_toml(r#"
//! #     [camera]
//! #     kind = "orthographic"
//! #     width = 200
//! #     height = 160
//! #     mm_per_px = 0.25
//! #     fps = 500
//! #     frames = 6
//! #     [[spheres]]
//! #     diameter_mm = 30
//! #     spin = { polar_deg = 30, deg_per_frame = 6 }
//! #     [[spheres.stickers]]
//! #     count = 16
//! #     diameter_mm = 4
//! #     color = [0.8, 0.2, 0.6]
//! # "#, None).unwrap();
//! # let dir = std::env::temp_dir().join(format!("spinbench-doc-{}", std::process::id()));
//! # spinbench::sequence::write_sequence(&scene, &dir, |_, _| {}).unwrap();
//! // `dir` holds img0000.png ... img0005.png (and the truth beside them).
//! let mut settings = Settings::new(500.0); // `spinbench measure --fps 500`
//! settings.window = 5; // --window 5 (the default)
//! let recording = settings.recording(&[dir.clone()]).unwrap();
//! assert_eq!(recording.plan.len(), 6);
//! let (opts, focal_px) = (settings.options().unwrap(), settings.focal().unwrap());
//! let mut windows = Vec::new();
//! for step in RecordingRun::new(&recording, opts, focal_px) {
//!     windows.extend(step.unwrap().rows);
//! }
//! assert_eq!(windows.len(), 2);
//! let truth = scene.omega_camera(0, 0.0).length();
//! let w = windows[0].outcome.as_ref().unwrap().omega.length();
//! assert!((w - truth).abs() < 0.02 * truth);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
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
//! - [`input`]: a real camera's recording (a folder, a file list or a TIFF
//!   stack, and its timing), read a frame at a time.
//! - [`sweep`]: the only code that compares measurements with the truth,
//!   writing the bench's [`tables`]; [`report`], the stage after it, turns
//!   a sweep folder's `cells.csv` into a self-contained HTML page.
//!
//! - [`stats`]: medians, quantiles and rate intervals, shared by every stage.
//!
//! Conventions (pixels, frames, units) are in [`geom`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod frame;
pub mod geom;
pub mod input;
pub mod layout_file;
pub mod measure;
pub mod overlay;
pub mod render;
pub mod report;
pub mod scene;
pub mod sequence;
pub mod stats;
pub mod sweep;
pub mod tables;
pub mod truth;

pub use frame::Frame;
pub use measure::stickers::kind::StickerKind;
pub use measure::{
    Estimate, Failure, MeasureError, MeasureOptions, Measurer, Method, WindowResult, measure_frames,
};
pub use render::Renderer;
pub use scene::Scene;

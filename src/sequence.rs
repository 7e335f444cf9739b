//! Rendering a whole sequence to a folder: frames, ground truth and the scene.
//!
//! Takes a validated scene and an output folder, writes
//! `scene.toml` (the scene used), `frame_00000.png` …, `truth.csv` and
//! `stickers.csv`, `layout_0.csv`… (each ball's sticker layout; dropped frames have neither a file nor truth rows;
//! a monochrome sensor's frames are grey PNGs). The scene copy is written first and each frame's rows are
//! flushed as soon as the frame is saved, so an interrupted run keeps every
//! finished frame with its truth.

use crate::layout_file::LayoutSticker;
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::frame::FrameError;
use crate::render::Renderer;
use crate::scene::Scene;
use crate::truth::{STICKER_HEADER, TRUTH_HEADER, frame_truth};

/// A failure while writing a rendered sequence.
#[derive(Debug)]
pub enum WriteError {
    /// Occurs when the output folder or a file in it cannot be created or written.
    Io {
        /// The path involved.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Occurs when a frame cannot be encoded or saved.
    Frame(FrameError),
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            WriteError::Frame(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for WriteError {}

/// A ball's stickers as the rows of its sticker layout file (body-frame
/// directions, angular diameters, colours as `R,G,B` 0-255).
pub fn stickers_of(sphere: &crate::scene::Sphere) -> Vec<LayoutSticker> {
    sphere
        .stickers
        .iter()
        .enumerate()
        .map(|(i, k)| LayoutSticker {
            sticker: i,
            x: k.direction.x,
            y: k.direction.y,
            z: k.direction.z,
            diameter_deg: Some((2.0 * k.angular_radius).to_degrees()),
            color: Some(format!(
                "{:.0},{:.0},{:.0}",
                255.0 * k.color.x,
                255.0 * k.color.y,
                255.0 * k.color.z
            )),
        })
        .collect()
}

/// File name of frame `index`: `frame_00000.png`.
pub fn frame_name(index: u32) -> String {
    format!("frame_{index:05}.png")
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> WriteError + '_ {
    move |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Renders every frame of `scene` into `dir` (created if missing), calling
/// `progress(done, total)` after each frame.
///
/// # Errors
/// [`WriteError`] naming the path that could not be written; what was
/// written before stays on disk.
pub fn write_sequence(
    scene: &Scene,
    dir: &Path,
    mut progress: impl FnMut(u32, u32),
) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, scene.to_toml()).map_err(io(&scene_path))?;
    let truth_path = dir.join("truth.csv");
    let sticker_path = dir.join("stickers.csv");
    let mut truth = BufWriter::new(File::create(&truth_path).map_err(io(&truth_path))?);
    let mut stickers = BufWriter::new(File::create(&sticker_path).map_err(io(&sticker_path))?);
    writeln!(truth, "{TRUTH_HEADER}").map_err(io(&truth_path))?;
    writeln!(stickers, "{STICKER_HEADER}").map_err(io(&sticker_path))?;
    // Each ball's sticker layout, for `measure --layout`.
    // (A ball with fewer than 3 stickers has no layout to match.)
    for (i, sphere) in scene.spheres.iter().enumerate() {
        let stickers = stickers_of(sphere);
        if stickers.len() >= 3 {
            let p = dir.join(format!("layout_{i}.csv"));
            std::fs::write(&p, crate::layout_file::to_csv(&stickers)).map_err(io(&p))?;
        }
    }
    let renderer = Renderer::new(scene);
    let total = scene.camera.frames;
    for index in 0..total {
        if !scene.camera.is_written(index) {
            progress(index + 1, total);
            continue;
        }
        let frame = renderer.frame(index);
        let path = dir.join(frame_name(index));
        if scene.sensor.monochrome {
            frame.save_grey_png(&path)
        } else {
            frame.save_png(&path)
        }
        .map_err(WriteError::Frame)?;
        let (spheres, st) = frame_truth(scene, &renderer.camera, index);
        for s in &spheres {
            writeln!(truth, "{}", s.csv_row()).map_err(io(&truth_path))?;
        }
        for s in &st {
            writeln!(stickers, "{}", s.csv_row()).map_err(io(&sticker_path))?;
        }
        truth.flush().map_err(io(&truth_path))?;
        stickers.flush().map_err(io(&sticker_path))?;
        progress(index + 1, total);
    }
    Ok(())
}

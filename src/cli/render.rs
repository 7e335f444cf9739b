//! `spinbench render`: a scene to frames plus exact ground truth.

use std::path::PathBuf;

use super::args::{load_scene, progress_bar};
use super::error::{CliError, exit, fail};

/// `spinbench render`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML); omit for the embedded calibration_motor scene.
    scene: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Render only the first N frames.
    #[arg(long)]
    frames: Option<u32>,
}

/// Renders the scene (default: the embedded calibration scene) into
/// `--out`, only the first `--frames` frames if given.
pub fn run(a: &Args) -> Result<(), CliError> {
    let (scene, out, frames) = (&a.scene, a.out.as_path(), a.frames);
    let scene = match load_scene(scene) {
        Ok(s) => s,
        Err(e) => return fail(exit::SCENE, e),
    };
    let scene = match frames {
        Some(n) => scene.first_frames(n),
        None => scene,
    };
    let pb = progress_bar(scene.camera.frames as u64, "render");
    let result =
        spinbench::sequence::write_sequence(&scene, out, |done, _| pb.set_position(done as u64));
    pb.finish_and_clear();
    match result {
        Ok(()) => {
            println!(
                "wrote {} frames, truth.csv, stickers.csv and scene.toml to {}",
                scene.camera.frames,
                out.display()
            );
            Ok(())
        }
        Err(e) => fail(exit::OUTPUT, e),
    }
}

//! `spinbench render`: a scene to frames plus exact ground truth.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::{exit, fail, load_scene, progress_bar};

/// Renders `scene` (default: the embedded calibration scene) into `out`,
/// only the first `frames` frames if given.
pub fn run(scene: &Option<PathBuf>, out: &Path, frames: Option<u32>) -> ExitCode {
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
            ExitCode::SUCCESS
        }
        Err(e) => fail(exit::OUTPUT, e),
    }
}

//! Measure your own frames from Rust: a folder of images (or image files,
//! or a TIFF stack) in, one line per sphere per window out, by the path
//! `spinbench measure` takes: frame numbers and times from the file names
//! (or `--timestamps`-style CSV as the third argument), one frame in
//! memory at a time.
//!
//! ```text
//! cargo run --release --example measure_folder -- FOLDER FPS [TIMESTAMPS.csv]
//! ```

use spinbench::measure::{RecordingRun, Settings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(folder), Some(fps)) = (args.next(), args.next()) else {
        return Err("usage: measure_folder FOLDER FPS [TIMESTAMPS.csv]".into());
    };
    let fps: f64 = fps.parse()?;
    // `spinbench measure`'s defaults: stickers learned from the first
    // frames (auto), the `auto` estimator, windows of 5 frames, the lens
    // estimated from the frames; every flag is a field of `Settings`.
    let mut settings = Settings::new(fps);
    settings.timestamps = args.next().map(Into::into);
    let recording = settings.recording(&[folder.into()])?;
    for note in &recording.notes {
        eprintln!("{note}");
    }
    let (opts, focal_px) = (settings.options()?, settings.focal()?);
    for step in RecordingRun::new(&recording, opts, focal_px) {
        for w in step?.rows {
            match &w.outcome {
                Ok(e) => println!(
                    "sphere {:?} frames {}-{}: omega {:.2} rad/s about ({:.3}, {:.3}, {:.3})",
                    w.sphere,
                    w.frame_start,
                    w.frame_end,
                    e.omega.length(),
                    e.omega.normalize().x,
                    e.omega.normalize().y,
                    e.omega.normalize().z,
                ),
                Err(why) => println!(
                    "sphere {:?} frames {}-{}: {why}",
                    w.sphere, w.frame_start, w.frame_end
                ),
            }
        }
    }
    Ok(())
}

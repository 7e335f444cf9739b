//! Measure your own frames from Rust: a folder of images in, one line per
//! sphere per window out.
//!
//! ```text
//! cargo run --release --example measure_folder -- FOLDER FPS
//! ```

use spinbench::{Frame, MeasureOptions, Measurer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(folder), Some(fps)) = (args.next(), args.next()) else {
        return Err("usage: measure_folder FOLDER FPS".into());
    };
    let fps: f64 = fps.parse()?;
    // Defaults: markers learned from the first frames (auto), the `auto`
    // estimator, windows of 5 frames.
    let mut measurer = Measurer::new(MeasureOptions::new(fps))?;
    let files = spinbench::input::list_frames(&[folder.into()])?;
    for (i, path) in files.iter().enumerate() {
        let frame = Frame::load(path, i as u32, i as f64 / fps)?;
        for w in measurer.push(&frame)? {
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

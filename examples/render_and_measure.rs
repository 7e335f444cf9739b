//! Render a scene in memory, measure its frames, and compare with the
//! truth: the whole bench in one page.
//!
//! ```text
//! cargo run --release --example render_and_measure
//! ```

use spinbench::{MeasureOptions, Measurer, Renderer, Scene};

const SCENE: &str = r#"
[camera]
kind = "orthographic"
width = 320
height = 240
mm_per_px = 0.25
fps = 500
frames = 10
[[spheres]]
diameter_mm = 40
spin = { polar_deg = 35, azimuth_deg = 20, deg_per_frame = 6 }
[spheres.material]
albedo = [0.95, 0.85, 0.55]
[[spheres.stickers]]
count = 16
diameter_mm = 5
color = [0.2, 0.3, 0.8]
[sensor]
read_noise_dn = 2
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = Scene::from_toml(SCENE, Some("example"))?;
    let renderer = Renderer::new(&scene);
    // Constant spin: the truth at any time.
    let truth = scene.omega_camera(0, 0.0);
    let mut measurer = Measurer::new(MeasureOptions::new(scene.camera.fps))?;
    for k in 0..scene.camera.frames {
        for w in measurer.push(&renderer.frame(k))? {
            let e = w.outcome?;
            let err = (e.omega.length() - truth.length()).abs() / truth.length();
            let axis = e.omega.angle_between(truth).to_degrees();
            println!(
                "frames {}-{}: |omega| {:.1} rad/s (truth {:.1}), error {:.2} %, axis {:.2} deg",
                w.frame_start,
                w.frame_end,
                e.omega.length(),
                truth.length(),
                100.0 * err,
                axis
            );
        }
    }
    Ok(())
}

use glam::DVec2;
use spinbench::measure::{
    planes::Image,
    sphere::{SphereOptions, refine_from},
};
use spinbench::{Renderer, Scene};
fn main() {
    let scene = Scene::load(std::path::Path::new("scenes/calibration_motor.toml")).unwrap();
    let f = Renderer::new(&scene).frame(0);
    let img = Image::new(&f);
    for band in [8.0, 12.0, 16.0, 21.6, 30.0] {
        println!(
            "{band} {:?}",
            refine_from(
                &img,
                DVec2::new(209.0, 156.0),
                92.0,
                band,
                &SphereOptions::default()
            )
        );
    }
}

use spinbench::measure::{
    planes::Image,
    sphere::{SphereOptions, detect},
};
use spinbench::{Renderer, Scene};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let scene = Scene::load(std::path::Path::new(&path)).unwrap();
    let r = Renderer::new(&scene);
    let (truth, _) = spinbench::truth::frame_truth(&scene, &r.camera, 0);
    for t in &truth {
        println!(
            "truth {:?} r {:?}",
            t.outline.map(|o| o.center),
            t.radius_px()
        );
    }
    let f = r.frame(0);
    let p = Image::new(&f);
    let t = std::time::Instant::now();
    let c = detect(&p, &SphereOptions::default());
    println!("{:?}", t.elapsed());
    for c in c.unwrap_or_default() {
        println!("{c:?}");
    }
}

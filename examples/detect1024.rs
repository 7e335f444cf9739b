use spinbench::measure::{
    planes::Image,
    sphere::{SphereOptions, detect},
};
use spinbench::{Renderer, Scene};
fn main() {
    let text = std::fs::read_to_string("benches/measure.rs").unwrap();
    let toml = text
        .split("r#\"")
        .nth(1)
        .unwrap()
        .split("\"#")
        .next()
        .unwrap();
    let scene = Scene::from_toml(toml, None).unwrap();
    let r = Renderer::new(&scene);
    let f = r.frame(0);
    let p = Image::new(&f);
    let t = std::time::Instant::now();
    for _ in 0..30 {
        std::hint::black_box(detect(&p, &SphereOptions::default()).ok());
    }
    println!("{:?}", t.elapsed() / 30);
    let c = detect(&p, &SphereOptions::default());
    let (truth, _) = spinbench::truth::frame_truth(&scene, &r.camera, 0);
    println!("truth {:?}", truth[0].outline.map(|o| o.center));
    for c in c.unwrap_or_default() {
        println!("{c:?}");
    }
}

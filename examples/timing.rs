use spinbench::{Renderer, Scene};
fn main() {
    let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let scene = Scene::from_toml(&text, None).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let r = Renderer::new(&scene);
    pool.install(|| {
        let t = std::time::Instant::now();
        for _ in 0..10 {
            std::hint::black_box(r.radiance(0));
        }
        println!("radiance {:?}", t.elapsed() / 10);
        let t = std::time::Instant::now();
        for _ in 0..10 {
            std::hint::black_box(r.frame(0));
        }
        println!("frame {:?}", t.elapsed() / 10);
    });
}

//! Render speed: a 640×480 frame with one sphere of radius 120 px at 3×3
//! supersampling (target ≤ 10 ms on one core), and the avalanche scene.

use criterion::{Criterion, criterion_group, criterion_main};
use spinbench::{Renderer, Scene};

const ONE_SPHERE: &str = r#"
[camera]
kind = "orthographic"
width = 640
height = 480
mm_per_px = 0.1
fps = 1000
frames = 1
[[spheres]]
diameter_mm = 24
position_mm = [3, -2, 0]
spin = { polar_deg = 30, rpm = 600 }
[spheres.material]
albedo = 0.9
texture = "grain"
[[spheres.stickers]]
count = 14
diameter_mm = 3
color = [0.1, 0.6, 0.1]
[sensor]
supersampling = 3
read_noise_dn = 2
"#;

fn bench(c: &mut Criterion) {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let scene = Scene::from_toml(ONE_SPHERE, None).unwrap();
    c.bench_function(
        "render 640x480 r=120px 3x3 grain + read noise (1 core)",
        |b| {
            let r = Renderer::new(&scene);
            b.iter(|| one.install(|| r.frame(0)))
        },
    );
    // The target's scene as stated: one sphere with stickers, no texture, no noise.
    let plain = Scene::from_toml(
        &ONE_SPHERE
            .replace("texture = \"grain\"\n", "")
            .replace("read_noise_dn = 2\n", ""),
        None,
    )
    .unwrap();
    c.bench_function("render 640x480 r=120px 3x3 plain (1 core)", |b| {
        let r = Renderer::new(&plain);
        b.iter(|| one.install(|| r.frame(0)))
    });
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/avalanche_wall.toml");
    let aval = Scene::load(std::path::Path::new(path)).unwrap();
    c.bench_function("render avalanche_wall 640x400 (1 core)", |b| {
        let r = Renderer::new(&aval);
        b.iter(|| one.install(|| r.frame(0)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);

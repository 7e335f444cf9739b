use spinbench::Renderer;
use spinbench::sweep::grid::SweepConfig;
use spinbench::sweep::look::Look;
use spinbench::sweep::trial_scene::trial_scene_with;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let cfg = SweepConfig::from_toml(&std::fs::read_to_string(&a[1]).unwrap()).unwrap();
    let cell: usize = a[2].parse().unwrap();
    let seed: u64 = a[3].parse().unwrap();
    let out = std::path::Path::new(&a[4]);
    std::fs::create_dir_all(out).unwrap();
    let cells = cfg.cells();
    let c = cells.iter().find(|c| c.index == cell).unwrap();
    let mut look = Look::draw(&cfg.look, seed);
    if a.len() > 5 {
        let s: f64 = a[5].parse().unwrap();
        look.defocus = if s > 0.0 { Some(s) } else { None };
    }
    eprintln!("{look:?}");
    let scene = trial_scene_with(&cfg, c, seed, &look).unwrap();
    let r = Renderer::new(&scene);
    for k in 0..scene.camera.frames {
        r.frame(k)
            .save_png(&out.join(format!("f{k:03}.png")))
            .unwrap();
    }
    eprintln!("r {} frames {}", c.radius_px, scene.camera.frames);
}
#[allow(dead_code)]
fn _x() {}

use spinbench::Scene;
use spinbench::measure::{MeasureOptions, Method};
use spinbench::sweep::compare::{median, quantile, verify};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let scene = Scene::load(std::path::Path::new(&path)).unwrap();
    let color: Vec<f32> = std::env::args()
        .nth(2)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![30.0, 160.0, 40.0]);
    for m in ["paper", "tls", "rigid", "auto"] {
        let mut o = MeasureOptions::new(scene.camera.fps);
        o.method = Method::parse(m).unwrap();
        o.stickers.targets = vec![[color[0], color[1], color[2]]];
        let t = std::time::Instant::now();
        let c = verify(&scene, o, |_, _| {}).unwrap();
        let se: Vec<f64> = c
            .iter()
            .filter_map(|x| x.speed_error.map(f64::abs))
            .collect();
        let ae: Vec<f64> = c
            .iter()
            .filter_map(|x| x.axis_error.map(f64::to_degrees))
            .collect();
        let mut fails = std::collections::BTreeMap::new();
        for x in &c {
            if let Err(f) = &x.result.outcome {
                *fails.entry(f.name()).or_insert(0) += 1;
            }
        }
        println!(
            "{m:6} windows {} ok {} speed med {:.4}% p90 {:.4}% axis med {:.3} p90 {:.3} deg fails {:?} ({:?})",
            c.len(),
            se.len(),
            100.0 * median(&se).unwrap_or(f64::NAN),
            100.0 * quantile(&se, 0.9).unwrap_or(f64::NAN),
            median(&ae).unwrap_or(f64::NAN),
            quantile(&ae, 0.9).unwrap_or(f64::NAN),
            fails,
            t.elapsed()
        );
    }
}

//! Measurement speed: full-frame detection plus segmentation of a 1024×1024
//! frame with one sphere of radius 100 px (target ≤ 2 ms on one core), and a
//! tracked frame (target ≤ 0.3 ms); for 8-bit frames (the targets) and for
//! 16-bit ones of the same scene (read noise σ = 5 in 8-bit units either way);
//! the streaming pipeline; full detection of a frame of seven beads; reading
//! a PNG against its decode alone.

use criterion::{Criterion, criterion_group, criterion_main};
use spinbench::measure::image::Image;
use spinbench::measure::lift::Lifter;
use spinbench::measure::sphere::{SphereOptions, detect, track};
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::stickers::{StickerOptions, learn, stickers_lifted};
use spinbench::{Renderer, Scene};

const SCENE: &str = r#"
[camera]
kind = "orthographic"
width = 1024
height = 1024
mm_per_px = 0.2
fps = 500
frames = 2
[[spheres]]
diameter_mm = 40
position_mm = [13, -7, 0]
spin = { polar_deg = 35, rpm = 600 }
[spheres.material]
albedo = 0.92
texture = "grain"
grain_amplitude = 0.06
grain_scale_mm = 0.6
[[spheres.stickers]]
count = 14
diameter_mm = 5
color = [0.08, 0.62, 0.12]
[sensor]
supersampling = 2
"#;

/// A pool of one thread, so that the numbers are per core. Each bench runs
/// its whole timing loop inside the pool (entering the pool per iteration
/// costs a thread wake-up, about 15 % of a tracked frame).
fn one_core() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let one = one_core();
    let sphere = SphereOptions::default();
    let st = StickerOptions::default();
    for (bits, noise) in [(8, 5), (16, 5 * 257)] {
        let text = format!("{SCENE}read_noise_dn = {noise}\nbit_depth = {bits}\n");
        let scene = Scene::from_toml(&text, None).unwrap();
        let r = Renderer::new(&scene);
        let (f0, f1) = (r.frame(0), r.frame(1));
        let tag = if bits == 8 {
            String::new()
        } else {
            format!(" {bits}-bit")
        };
        // The stickers (auto) are learned once per sphere, outside the loops;
        // learning has its own line.
        let first = detect(&Image::new(&f0), &sphere).unwrap()[0];
        let lift = Lifter::Orthographic.for_circle(&first);
        let model = learn(&Image::new(&f0), &first, &lift, &st).unwrap();
        assert!(!model.classes.is_empty());
        if bits == 8 {
            c.bench_function("learn markers (auto) r=100px (1 core)", |b| {
                one.install(|| b.iter(|| learn(&Image::new(&f0), &first, &lift, &st).is_some()))
            });
        }
        c.bench_function(
            &format!("detect+segment 1024x1024 r=100px{tag} (1 core)"),
            |b| {
                one.install(|| {
                    b.iter(|| {
                        let p = Image::new(&f0);
                        let circles = detect(&p, &sphere).unwrap();
                        let lift = Lifter::Orthographic.for_circle(&circles[0]);
                        stickers_lifted(&p, &circles[0], &lift, Some(&model), &st).len()
                    })
                })
            },
        );
        c.bench_function(
            &format!("tracked frame 1024x1024 r=100px{tag} (1 core)"),
            |b| {
                one.install(|| {
                    b.iter(|| {
                        let p = Image::new(&f1);
                        let c = track(&p, &first, &sphere).unwrap();
                        let lift = Lifter::Orthographic.for_circle(&c);
                        stickers_lifted(&p, &c, &lift, Some(&model), &st).len()
                    })
                })
            },
        );
    }
}

const SMALL: &str = r#"
[camera]
kind = "orthographic"
width = 640
height = 480
mm_per_px = 0.2
fps = 500
frames = 10
[[spheres]]
diameter_mm = 30
position_mm = [4, -3, 0]
spin = { polar_deg = 35, deg_per_frame = 6 }
[spheres.material]
albedo = 0.92
texture = "grain"
[[spheres.stickers]]
count = 16
diameter_mm = 4
color = [0.08, 0.62, 0.12]
[sensor]
supersampling = 2
read_noise_dn = 2
"#;

/// The streaming pipeline on 640×480 frames: 100 frames per iteration
/// (10 rendered frames replayed with increasing indices).
fn pipeline(c: &mut Criterion) {
    let one = one_core();
    let scene = Scene::from_toml(SMALL, None).unwrap();
    let r = Renderer::new(&scene);
    let frames: Vec<_> = (0..10).map(|i| r.frame(i)).collect();
    c.bench_function("measure 100 frames 640x480 (1 core)", |b| {
        b.iter(|| {
            one.install(|| {
                let mut o = spinbench::measure::MeasureOptions::new(500.0);
                o.stickers.kinds = vec![StickerKind::Color([20.0, 158.0, 31.0])];
                let mut m = spinbench::measure::Measurer::new(o).unwrap();
                let mut rows = 0;
                for i in 0..100u32 {
                    let mut f = frames[(i % 10) as usize].clone();
                    f.index = i;
                    rows += m.push(&f).unwrap().len();
                }
                rows
            })
        })
    });
}

/// Full detection of the seven touching beads of `avalanche_wall` (640×400,
/// grainy wall, one bead half out of the frame).
fn many(c: &mut Criterion) {
    let one = one_core();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/avalanche_wall.toml");
    let scene = Scene::load(std::path::Path::new(path)).unwrap();
    let f = Renderer::new(&scene).frame(0);
    let opts = SphereOptions::default();
    c.bench_function("detect 7 beads avalanche_wall 640x400 (1 core)", |b| {
        one.install(|| b.iter(|| detect(&Image::new(&f), &opts).unwrap().len()))
    });
}

/// Thirty beads of r 20 px at 640×480 (6 stickers of 15° each, a grain
/// wall, 3 DN of noise; #25's target: at most 15 ms a frame), streamed
/// through the measurer: on one core, and on every core (the spheres of a
/// frame are observed and their windows estimated in parallel).
fn thirty(c: &mut Criterion) {
    let mut text = String::from(
        "seed = 3\n[camera]\nkind = \"orthographic\"\nwidth = 640\nheight = 480\nmm_per_px = 0.05\n\
         fps = 1000\nframes = 30\n[background.wall]\npoint_mm = [0, 0, -4]\nnormal = [0, 0, 1]\n\
         color = 0.35\ntexture = \"grain\"\nscale_mm = 0.3\n[sensor]\nread_noise_dn = 3\n",
    );
    for i in 0..30 {
        let (x, y) = ((i % 6) as f64 * 5.0 - 12.5, (i / 6) as f64 * 4.6 - 9.2);
        text += &format!(
            "[[spheres]]\ndiameter_mm = 2.0\nposition_mm = [{x}, {y}, 0]\nvelocity_mm_s = [10, -5, 0]\n\
             orientation = {{ random = true }}\nspin = {{ polar_deg = {}, azimuth_deg = {}, deg_per_frame = 5 }}\n\
             [spheres.material]\nalbedo = [0.15, 0.22, 0.7]\n[[spheres.stickers]]\ncount = 6\n\
             layout = \"random\"\nangular_radius_deg = 7.5\ncolor = [0.85, 0.1, 0.08]\nseed = {i}\n",
            (i * 13) % 70,
            (i * 47) % 360
        );
    }
    let scene = Scene::from_toml(&text, None).unwrap();
    let r = Renderer::new(&scene);
    let frames: Vec<_> = (0..30).map(|i| r.frame(i)).collect();
    let run = || {
        let mut o = spinbench::measure::MeasureOptions::new(1000.0);
        o.stickers.kinds = vec![StickerKind::parse("red").unwrap()];
        let mut m = spinbench::measure::Measurer::new(o).unwrap();
        frames
            .iter()
            .map(|f| m.push(f).unwrap().len())
            .sum::<usize>()
    };
    let one = one_core();
    c.bench_function("measure 30 frames of 30 beads r20 640x480 (1 core)", |b| {
        one.install(|| b.iter(run))
    });
    c.bench_function(
        "measure 30 frames of 30 beads r20 640x480 (all cores)",
        |b| b.iter(run),
    );
}

/// Reading a 640×480 PNG as a frame against decoding it alone (target: no
/// more than the decode).
fn read_png(c: &mut Criterion) {
    let one = one_core();
    let scene = Scene::from_toml(SMALL, None).unwrap();
    let dir = std::env::temp_dir().join(format!("spinbench-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("frame.png");
    Renderer::new(&scene).frame(0).save_png(&path).unwrap();
    c.bench_function("decode PNG 640x480 (image crate alone, 1 core)", |b| {
        one.install(|| b.iter(|| image::open(&path).unwrap().width()))
    });
    c.bench_function("read PNG 640x480 as a frame (1 core)", |b| {
        one.install(|| b.iter(|| spinbench::Frame::load(&path, 0, 0.0).unwrap().width))
    });
    std::fs::remove_dir_all(&dir).ok();
}

/// Orientation of one frame against a sticker layout with 20 stickers in
/// view (a 40-sticker layout; target <= 0.5 ms).
fn orient(c: &mut Criterion) {
    use glam::{DQuat, DVec3};
    use spinbench::measure::known_layout::{Layout, orient};
    // A golden-angle spiral of 40 directions, jittered: no symmetry.
    let dirs: Vec<DVec3> = (0..40)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / 40.0;
            let phi = i as f64 * 2.399_963 + 0.3 * ((i * 7) % 5) as f64;
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();
    let layout = Layout::from_dirs(&dirs).unwrap();
    let q = DQuat::from_scaled_axis(DVec3::new(0.4, -1.1, 0.7));
    let mut seen: Vec<DVec3> = layout.dirs.iter().map(|l| q * *l).collect();
    seen.sort_by(|a, b| b.z.total_cmp(&a.z));
    seen.truncate(20);
    c.bench_function("orient one frame, 20 markers seen of 40 (1 core)", |b| {
        b.iter(|| orient(&seen, &layout).map(|o| o.matched))
    });
}

/// The lens estimate of a recording like SpinDOE's: 155 frames, 7 whole
/// marks per frame on a ball of r 87 px seen 14 radii away, 270 px off the
/// principal point (target: at most 10 % of the frames' measurement, i.e.
/// under 0.55 ms a frame against the real recording's 5.6 ms).
fn lens(c: &mut Criterion) {
    use glam::{DQuat, DVec2, DVec3};
    use spinbench::geom::Pinhole;
    use spinbench::measure::lens::{LensFrame, LensOptions, estimate_focal};
    use spinbench::measure::sphere::Circle;
    let principal = DVec2::new(639.5, 511.5);
    let camera = Pinhole::from_focal_px(1200.0, principal);
    let ray = camera.ray(principal + DVec2::new(230.0, 140.0));
    let center = ray * 14.0;
    let marks: Vec<DVec3> = (0..20)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / 20.0;
            let phi = i as f64 * 2.399_963;
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect();
    let c0 = camera.project(center).unwrap_or(principal);
    let frames: Vec<LensFrame> = (0..155)
        .map(|k| {
            let q = DQuat::from_axis_angle(DVec3::new(0.1, 1.0, 0.1).normalize(), 0.17 * k as f64);
            LensFrame {
                circle: Circle::given(c0, 87.0),
                marks: marks
                    .iter()
                    .enumerate()
                    .filter_map(|(t, m)| {
                        let d = q * *m;
                        (d.dot(-ray) > 0.4).then(|| (t + 20 * (k / 36), camera.project(center + d)))
                    })
                    .filter_map(|(t, p)| Some((t, p?)))
                    .collect(),
            }
        })
        .collect();
    let spheres = vec![frames];
    c.bench_function(
        "lens estimate, 155 frames, about 7 marks each (1 core)",
        |b| b.iter(|| estimate_focal(&spheres, principal, &LensOptions::default()).focal_px),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench, pipeline, many, thirty, read_png, orient, lens
}
criterion_main!(benches);

//! The limb where the floor hides it. A bright bead whose shaded side
//! meets the background's level before its limb (ambient × albedo as
//! bright as the floor): on that side the rays read the terminator, up to
//! a few pixels inside the limb, and the outline scatters past its limit;
//! the measurement drops those points (a one-sided trim of rays whose step
//! is faint or soft, on a plain background) and fits the rest. A bead
//! whose unlit edge is darker than the floor: its limb is a dark ring, and
//! the limb is the ring's outer edge, not the lit interior's rise.

use spinbench::Renderer;
use spinbench::measure::image::Image;
use spinbench::measure::sphere::{SphereOptions, detect};
use spinbench::sweep::grid::SweepConfig;
use spinbench::sweep::look::Look;
use spinbench::sweep::trial_scene::trial_scene_with;
use spinbench::truth::frame_truth;

/// The default sweep's best rig (20 stickers of 0.1 × the diameter, radius
/// 40 px, noise 2 DN, 6°/frame), as its trials draw it.
const RIG: &str = "seed = 7\ntrials = 60\nfps = 1000\npolar_deg = [0, 30, 45, 60, 85]\n\
    azimuth_deg = [30]\ndeg_per_frame = [6]\nsticker_count = [20]\nsticker_size = [0.1]\n\
    noise_dn = [2]\nradius_px = [40]\nwindow = [5]\nmethods = [\"auto\"]\n[look]\nclutter_share = 0.3\n";

/// Per frame of trial `seed` of cell `cell` drawn in `look`: (centre off,
/// radius off), px, or `None` where no sphere was found.
fn outlines_in(cell: usize, seed: u64, look: &Look) -> Vec<Option<(f64, f64)>> {
    let cfg = SweepConfig::from_toml(RIG).unwrap();
    let cell = cfg.cells().into_iter().find(|c| c.index == cell).unwrap();
    let scene = trial_scene_with(&cfg, &cell, seed, look).unwrap();
    found(&scene)
        .into_iter()
        .map(|f| f.map(|(dc, dr, _)| (dc, dr)))
        .collect()
}

/// Per frame of `scene`: the outline detected nearest the first sphere's
/// (centre off, radius off, px, and the outline), or `None` where none
/// was found.
fn found(scene: &spinbench::Scene) -> Vec<Option<(f64, f64, spinbench::measure::sphere::Circle)>> {
    let r = Renderer::new(scene);
    (0..scene.camera.frames)
        .map(|i| {
            let c = detect(&Image::new(&r.frame(i)), &SphereOptions::default()).ok()?;
            let (t, _) = frame_truth(scene, &r.camera, i);
            let o = t[0].outline.unwrap();
            let c = c.iter().min_by(|a, b| {
                (a.center - o.center)
                    .length()
                    .total_cmp(&(b.center - o.center).length())
            })?;
            Some(((c.center - o.center).length(), c.radius - o.semi_major, *c))
        })
        .collect()
}

/// [`outlines_in`] the trial's own look.
fn outlines(cell: usize, seed: u64) -> Vec<Option<(f64, f64)>> {
    let cfg = SweepConfig::from_toml(RIG).unwrap();
    outlines_in(cell, seed, &Look::draw(&cfg.look, seed))
}

/// Regression: a dark-marked grey bead (albedo 0.7, ambient 0.24, light
/// 40° from the view, background 0.14) in the default sweep's best rig was
/// not found in its first two frames (limb scatter past its limit: the
/// shaded side's terminator read as limb), and the trial failed as
/// `sphere_not_found`. Now found in every frame (its trial measures |ω|
/// within 0.8 % and the axis within 1.1°), centre and radius within 1 px
/// (measured 0.39-0.81 px and 0.35-0.78 px short: the limb is read on its
/// lit side, which still pulls it in a little).
#[test]
fn regression_a_bead_whose_shaded_limb_meets_the_floor_is_found() {
    let got = outlines(0, 4190365587835643);
    for (i, g) in got.iter().enumerate() {
        let (dc, dr) = g.unwrap_or_else(|| panic!("frame {i}: no sphere found: {got:?}"));
        assert!(
            dc < 1.0 && dr.abs() < 1.0,
            "frame {i}: centre off {dc:.3} px, radius off {dr:.3} px: {got:?}"
        );
    }
}

/// The unlit ring: a bright bead lit from near the camera on a floor
/// brighter than its unlit surface (ambient × albedo), so that its limb is
/// a dark ring 1-2 px wide inside which the lit interior rises steeply
/// past the floor's level. The limb is the ring's outer edge, not that
/// rise. Eight beads of random albedo (0.6-0.9), floor (0.2-0.3), ambient
/// (0.12-0.2) and light (within 10° of the view), plain marks, at r 40 px:
/// every frame found; on average the radius 0.55 px short and the centre
/// 0.24 px off (reading the rise: 0.72 px and 0.46 px), each frame within
/// 1.1 px and 0.7 px. Where the ring is deep (unlit surface below half the
/// floor) the radius is now within 0.15 px (was 0.4-0.6 px short); where
/// it is shallow it dips under the floor by less than the noise and is
/// still read at the rise, about 0.9 px short: left for a limb model.
#[test]
fn the_limb_of_a_bead_darker_than_the_floor_at_its_edge_is_its_outer_edge() {
    let (mut dr_sum, mut dc_sum, mut n) = (0.0, 0.0, 0);
    for k in 0..8u64 {
        let u = |i: u64| ((k * 7 + i * 13) % 17) as f64 / 16.0;
        let tilt = (10.0 * u(1)).to_radians();
        let az = std::f64::consts::TAU * u(2);
        let albedo = 0.6 + 0.3 * u(3);
        let look = Look {
            mark: "bright",
            mark_rgb: [0.2, 0.2, 0.9],
            sphere_rgb: [albedo, albedo * 0.95, albedo * 0.9],
            light: [tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos()],
            ambient: 0.12 + 0.08 * u(4),
            background: 0.2 + 0.1 * u(5),
            ..Look::fixed()
        };
        for (i, g) in outlines_in(0, 100 + k, &look).iter().enumerate() {
            let (dc, dr) = g.unwrap_or_else(|| panic!("bead {k} frame {i}: no sphere found"));
            assert!(
                dc < 0.7 && dr.abs() < 1.1,
                "bead {k} frame {i}: centre off {dc:.3} px, radius off {dr:.3} px"
            );
            dr_sum += dr.abs();
            dc_sum += dc;
            n += 1;
        }
    }
    let (dr, dc) = (dr_sum / n as f64, dc_sum / n as f64);
    assert!(
        dr < 0.62 && dc < 0.3,
        "mean radius off {dr:.3} px, centre off {dc:.3} px"
    );
}

/// A rig of the default sweep drawn through a blurring lens: 20 dark dots
/// of 0.2 × the diameter on a bead of r 40 px, noise 6 DN, 6°/frame.
const BLUR_RIG: &str = "seed = 1\ntrials = 20\nfps = 1000\npolar_deg = [45]\n\
    azimuth_deg = [30]\ndeg_per_frame = [6]\nsticker_count = [20]\nsticker_size = [0.2]\n\
    noise_dn = [6]\nradius_px = [40]\nwindow = [5]\nmethods = [\"auto\"]\n";

/// The pink bead of that rig against a grain wall (the sweep's trial
/// 6050148699584811 of its cell 623), its lens blurring by `defocus` px:
/// per frame the outline's (centre off, radius off, step width), px.
fn blurred_outlines(defocus: Option<f64>) -> Vec<Option<(f64, f64, f64)>> {
    let cfg = SweepConfig::from_toml(BLUR_RIG).unwrap();
    let cell = cfg.cells().into_iter().next().unwrap();
    let look = Look {
        mark: "dark",
        mark_rgb: [0.04, 0.04, 0.04],
        sphere_rgb: [0.9126, 0.7324, 0.8927],
        light: [0.2975, -0.3410, 0.8917],
        ambient: 0.3325,
        background: 0.0493,
        wall: true,
        velocity_px: [-0.187, 0.669],
        bump_deg: 0.874,
        defocus,
        ..Look::fixed()
    };
    let scene = trial_scene_with(&cfg, &cell, 6050148699584811, &look).unwrap();
    found(&scene)
        .into_iter()
        .map(|f| f.map(|(dc, dr, c)| (dc, dr, c.edge_width)))
        .collect()
}

/// A lens's blur spreads the dots near the limb into it: through a blur of
/// σ 0.7 px this bead's outline scatters 0.75-0.9 px (0.47-0.58 px sharp),
/// past the sharp limb's floor of 0.6 px: 3 of its 6 frames were refused
/// (`sphere_not_found`) and 2 read as a dot's 10 px outline. The floor
/// grows with the limb step's width (measured: 1.2 px sharp, 1.8-2.1 px
/// at σ 0.7): 5 of the 6 found, each centre and radius within 1 px (the
/// radius 0.2-0.9 px short: the blurred dots pull the limb in; the last
/// frame, at 0.90 px, is still refused).
#[test]
fn a_blurred_bead_whose_limb_scatters_with_the_blur_is_found() {
    let sharp = blurred_outlines(None);
    let blurred = blurred_outlines(Some(0.7));
    let found: Vec<&(f64, f64, f64)> = blurred.iter().flatten().collect();
    assert!(found.len() >= 5, "{blurred:?}");
    for (dc, dr, _) in &found {
        assert!(
            *dc < 1.0 && dr.abs() < 1.0,
            "centre off {dc:.3} px, radius off {dr:.3} px: {blurred:?}"
        );
    }
    let width = |o: &[Option<(f64, f64, f64)>]| {
        let w: Vec<f64> = o.iter().flatten().map(|g| g.2).collect();
        w.iter().sum::<f64>() / w.len() as f64
    };
    let (ws, wb) = (width(&sharp), width(&blurred));
    assert!(
        (1.0..1.5).contains(&ws),
        "sharp width {ws:.3} px: {sharp:?}"
    );
    assert!((1.6..2.2).contains(&wb), "blurred width {wb:.3} px");
}

/// A real camera's limb: PiTrac's strobed golf frames (PiTracLM/PiTrac,
/// `Software/LMSourceCode/Testing/TestSuite_2025_02_07`, the three
/// `gs_log_img__log_cam2_last_strobed_img_Shot_*.png`), each six to eight
/// exposures of one dimpled, motion-smeared white ball of r 57-65 px on
/// one 1456 × 1088 frame, some behind the golfer's leg or smeared into
/// each other. Their limbs are 2-3 px wide and scatter 0.6-0.95 px: with a
/// fixed 0.6 px floor 3, 0 and 1 of the exposures were found; the floor
/// grown with the limb's width finds 7, 5 and 5, every one a ball (checked
/// by eye on the overlays: no circle on the leg, the mat or the smear; an
/// exposure cut by the frame's edge, seen on 0.47 of its rays, keeps the
/// sharp floor and is refused).
#[test]
#[ignore = "needs PiTrac's strobed frames: SPINBENCH_PITRAC=/folder/holding/the/three/Shot_*.png cargo test -- --ignored real_pitrac"]
fn real_pitrac_strobed_exposures_are_found() {
    let dir = std::env::var_os("SPINBENCH_PITRAC").expect("SPINBENCH_PITRAC is not set");
    let mut shots: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().contains("strobed_img_Shot_"))
        .collect();
    shots.sort();
    assert_eq!(shots.len(), 3, "{shots:?}");
    let opts = SphereOptions {
        radius_px: Some((50.0, 70.0)),
        ..SphereOptions::default()
    };
    for (shot, want) in shots.iter().zip([7, 5, 5]) {
        let f = spinbench::Frame::load(shot, 0, 0.0).unwrap();
        let found = detect(&Image::new(&f), &opts).unwrap_or_default();
        assert!(found.len() >= want, "{}: {found:?}", shot.display());
        for c in &found {
            // The ball's exposures run along its flight, low left to high
            // right, all of one size.
            assert!(
                (55.0..67.0).contains(&c.radius),
                "{}: {c:?}",
                shot.display()
            );
        }
    }
}

/// The best rig for beads of r 20 px on the small-bead map (20 coloured
/// stickers of 0.15 × the diameter, 12°/frame), as its trials draw it.
const SMALL_RIG: &str = "seed = 11\ntrials = 100\nfps = 1000\npolar_deg = [0, 45, 85]\n\
    azimuth_deg = [30]\ndeg_per_frame = [12]\nsticker_count = [20]\nsticker_size = [0.15]\n\
    noise_dn = [2]\nradius_px = [20]\nwindow = [5]\nmethods = [\"auto\"]\n[look]\n\
    clutter_share = 0.3\nmarks = [\"color\"]\n";

/// Light beads of r 20 px whose shaded edge is about as bright as their
/// plain floor (ambient × luminance over the background 0.5-1.2; 67 of
/// the rig's 300 trials): the limb there has no step, the crossing reads
/// the surface's rise within the limb's first pixel and, on the shaded
/// side, the terminator. Before the limb was read by the model of a lit
/// edge, the first frames' centres were 0.35 px off in the median and
/// 0.85 px at the 75th percentile, and the radius 0.50 px short; with it
/// 0.24, 0.79 and 0.26 px, the 75th percentile the terminator's
/// (shaded-side rays read 2-5 px inside and not flagged faint, which the
/// one-sided trim of faint rays leaves); since the outline is moved out to
/// its outermost consistent arc (`outline::outermost`), 0.20, 0.34 and
/// 0.13 px.
#[test]
fn small_light_beads_whose_shaded_edge_meets_the_floor_are_centred() {
    let cfg = SweepConfig::from_toml(SMALL_RIG).unwrap();
    let (mut centre, mut radius, mut missed) = (Vec::new(), Vec::new(), 0);
    for cell in cfg.cells() {
        for trial in 0..cfg.trials {
            let seed =
                spinbench::scene::sub_seed(cfg.seed, ((cell.scene as u64) << 20) | trial as u64)
                    & ((1 << 53) - 1);
            let look = Look::draw(&cfg.look, seed);
            let [r, g, b] = look.sphere_rgb;
            let edge = look.ambient * (0.2126 * r + 0.7152 * g + 0.0722 * b) / look.background;
            if look.wall || !(0.5..1.2).contains(&edge) {
                continue;
            }
            let scene = trial_scene_with(&cfg, &cell, seed, &look).unwrap();
            let renderer = Renderer::new(&scene);
            let (t, _) = frame_truth(&scene, &renderer.camera, 0);
            let o = t[0].outline.unwrap();
            let found = detect(&Image::new(&renderer.frame(0)), &SphereOptions::default())
                .unwrap_or_default();
            let near = found.iter().min_by(|a, b| {
                (a.center - o.center)
                    .length()
                    .total_cmp(&(b.center - o.center).length())
            });
            match near.filter(|c| (c.center - o.center).length() < 0.5 * o.semi_major) {
                Some(c) => {
                    centre.push((c.center - o.center).length());
                    radius.push(c.radius - o.semi_major);
                }
                None => missed += 1,
            }
        }
    }
    let n = centre.len() + missed;
    let q = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * p).round() as usize]
    };
    let (c50, c75, r50) = (
        q(&mut centre, 0.5),
        q(&mut centre, 0.75),
        q(&mut radius, 0.5),
    );
    assert!(n >= 50, "only {n} such trials");
    assert!(missed * 10 <= n, "{missed} of {n} not found");
    assert!(
        c50 <= 0.25 && c75 <= 0.45 && r50 >= -0.2,
        "centres {c50:.3} px off in the median, {c75:.3} px at the 75th percentile, radius {r50:+.3} px ({n} trials)"
    );
}

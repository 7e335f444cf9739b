//! Measurement round trips: render a known scene, measure it, compare.

use std::path::Path;

use glam::DVec3;
use proptest::prelude::*;
use spinbench::Renderer;
use spinbench::geom::angle_between;
use spinbench::measure::image::Image;
use spinbench::measure::lift::Lifter;
use spinbench::measure::sphere::{SphereOptions, detect};
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::stickers::{StickerOptions, stickers};
use spinbench::measure::{Ambiguity, Failure, MeasureOptions, Method};
use spinbench::scene::Scene;
use spinbench::sweep::compare::{Compared, verify};
use spinbench::truth::frame_truth;

use crate::helpers::{medians, scene};

fn calibration() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/calibration_motor.toml"))
        .unwrap()
}

fn run(scene: &Scene, method: Method) -> Vec<Compared> {
    let mut o = MeasureOptions::new(scene.camera.fps);
    o.method = method;
    o.stickers.kinds = vec![StickerKind::Color([20.0, 158.0, 31.0])]; // the scene's green, 8-bit
    verify(scene, o, |_, _| {}).unwrap()
}

#[test]
fn paper_method_meets_the_papers_five_percent_on_calibration() {
    let c = run(&calibration(), Method::Paper);
    let (speed, _, ok) = medians(&c);
    assert!(ok >= 20, "only {ok} windows succeeded");
    // Measured 1.3 %; the paper claims < 5 %.
    assert!(
        speed < 0.05,
        "paper median |omega| error {:.2} %",
        100.0 * speed
    );
}

/// A camera that stores JPEG: the calibration rig's frames stored at
/// quality 95, 75 and 50 (blocks and ringing at the limb and the
/// stickers' edges). Measured (auto, medians over 26 of 26 windows): |ω|
/// 0.056 % and axis 0.10° lossless; 0.075 % / 0.12° at 95, 0.090 % /
/// 0.20° at 75, 0.18 % / 0.18° at 50: within the lossless test's bounds.
#[test]
fn jpeg_frames_measure_as_the_lossless_ones_do() {
    let lossless = calibration();
    let plain = Renderer::new(&lossless).frame(3);
    for q in [95, 75, 50] {
        let mut s = lossless.clone();
        s.sensor.jpeg_quality = Some(q);
        assert_ne!(
            Renderer::new(&s).frame(3),
            plain,
            "quality {q} left the frame as it was"
        );
        let (w, a, n) = medians(&run(&s, Method::Auto));
        assert_eq!(n, 26, "quality {q}: every window should succeed");
        assert!(w <= 0.005 && a <= 0.5, "quality {q}: |w| {w}, axis {a} deg");
    }
}

#[test]
fn best_method_reaches_half_a_percent_and_half_a_degree() {
    for m in [Method::Rigid, Method::Tls, Method::Auto] {
        let c = run(&calibration(), m);
        let (speed, axis, ok) = medians(&c);
        assert_eq!(ok, 26, "{m:?}: every window should succeed");
        // Measured: rigid 0.11 % / 0.16°, tls 0.17 % / 0.30°.
        assert!(
            speed <= 0.005,
            "{m:?}: median |omega| error {:.3} %",
            100.0 * speed
        );
        assert!(axis <= 0.5, "{m:?}: median axis error {axis:.3} deg");
    }
}

#[test]
fn tls_and_rigid_hold_with_the_axis_85_degrees_from_the_optical_axis() {
    let mut s = calibration();
    let w = s.spheres[0].motion.omega_rad_s.length();
    s.spheres[0].motion.omega_rad_s =
        spinbench::geom::axis_from_polar_azimuth(85f64.to_radians(), 0.4) * w;
    for m in [Method::Tls, Method::Rigid] {
        let (speed, axis, ok) = medians(&run(&s, m));
        assert!(ok >= 20, "{m:?}: {ok} windows");
        assert!(
            axis <= 1.0,
            "{m:?}: median axis error {axis:.3} deg at 85 deg"
        );
        assert!(
            speed <= 0.01,
            "{m:?}: median |omega| error {:.3} %",
            100.0 * speed
        );
    }
}

#[test]
fn sphere_centre_and_radius_are_sub_pixel_at_noise_sigma_5() {
    // Radius 100 px, read noise σ = 5 DN (8-bit), off-centre in a non-square frame.
    let s = scene(
        "[camera]\nkind = \"orthographic\"\nwidth = 420\nheight = 330\nmm_per_px = 0.2\nfps = 100\nframes = 1\n\
         [[spheres]]\ndiameter_mm = 40\nposition_mm = [5.3, -3.1, 0]\nomega_rad_s = [1, 2, 3]\n\
         [spheres.material]\nalbedo = 0.9\ntexture = \"grain\"\n\
         [[spheres.stickers]]\ncount = 12\ndiameter_mm = 5\ncolor = [0.1, 0.6, 0.1]\n\
         [sensor]\nsupersampling = 3\nread_noise_dn = 5\nseed = 4\n",
    );
    let r = Renderer::new(&s);
    let f = r.frame(0);
    let c = detect(&Image::new(&f), &SphereOptions::default()).unwrap();
    assert_eq!(c.len(), 1, "{c:?}");
    let (t, _) = frame_truth(&s, &r.camera, 0);
    let o = t[0].outline.unwrap();
    let d = c[0].center - o.center;
    eprintln!("centre off {d:?}, radius off {:.3} px", c[0].radius - 100.0);
    // Measured 0.023 and 0.037 px, radius within 0.001 px.
    assert!(d.x.abs() < 0.05 && d.y.abs() < 0.05, "centre off by {d:?}");
    assert!((c[0].radius - 100.0).abs() < 0.1, "radius {}", c[0].radius);
}

#[test]
fn surface_centre_removes_the_limb_bias_of_the_2d_mean() {
    // A sticker 65° from the view direction: its 2D pixel mean is pulled toward
    // the disk centre; the foreshortening-weighted surface centre is not.
    let dir = DVec3::new(65f64.to_radians().sin(), 0.0, 65f64.to_radians().cos());
    let s = scene(&format!(
        "[camera]\nkind = \"orthographic\"\nwidth = 300\nheight = 260\nmm_per_px = 0.2\nfps = 100\nframes = 1\n\
         [light]\nambient = 0.9\ndirectional = []\n\
         [[spheres]]\ndiameter_mm = 40\nposition_mm = [-2, 1, 0]\n[spheres.material]\nalbedo = 0.9\n\
         [[spheres.stickers]]\ndirections = [[{}, {}, {}]]\nangular_radius_deg = 15\ncolor = [0.1, 0.7, 0.1]\n\
         [sensor]\nsupersampling = 4\n",
        dir.x, dir.y, dir.z
    ));
    let r = Renderer::new(&s);
    let f = r.frame(0);
    let img = Image::new(&f);
    let c = detect(&img, &SphereOptions::default()).unwrap()[0];
    let opts = StickerOptions {
        kinds: vec![StickerKind::Color([25.0, 178.0, 25.0])],
        ..Default::default()
    };
    let blobs = stickers(&img, &c, &Lifter::Orthographic, &opts);
    assert_eq!(blobs.len(), 1);
    assert!(
        !blobs[0].at_limb,
        "the sticker must be whole to isolate the bias"
    );
    let e_mean = angle_between(blobs[0].mean_dir, dir).to_degrees();
    let e_surf = angle_between(blobs[0].surface_dir, dir).to_degrees();
    // Measured: 2D mean 3.9° off, surface centre 0.4°.
    assert!(e_mean > 2.0, "2D mean bias {e_mean:.3} deg");
    assert!(
        e_surf < 0.6 && e_surf < e_mean / 5.0,
        "surface {e_surf:.3} vs mean {e_mean:.3} deg"
    );
}

/// Regression (found by `random_layouts_give_finite_omega_or_a_typed_failure`,
/// seed 284, while reworking detection): a bright sphere with dark stickers
/// near its limb on a black background was lost when the wide limb pass
/// took the steepest step on each ray (a sticker edge). Found to 0.1 px now.
#[test]
fn regression_seed_284_bright_sphere_with_limb_stickers_is_found() {
    let s = spin_scene(0.0, 0.0, 3.0, 284, "random", 16);
    let r = Renderer::new(&s);
    let f = r.frame(0);
    let c = detect(&Image::new(&f), &SphereOptions::default()).unwrap();
    let (t, _) = frame_truth(&s, &r.camera, 0);
    let o = t[0].outline.unwrap();
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(
        (c[0].center - o.center).length() < 0.1,
        "{:?} vs {:?}",
        c[0],
        o.center
    );
    assert!((c[0].radius - o.semi_major).abs() < 0.1, "{:?}", c[0]);
}

/// Regression (a default-sweep trial, cell 11 trial 15): a sphere of 40 px
/// lit from the upper left, its lower-right limb too dark to give Hough
/// edges, so the accumulator peak sat 2 px up-left of the centre and the
/// circle 2 px small. One coarse pass and one narrow pass could not walk
/// that far, and 3 of 6 frames ended `sphere_not_found` (1 % to 6 % of the
/// default sweep's trials did). Both passes now repeat around their own fit
/// while it still moves: found in every frame, centre within 0.1 px.
#[test]
fn regression_dark_limb_sphere_is_found_in_every_frame() {
    let s = scene(
        "seed = 11945222675980373642\n[camera]\nkind = \"orthographic\"\nwidth = 104\n\
         height = 104\nmm_per_px = 0.1\nfps = 1000\nframes = 6\n[[spheres]]\ndiameter_mm = 8.0\n\
         orientation = { random = true }\nspin = { polar_deg = 0, azimuth_deg = 30, deg_per_frame = 1 }\n\
         [spheres.material]\nalbedo = 0.9\n[[spheres.stickers]]\ncount = 4\nlayout = \"random\"\n\
         diameter_mm = 0.8\ncolor = [0.08, 0.62, 0.12]\n[sensor]\nsupersampling = 2\n\
         read_noise_dn = 2\nseed = 11945222675980373642\n",
    );
    let r = Renderer::new(&s);
    for i in 0..6 {
        let f = r.frame(i);
        let c = detect(&Image::new(&f), &SphereOptions::default())
            .unwrap_or_else(|e| panic!("frame {i}: {e}"));
        let (t, _) = frame_truth(&s, &r.camera, i);
        let o = t[0].outline.unwrap();
        assert_eq!(c.len(), 1, "frame {i}: {c:?}");
        let d = (c[0].center - o.center).length();
        assert!(d < 0.1, "frame {i}: centre off {d:.3} px: {:?}", c[0]);
        assert!(
            (c[0].radius - o.semi_major).abs() < 0.2,
            "frame {i}: {:?}",
            c[0]
        );
    }
}

/// Regression: on `avalanche_wall` (touching beads on a grainy wall) only 4
/// of 7 beads were found: a multi-level hop landed poorly, and background
/// texture passed for the limb in the wide pass. Then 6: the seventh, half
/// out of the frame, has its centre within two accumulator cells of the
/// edge, where the peak search did not look (and once the coarse pass was
/// iterated, its red sticker passed for a sphere instead). Now all 7 are
/// found, and nothing else: centres within 0.3 px for beads in full view
/// and the one cut by the frame edge, 1 px for the one partly hidden behind
/// its neighbours (measured 0.02-0.13 px and 0.56 px).
#[test]
fn regression_avalanche_wall_finds_the_touching_beads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/avalanche_wall.toml");
    let s = Scene::load(&path).unwrap();
    let r = Renderer::new(&s);
    let f = r.frame(0);
    let found = detect(&Image::new(&f), &SphereOptions::default()).unwrap();
    let (truth, _) = frame_truth(&s, &r.camera, 0);
    let (mut matched, mut partly_hidden) = (0, 0);
    for c in &found {
        let near = truth.iter().filter_map(|t| t.outline).find(|o| {
            (c.center - o.center).length() < 1.0 && (c.radius - o.semi_major).abs() < 0.3
        });
        let Some(o) = near else {
            panic!("false circle {c:?}")
        };
        let d = (c.center - o.center).length();
        eprintln!(
            "bead at {:.1?}: centre off {d:.2} px, radius off {:.2} px",
            o.center,
            c.radius - o.semi_major
        );
        if d > 0.3 {
            partly_hidden += 1;
        }
        matched += 1;
    }
    assert_eq!(matched, 7, "{matched} of 7 beads: {found:?}");
    assert!(
        partly_hidden <= 1,
        "{partly_hidden} beads off by more than 0.3 px"
    );
}

/// A wide-angle pinhole view (f = 800 px) with the sphere 10° off the
/// optical axis, wholly in the frame: its outline is an ellipse 1.7 % longer
/// radially. Lifting through a cone fitted to the limb rays gives 0.3 % and
/// 0.85° (measured); the cone of the fitted circle gave 1.4 % and 1.0°, the
/// orthographic lift 5 %.
#[test]
fn pinhole_lift_from_the_limb_cone_holds_off_axis() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/edge_perspective_closeup.toml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("focal_length_mm = 16", "focal_length_mm = 8")
        .replace("position_mm = [18, -9, 0]", "position_mm = [25, -12, 0]");
    let s = scene(&text);
    let (cx, cy) = spinbench::geom::principal_point(s.camera.width, s.camera.height);
    let mut o = MeasureOptions::new(s.camera.fps);
    o.stickers.kinds = vec![StickerKind::Color([20.0, 158.0, 31.0])];
    o.lifter = Lifter::Pinhole(spinbench::geom::Pinhole::from_focal_px(
        800.0,
        glam::DVec2::new(cx, cy),
    ));
    let c = verify(&s, o, |_, _| {}).unwrap();
    let (speed, axis, ok) = medians(&c);
    assert!(ok >= 6, "{ok} windows ok");
    assert!(speed < 0.01, "median |omega| error {speed}");
    assert!(axis < 1.5, "median axis error {axis} deg");
}

#[test]
fn aliased_tracking_fails_as_track_ambiguous_instead_of_a_wrong_omega() {
    // 50°/frame with 30 stickers about 37° apart: nearest-neighbour links
    // join different stickers. Before the misfit check every window came
    // out `ok` with |ω| ~90 % low; now every window is refused, and the
    // refusal carries the misfit (measured 0.18–0.25 sphere radii).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/edge_fast_alias.toml");
    let scene = Scene::load(&path).unwrap();
    let mut o = MeasureOptions::new(scene.camera.fps);
    o.stickers.kinds = vec![StickerKind::parse("magenta").unwrap()]; // the scene's marks
    let c = verify(&scene, o, |_, _| {}).unwrap();
    assert_eq!(c.len(), 6);
    for x in &c {
        match &x.result.outcome {
            Err(Failure::TrackAmbiguous(Ambiguity::Links {
                misfit: Some(m), ..
            })) => assert!(*m > 0.1, "misfit {m}"),
            Err(Failure::TrackAmbiguous(Ambiguity::Links {
                count, attempted, ..
            })) => {
                assert!(4 * count > *attempted, "{count} of {attempted}")
            }
            other => panic!("expected track_ambiguous, got {other:?}"),
        }
    }
    // The same check leaves a well-tracked sequence alone.
    let ok = run(&calibration(), Method::Auto);
    assert!(ok.iter().all(|x| x.result.outcome.is_ok()));
}

fn spin_scene(
    polar_deg: f64,
    azimuth_deg: f64,
    deg_per_frame: f64,
    seed: u64,
    layout: &str,
    count: u32,
) -> Scene {
    scene(&format!(
        "seed = {seed}\n[camera]\nkind = \"orthographic\"\nwidth = 240\nheight = 200\nmm_per_px = 0.25\nfps = 500\nframes = 9\n\
         [[spheres]]\ndiameter_mm = 36\nposition_mm = [1.5, -2.0, 0]\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = {polar_deg}, azimuth_deg = {azimuth_deg}, deg_per_frame = {deg_per_frame} }}\n\
         [spheres.material]\nalbedo = 0.9\n\
         [[spheres.stickers]]\ncount = {count}\nlayout = \"{layout}\"\ndiameter_mm = 4.5\ncolor = [0.08, 0.62, 0.12]\n\
         [sensor]\nsupersampling = 2\nread_noise_dn = 2\nseed = {seed}\n"
    ))
}

/// Regression (found by fuzzing 600 cases): with this layout a circle of
/// r 20 px in the background beside the bead (r 72 px), supported only by
/// the bead's limb and the stickers there (30 % of its outline inside the
/// bead, support at the 0.3 minimum), was taken for a second sphere in
/// frame 0, and gave two extra windows refused as `sphere_not_found`.
/// Now the bead explains it: one sphere, one result per window.
#[test]
fn regression_a_circle_beside_a_bead_made_of_its_limb_is_not_a_sphere() {
    let c = run(&spin_scene(0.0, 0.0, 3.0, 552, "random", 16), Method::Auto);
    assert_eq!(
        c.len(),
        5,
        "{:?}",
        c.iter().map(|x| x.result.sphere).collect::<Vec<_>>()
    );
    assert!(
        c.iter()
            .all(|x| x.result.sphere == Some(0) && x.result.outcome.is_ok())
    );
}

proptest! {
    // 12 seeded cases in CI; PROPTEST_CASES=500 to fuzz longer.
    #![proptest_config(crate::helpers::proptest_config(12, 20261214))]

    /// Any axis, 3–10°/frame, 16 randomly placed stickers (some layouts leave
    /// the visible face nearly bare, some stickers touch): every window gives
    /// a finite ω or a typed failure.
    #[test]
    fn random_layouts_give_finite_omega_or_a_typed_failure(
        polar in 0.0f64..90.0, azimuth in -180.0f64..180.0, speed in 3.0f64..10.0, seed in 0u64..1000
    ) {
        let c = run(&spin_scene(polar, azimuth, speed, seed, "random", 16), Method::Auto);
        prop_assert_eq!(c.len(), 5, "seed {}: one result per window", seed);
        for x in &c {
            if let Ok(e) = &x.result.outcome {
                prop_assert!(e.omega.is_finite() && e.residual.is_finite(), "seed {seed}: non-finite omega");
            }
        }
    }

    /// The documented valid region of `auto`: any axis, 5–10°/frame, 20
    /// near-uniform (Fibonacci) stickers of 4.5 mm on a 36 mm sphere at
    /// 72 px radius: median within 3 % and 3°.
    #[test]
    fn auto_is_accurate_in_its_valid_region(
        polar in 0.0f64..90.0, azimuth in -180.0f64..180.0, speed in 5.0f64..10.0, seed in 0u64..1000
    ) {
        let c = run(&spin_scene(polar, azimuth, speed, seed, "fibonacci", 20), Method::Auto);
        let (sp, ax, ok) = medians(&c);
        prop_assert!(ok >= 3, "seed {seed} polar {polar:.1} az {azimuth:.1} speed {speed:.2}: {ok} ok windows");
        prop_assert!(sp < 0.03 && ax < 3.0, "seed {seed} polar {polar:.1} az {azimuth:.1} speed {speed:.2}: {:.2} % {ax:.2} deg", 100.0 * sp);
    }
}

#[test]
fn memory_does_not_grow_with_the_sequence() {
    // 600 frames through the streaming measurer: it holds at most the
    // longest window (3 × 5 frames by default) per sphere in view (the
    // frames are rendered once and replayed).
    let s = spin_scene(30.0, 20.0, 6.0, 7, "fibonacci", 20);
    let r = Renderer::new(&s);
    let frames: Vec<_> = (0..9).map(|i| r.frame(i)).collect();
    let mut o = MeasureOptions::new(500.0);
    o.stickers.kinds = vec![StickerKind::Color([20.0, 158.0, 31.0])];
    let mut m = spinbench::measure::Measurer::new(o).unwrap();
    let mut rows = 0;
    for i in 0..600u32 {
        let mut f = frames[(i % 9) as usize].clone();
        f.index = i;
        rows += m.push(&f).unwrap().len();
        assert!(
            m.held_frames() <= 15,
            "frame {i}: {} frames held",
            m.held_frames()
        );
    }
    assert_eq!(rows, 596, "one row per window of the single sphere");
}

/// Fast spin with a known layout: rendered balls of 10-20 hand-glued
/// (random) stickers at r >= 40 px, 60 and 120 deg per frame, measured with
/// the layout the renderer wrote and a top speed that bounds the truth.
#[test]
fn known_layout_measures_fast_spin_and_orientation() {
    use spinbench::measure::known_layout::Layout;
    use spinbench::sweep::run::layout_of;
    let mut speed_err = Vec::new();
    let mut axis_err = Vec::new();
    let mut orient_err = Vec::new();
    let mut windows = 0;
    for (k, (count, deg)) in [(10, 60.0), (14, 120.0), (20, 60.0), (16, 120.0)]
        .iter()
        .enumerate()
    {
        let s = scene(&format!(
            "seed = {}\n{}[light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n\
             [background]\ncolor = 0.08\n[[spheres]]\ndiameter_mm = 44\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {}, azimuth_deg = 20, deg_per_frame = {deg} }}\n[spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n\
             [[spheres.stickers]]\ncount = {count}\nlayout = \"random\"\ndiameter_mm = 5\ncolor = 0.04\n[sensor]\nread_noise_dn = 2\n",
            40 + k,
            crate::helpers::ortho(130, 120, 0.5, 400.0, 12),
            20 + 15 * k
        ));
        let layout: Layout = layout_of(&s.spheres[0]).unwrap();
        let mut o = MeasureOptions::new(400.0);
        o.stickers.kinds = vec![spinbench::StickerKind::Dark];
        o.layout = Some(layout.shared());
        // A top speed 1.3 x the truth: the next alias (360 - deg per frame)
        // lies above it for both speeds.
        o.max_speed_rad_s = Some(1.3 * f64::to_radians(*deg) * 400.0);
        let renderer = spinbench::Renderer::new(&s);
        let mut m = spinbench::Measurer::new(o).unwrap();
        let mut results = Vec::new();
        for i in 0..s.camera.frames {
            results.extend(m.push(&renderer.frame(i)).unwrap());
            for row in m.take_orientations() {
                let Some(x) = row.orientation else { continue };
                let (t, _) = spinbench::truth::frame_truth(&s, &renderer.camera, i);
                let q = t[0].camera_from_body;
                orient_err.push(x.camera_from_body.angle_between(q).to_degrees());
            }
        }
        results.extend(m.finish());
        let truth = s.omega_camera(0, 0.0);
        for r in &results {
            windows += 1;
            match &r.outcome {
                Ok(e) => {
                    speed_err.push((e.omega.length() / truth.length() - 1.0).abs());
                    axis_err.push(e.omega.angle_between(truth).to_degrees());
                }
                // With 10 stickers a frame may show fewer than 3 whole ones:
                // an honest refusal, never an alias (the top speed bounds it).
                Err(f) => assert_eq!(f.name(), "layout_unmatched", "{f}"),
            }
        }
    }
    // (Measured: 24 of 32; the 10-sticker ball often shows fewer than 3
    // whole stickers.)
    assert!(
        speed_err.len() * 10 >= windows * 7,
        "{} of {windows} windows answered",
        speed_err.len()
    );
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (s, a, q) = (
        med(&mut speed_err),
        med(&mut axis_err),
        med(&mut orient_err),
    );
    // Targets of the fast-spin issue: |omega| <= 1 %, axis <= 1 deg,
    // orientation <= 1 deg (medians).
    assert!(
        s <= 0.01 && a <= 1.0 && q <= 1.0,
        "median |w| {s:.4}, axis {a:.2} deg, orientation {q:.2} deg"
    );
    assert!(
        speed_err.iter().all(|e| *e < 0.10),
        "a window off by more than 10 %: {speed_err:?}"
    );
}

proptest::proptest! {
    #![proptest_config(crate::helpers::proptest_config(8, 0xfa57_5b1e))]
    /// No confidently wrong window with a known layout at 20-170 deg per
    /// frame, whatever the axis, layout and orientation, when the top speed
    /// bounds the truth (by 5-50 %): windows either answer within 10 % or
    /// refuse (aliases under the bound, too few stickers).
    #[test]
    fn known_layout_is_never_confidently_wrong(
        deg in 20.0f64..170.0,
        polar in 0.0f64..90.0,
        count in 12u32..21,
        margin in 1.05f64..1.5,
        seed in 0u64..10_000,
    ) {
        use spinbench::sweep::run::layout_of;
        let s = scene(&format!(
            "seed = {seed}\n{}[light]\nambient = 0.3\n[[light.directional]]\ndirection = [0.3, 0.2, 1]\nintensity = 0.7\n\
             [background]\ncolor = 0.08\n[[spheres]]\ndiameter_mm = 44\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {polar}, azimuth_deg = 70, deg_per_frame = {deg} }}\n[spheres.material]\nalbedo = 0.85\n\
             [[spheres.stickers]]\ncount = {count}\nlayout = \"random\"\ndiameter_mm = 5\ncolor = [0.1, 0.2, 0.8]\n[sensor]\nread_noise_dn = 2\n",
            crate::helpers::ortho(120, 120, 0.5, 500.0, 7)
        ));
        let mut o = MeasureOptions::new(500.0);
        o.layout = Some(layout_of(&s.spheres[0]).unwrap().shared());
        o.max_speed_rad_s = Some(margin * deg.to_radians() * 500.0);
        let renderer = spinbench::Renderer::new(&s);
        let frames: Vec<_> = (0..7).map(|i| renderer.frame(i)).collect();
        let truth = s.omega_camera(0, 0.0);
        for r in spinbench::measure_frames(&frames, o).unwrap() {
            if let Ok(e) = &r.outcome {
                let err = (e.omega.length() / truth.length() - 1.0).abs();
                let axis = e.omega.angle_between(truth).to_degrees();
                proptest::prop_assert!(err < 0.10 && axis < 10.0, "window {}: |w| off {err:.3}, axis {axis:.1} deg", r.frame_start);
            }
        }
    }
}

/// A ball of `count` hand-glued dark stickers spinning at `deg` per frame
/// (r = 44 px, 400 fps, read noise 2 DN); the stickers depend on `seed`
/// alone, so a slow and a fast take of one ball share them.
fn marked_ball(seed: u64, count: usize, deg: f64, polar: f64, frames: u32) -> Scene {
    scene(&format!(
        "seed = {seed}\n{}[light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n\
         [background]\ncolor = 0.08\n[[spheres]]\ndiameter_mm = 44\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = {polar}, azimuth_deg = 20, deg_per_frame = {deg} }}\n[spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n\
         [[spheres.stickers]]\ncount = {count}\nlayout = \"random\"\ndiameter_mm = 5\ncolor = 0.04\n[sensor]\nread_noise_dn = 2\n",
        crate::helpers::ortho(130, 120, 0.5, 400.0, frames),
    ))
}

/// `layout` with stickers closer than `touch` (rad) joined, transitively,
/// into one at their mean direction.
fn seen_as_one(
    layout: &spinbench::measure::known_layout::Layout,
    touch: f64,
) -> spinbench::measure::known_layout::Layout {
    let d = &layout.dirs;
    let mut group: Vec<usize> = (0..d.len()).collect();
    for i in 0..d.len() {
        for j in 0..i {
            if d[i].angle_between(d[j]) < touch {
                let (gi, gj) = (group[i], group[j]);
                group.iter_mut().filter(|g| **g == gi).for_each(|g| *g = gj);
            }
        }
    }
    let mut out = Vec::new();
    for g in 0..d.len() {
        let sum: DVec3 = (0..d.len()).filter(|&i| group[i] == g).map(|i| d[i]).sum();
        if sum.length() > 0.0 {
            out.push(sum.normalize());
        }
    }
    spinbench::measure::known_layout::Layout::from_dirs(&out).unwrap()
}

/// Learned layout (fast-spin issue, item 4): 30 frames at <= 15 deg/frame
/// give the layout within 1 deg rms of the truth; the fast takes of the
/// same balls (60 and 120 deg/frame) measured with it meet the known-layout
/// targets (1 %, 1 deg).
#[test]
fn layout_learned_from_slow_frames_measures_the_fast_ones() {
    use spinbench::measure::known_layout::{learn, orient};
    use spinbench::sweep::run::layout_of;
    let mut speed_err = Vec::new();
    let mut axis_err = Vec::new();
    let mut windows = 0;
    for (k, (count, slow, fast)) in [(14, 12.0, 60.0), (16, 15.0, 120.0), (20, 10.0, 60.0)]
        .iter()
        .enumerate()
    {
        let seed = 70 + k as u64;
        let polar = 35.0 + 20.0 * k as f64;
        let s = marked_ball(seed, *count, *slow, polar, 30);
        let mut o = MeasureOptions::new(400.0);
        o.stickers.kinds = vec![StickerKind::Dark];
        o.sightings = true;
        let renderer = Renderer::new(&s);
        let mut m = spinbench::Measurer::new(o.clone()).unwrap();
        for i in 0..s.camera.frames {
            m.push(&renderer.frame(i)).unwrap();
        }
        let learned = learn::learn(&m.take_sightings()).unwrap();
        // Against the truth: the rotation that carries the true layout onto
        // the learned one (the learned body frame is arbitrary), then the
        // rms over the stickers it matched.
        let truth = layout_of(&s.spheres[0]).unwrap();
        // (Random gluing lets stickers overlap: two that touch are one blob
        // to any camera, so the truth to recover has them as one sticker at
        // their mean direction.)
        // (Angular diameter of a 5 mm sticker on a 22 mm radius: 5 / 22 rad.)
        let seen = seen_as_one(&truth, 5.0 / 22.0);
        let fit = orient::orient(&learned.layout.dirs, &seen).unwrap();
        eprintln!(
            "ball {k}: {} markers learned (of {} glued), rms {:.2} deg from the truth",
            learned.layout.dirs.len(),
            truth.dirs.len(),
            fit.rms_rad.to_degrees(),
        );
        assert!(
            fit.matched == learned.layout.dirs.len() && fit.rms_rad.to_degrees() <= 1.0,
            "ball {k}: {} of {} learned markers on true ones, rms {:.2} deg (truth has {})",
            fit.matched,
            learned.layout.dirs.len(),
            fit.rms_rad.to_degrees(),
            truth.dirs.len()
        );
        // (Stickers never seen whole are absent; most are seen.)
        assert!(
            learned.layout.dirs.len() * 2 >= truth.dirs.len(),
            "ball {k}: {} of {} markers learned",
            learned.layout.dirs.len(),
            truth.dirs.len()
        );
        let fast_ball = marked_ball(seed, *count, *fast, polar, 12);
        assert_eq!(
            layout_of(&fast_ball.spheres[0]).unwrap(),
            truth,
            "same ball"
        );
        o.sightings = false;
        o.layout = Some(learned.layout.shared());
        o.max_speed_rad_s = Some(1.3 * f64::to_radians(*fast) * 400.0);
        let results = spinbench::measure::measure_frames(
            &(0..12)
                .map(|i| Renderer::new(&fast_ball).frame(i))
                .collect::<Vec<_>>(),
            o,
        )
        .unwrap();
        let w = fast_ball.omega_camera(0, 0.0);
        for r in &results {
            windows += 1;
            match &r.outcome {
                Ok(e) => {
                    speed_err.push((e.omega.length() / w.length() - 1.0).abs());
                    axis_err.push(e.omega.angle_between(w).to_degrees());
                }
                Err(f) => assert_eq!(f.name(), "layout_unmatched", "{f}"),
            }
        }
    }
    assert!(
        speed_err.len() * 10 >= windows * 7,
        "{} of {windows} windows answered",
        speed_err.len()
    );
    let med = |v: &[f64]| spinbench::sweep::compare::median(v).unwrap();
    let (s, a) = (med(&speed_err), med(&axis_err));
    eprintln!(
        "learned layouts: median |w| {s:.4}, axis {a:.2} deg, {} of {windows} answered",
        speed_err.len()
    );
    assert!(s <= 0.01 && a <= 1.0, "median |w| {s:.4}, axis {a:.2} deg");
    assert!(speed_err.iter().all(|e| *e < 0.10), "{speed_err:?}");
}

/// A symmetric layout (the Fibonacci 16 has an exact half-turn symmetry:
/// many views fit two orientations 180 deg apart) at fast spin: every frame's
/// candidates are carried and the window keeps the chain one spin explains,
/// so no window mixes branches into a wrong speed.
#[test]
fn symmetric_layout_keeps_one_branch_per_window() {
    use spinbench::sweep::run::layout_of;
    let mut errs = Vec::new();
    let mut windows = 0;
    let mut with_rivals = 0;
    for (k, deg) in [60.0, 120.0, 90.0].iter().enumerate() {
        let s = scene(&format!(
            "seed = {}\n{}[light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n\
             [background]\ncolor = 0.08\n[[spheres]]\ndiameter_mm = 44\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {}, azimuth_deg = 20, deg_per_frame = {deg} }}\n[spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n\
             [[spheres.stickers]]\ncount = 16\nlayout = \"fibonacci\"\ndiameter_mm = 5\ncolor = 0.04\n[sensor]\nread_noise_dn = 2\n",
            90 + k,
            crate::helpers::ortho(130, 120, 0.5, 400.0, 16),
            30 + 25 * k
        ));
        let mut o = MeasureOptions::new(400.0);
        o.stickers.kinds = vec![StickerKind::Dark];
        o.layout = Some(layout_of(&s.spheres[0]).unwrap().shared());
        o.max_speed_rad_s = Some(1.3 * f64::to_radians(*deg) * 400.0);
        let renderer = Renderer::new(&s);
        let mut m = spinbench::Measurer::new(o).unwrap();
        let mut results = Vec::new();
        for i in 0..s.camera.frames {
            results.extend(m.push(&renderer.frame(i)).unwrap());
            with_rivals += m
                .take_orientations()
                .iter()
                .filter(|r| {
                    r.orientation
                        .as_ref()
                        .is_some_and(|x| !x.alternatives.is_empty())
                })
                .count();
        }
        let w = s.omega_camera(0, 0.0);
        for r in &results {
            windows += 1;
            if let Ok(e) = &r.outcome {
                errs.push(
                    (e.omega.length() / w.length() - 1.0)
                        .abs()
                        .max(e.omega.angle_between(w).to_degrees() / 100.0),
                );
            }
        }
    }
    eprintln!(
        "symmetric layout: {} of {windows} answered, {with_rivals} frames with rivals, worst {:.4}",
        errs.len(),
        errs.iter().cloned().fold(0.0, f64::max)
    );
    // The premise: the symmetry shows (measured: 48 frames with a rival;
    // 36 of 36 windows answered, 14 of 36 when each frame kept its best).
    assert!(
        with_rivals >= 10,
        "{with_rivals} frames with rival orientations"
    );
    assert!(
        errs.len() * 10 >= windows * 7,
        "{} of {windows} answered",
        errs.len()
    );
    // Every answer within 1 % (and 1 deg, scaled as 1 deg = 1 %).
    assert!(errs.iter().all(|e| *e < 0.01), "{errs:?}");
}

//! Renderer round trips: what is drawn lies where the truth says.

use glam::{DQuat, DVec3};
use spinbench::Renderer;
use spinbench::truth::frame_truth;

use crate::helpers::{FLAT_LIGHT, moments, ortho, scene};

#[test]
fn noise_free_disk_matches_truth_centroid_and_area() {
    // Off-centre sphere in a non-square image, flat radiance 0.9 inside the disk.
    let s = scene(&format!(
        "{}{FLAT_LIGHT}[background]\ncolor = 0.0\n[[spheres]]\ndiameter_mm = 23.4\nposition_mm = [-7.3, 4.1, 0]\n[spheres.material]\nalbedo = 0.9\n[sensor]\nsupersampling = 8\n",
        ortho(301, 203, 0.2, 100.0, 1)
    ));
    let r = Renderer::new(&s);
    let rad: Vec<f32> = r.radiance(0).iter().map(|p| p[0]).collect();
    let (area, cu, cv, _) = moments(&rad, 301, 0.9);
    let (truth, _) = frame_truth(&s, &r.camera, 0);
    let o = truth[0].outline.unwrap();
    assert!((cu - o.center.x).abs() < 0.02, "u {cu} vs {}", o.center.x);
    assert!((cv - o.center.y).abs() < 0.02, "v {cv} vs {}", o.center.y);
    assert!(
        (area / o.area() - 1.0).abs() < 0.005,
        "area {area} vs {}",
        o.area()
    );
    // Truth itself: centre (−7.3, 4.1) mm → (150 − 36.5, 101 − 20.5) px, radius 58.5 px.
    assert!((o.center.x - 113.5).abs() < 1e-9 && (o.center.y - 80.5).abs() < 1e-9);
    assert!((truth[0].radius_px().unwrap() - 58.5).abs() < 1e-9);
}

#[test]
fn perspective_outline_matches_analytic_ellipse() {
    let s = scene(&format!(
        "[camera]\nkind = \"perspective\"\nwidth = 360\nheight = 250\nfocal_length_mm = 4\npixel_pitch_mm = 0.01\nposition_mm = [0, 0, 120]\nfps = 100\nframes = 1\n{FLAT_LIGHT}[background]\ncolor = 0.0\n[[spheres]]\ndiameter_mm = 20\nposition_mm = [40, -25, 0]\n[spheres.material]\nalbedo = 0.9\n[sensor]\nsupersampling = 8\n"
    ));
    let r = Renderer::new(&s);
    let rad: Vec<f32> = r.radiance(0).iter().map(|p| p[0]).collect();
    let (area, cu, cv, m2) = moments(&rad, 360, 0.9);
    let (truth, _) = frame_truth(&s, &r.camera, 0);
    let o = truth[0].outline.unwrap();
    // 21° off axis: the outline is ~7 % longer radially than across.
    assert!(
        o.semi_major / o.semi_minor > 1.05,
        "outline should be elongated: {o:?}"
    );
    assert!(
        (cu - o.center.x).abs() < 0.03 && (cv - o.center.y).abs() < 0.03,
        "({cu},{cv}) vs {:?}",
        o.center
    );
    assert!((area / o.area() - 1.0).abs() < 0.005);
    // Second moments of a uniform ellipse: eigenvalues a²/4 and b²/4.
    let tr = m2[0] + m2[2];
    let det = m2[0] * m2[2] - m2[1] * m2[1];
    let l1 = tr / 2.0 + (tr * tr / 4.0 - det).sqrt();
    let l2 = tr / 2.0 - (tr * tr / 4.0 - det).sqrt();
    assert!(((4.0 * l1).sqrt() / o.semi_major - 1.0).abs() < 0.005);
    assert!(((4.0 * l2).sqrt() / o.semi_minor - 1.0).abs() < 0.005);
    // The major axis points away from the principal point (radial elongation).
    let radial = (o.center.y - r.camera.principal().y).atan2(o.center.x - r.camera.principal().x);
    let d = (o.angle - radial).rem_euclid(std::f64::consts::PI);
    assert!(
        d.min(std::f64::consts::PI - d) < 1e-6,
        "angle {} radial {radial}",
        o.angle
    );
}

#[test]
fn sticker_appears_where_the_rotation_puts_it() {
    // One red sticker, body direction d; after rotation it must sit at the truth
    // centroid, which itself is the projection of camera_from_body · d for a
    // face-on cap.
    let d = DVec3::new(0.2, -0.1, 1.0).normalize();
    let s = scene(&format!(
        "{}{FLAT_LIGHT}[background]\ncolor = 0.0\n[[spheres]]\ndiameter_mm = 30\nposition_mm = [2.5, -1.5, 0]\nomega_rad_s = [3.0, 5.0, 1.0]\n[spheres.material]\nalbedo = 0.9\n[[spheres.stickers]]\ndirections = [[{}, {}, {}]]\nangular_radius_deg = 8\ncolor = [0.9, 0.0, 0.0]\n[sensor]\nsupersampling = 6\n",
        ortho(260, 220, 0.15, 50.0, 4),
        d.x,
        d.y,
        d.z
    ));
    let r = Renderer::new(&s);
    for frame in [0u32, 3] {
        let rad = r.radiance(frame);
        // Sticker coverage = red minus green: 0 on white and background, 0.9 on red.
        let cov: Vec<f32> = rad.iter().map(|p| p[0] - p[1]).collect();
        let (_, cu, cv, _) = moments(&cov, 260, 0.9);
        let (_, st) = frame_truth(&s, &r.camera, frame);
        let c = st[0].centroid_px.unwrap();
        assert!(
            (cu - c.x).abs() < 0.05 && (cv - c.y).abs() < 0.05,
            "frame {frame}: ({cu},{cv}) vs {c:?}"
        );
        // Where the exact rotation predicts the cap centre.
        let t = s.camera.frame_time_s(frame);
        let q = DQuat::from_scaled_axis(DVec3::new(3.0, 5.0, 1.0) * t);
        let dir = q * d;
        assert!((st[0].direction - dir).length() < 1e-9);
        let p = r
            .camera
            .camera_from_world_point(DVec3::new(2.5, -1.5, 0.0) + dir * 15.0);
        let uv = r.camera.project(p).unwrap();
        // The projected area centroid of a tilted cap sits inside its centre's
        // projection by about R sinθ (1 − cos β) = 100 px · sinθ · 0.0097 < 1 px.
        assert!((uv - c).length() < 1.0, "frame {frame}: {uv:?} vs {c:?}");
        assert!((st[0].visible_fraction - 1.0).abs() < 1e-12);
    }
}

#[test]
fn orientation_after_n_frames_is_the_exponential_of_omega() {
    let s = scene(&format!(
        "{}[[spheres]]\ndiameter_mm = 10\norientation = {{ axis = [1, 1, 0], angle_deg = 70 }}\nomega_rad_s = [4.0, -2.0, 9.0]\n",
        ortho(64, 48, 0.5, 250.0, 40)
    ));
    let r = Renderer::new(&s);
    let (t0, _) = frame_truth(&s, &r.camera, 0);
    let n = 37;
    let (tn, _) = frame_truth(&s, &r.camera, n);
    let dt = 1.0 / 250.0;
    let expect = DQuat::from_scaled_axis(DVec3::new(4.0, -2.0, 9.0) * (n as f64 * dt))
        * t0[0].camera_from_body;
    let diff = expect.angle_between(tn[0].camera_from_body);
    assert!(diff < 1e-10, "orientation differs by {diff} rad");
    assert!((tn[0].camera_from_body.length() - 1.0).abs() < 1e-12);
}

#[test]
fn motion_blur_of_a_translating_disk_is_centred_on_mid_exposure() {
    let s = scene(&format!(
        "[camera]\nkind = \"orthographic\"\nwidth = 200\nheight = 150\nmm_per_px = 0.1\nfps = 100\nexposure_s = 0.008\nframes = 3\n{FLAT_LIGHT}[background]\ncolor = 0.0\n[[spheres]]\ndiameter_mm = 6\nposition_mm = [-3, 1, 0]\nvelocity_mm_s = [250, -100, 0]\n[spheres.material]\nalbedo = 0.9\n[sensor]\nsupersampling = 4\ntime_samples = 16\n"
    ));
    let r = Renderer::new(&s);
    let rad: Vec<f32> = r.radiance(2).iter().map(|p| p[0]).collect();
    let (area, cu, cv, m2) = moments(&rad, 200, 0.9);
    let (truth, _) = frame_truth(&s, &r.camera, 2);
    let o = truth[0].outline.unwrap();
    // The smear is (2, −0.8) mm = (20, 8) px over the exposure: the blurred blob
    // keeps the disk's total, is centred on the mid-exposure position, and its
    // covariance is the disk's (r²/4) plus the smear's (s sᵀ/12, 16 samples).
    assert!(
        (cu - o.center.x).abs() < 0.05 && (cv - o.center.y).abs() < 0.05,
        "({cu},{cv}) vs {:?}",
        o.center
    );
    assert!((area / o.area() - 1.0).abs() < 0.01);
    let r2 = o.semi_major * o.semi_major / 4.0;
    let k = (16.0 * 16.0 - 1.0) / 12.0 / (16.0 * 16.0);
    let expect = [r2 + 400.0 * k, 160.0 * k, r2 + 64.0 * k];
    for i in 0..3 {
        assert!(
            (m2[i] - expect[i]).abs() < 1.0,
            "moment {i}: {m2:?} vs {expect:?}"
        );
    }
}

#[test]
fn same_seed_same_bytes_on_any_thread_count() {
    let s = scene(&format!(
        "{}[[spheres]]\ndiameter_mm = 30\nposition_mm = [1, 2, 0]\nspin = {{ polar_deg = 40, rpm = 300 }}\n[spheres.material]\ntexture = \"grain\"\nspecular = 0.4\n[[spheres.stickers]]\ncount = 10\nlayout = \"random\"\ndiameter_mm = 4\ncolor = [0.9, 0.1, 0.1]\n[sensor]\nsupersampling = 3\ntime_samples = 2\nread_noise_dn = 4\nfull_well_e = 3000\nbayer = true\ndefocus_sigma_px = 0.8\nseed = 11\n",
        ortho(180, 130, 0.25, 200.0, 2)
    ));
    let render_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| Renderer::new(&s).frame(1))
    };
    let a = render_with(1);
    let b = render_with(2);
    let c = render_with(2);
    assert_eq!(a, b);
    assert_eq!(b, c);
    let mut s2 = s.clone();
    s2.sensor.seed = 12;
    assert_ne!(
        Renderer::new(&s2).frame(1).data,
        a.data,
        "seed must change the noise"
    );
}

#[test]
fn noise_of_a_flat_patch_matches_the_sensor_model() {
    let s = scene(&format!(
        "{}[background]\ncolor = 0.4\n[sensor]\nsupersampling = 1\nread_noise_dn = 3.0\nfull_well_e = 2000\ngain = 1.0\nseed = 5\n",
        ortho(260, 200, 0.1, 100.0, 1)
    ));
    let f = Renderer::new(&s).frame(0);
    let raw = f.data.to_u16();
    let g: Vec<f64> = raw.chunks(3).map(|p| p[1] as f64).collect();
    let n = g.len() as f64;
    let mean = g.iter().sum::<f64>() / n;
    let var = g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Model: mean = 0.4 · 255 = 102 DN; variance = mean · 255 / 2000 + 3² + 1/12 (rounding).
    let expect_var = 102.0 * 255.0 / 2000.0 + 9.0 + 1.0 / 12.0;
    assert!((mean - 102.0).abs() < 0.1, "mean {mean}");
    assert!(
        (var / expect_var - 1.0).abs() < 0.03,
        "variance {var} vs {expect_var}"
    );
    // Channels are independent: R–G correlation is near zero.
    let r: Vec<f64> = raw.chunks(3).map(|p| p[0] as f64).collect();
    let mr = r.iter().sum::<f64>() / n;
    let cov = r
        .iter()
        .zip(&g)
        .map(|(a, b)| (a - mr) * (b - mean))
        .sum::<f64>()
        / (n - 1.0);
    assert!((cov / var).abs() < 0.02, "R-G correlation {}", cov / var);
}

#[test]
fn occluded_and_limb_stickers_report_partial_visibility() {
    // Sticker at the limb (direction ⟂ view): half visible. A second sphere in
    // front hides the first one's facing sticker completely.
    let s = scene(&format!(
        "{}[[spheres]]\ndiameter_mm = 20\n[[spheres.stickers]]\ndirections = [[1, 0, 0], [0, 0, 1]]\nangular_radius_deg = 10\ncolor = [1, 0, 0]\n[[spheres]]\ndiameter_mm = 6\nposition_mm = [0, 0, 30]\n",
        ortho(120, 100, 0.25, 100.0, 1)
    ));
    let r = Renderer::new(&s);
    let (_, st) = frame_truth(&s, &r.camera, 0);
    assert!(
        (st[0].visible_fraction - 0.5).abs() < 0.01,
        "limb {}",
        st[0].visible_fraction
    );
    assert_eq!(st[1].visible_fraction, 0.0);
    assert!(st[1].centroid_px.is_none() && st[1].center_px.is_none());
}

#[test]
fn adaptive_sampling_stays_close_to_full_sampling() {
    let base = format!(
        "{}[[spheres]]\ndiameter_mm = 24\nposition_mm = [1.3, -0.7, 0]\norientation = {{ axis = [1, 0, 1], angle_deg = 30 }}\n[spheres.material]\ntexture = \"grain\"\ngrain_scale_mm = 0.8\nspecular = 0.5\n[[spheres.stickers]]\ncount = 14\ndiameter_mm = 3\ncolor = [0.1, 0.7, 0.1]\n[sensor]\nsupersampling = 4\n",
        ortho(300, 260, 0.1, 100.0, 1)
    );
    let adaptive = scene(&base);
    let full = scene(&format!("{base}adaptive_sampling = false\n"));
    let a = Renderer::new(&adaptive).frame(0);
    let f = Renderer::new(&full).frame(0);
    let diffs: Vec<i32> = a
        .data
        .to_u16()
        .iter()
        .zip(&f.data.to_u16())
        .map(|(x, y)| *x as i32 - *y as i32)
        .collect();
    let mean_abs = diffs.iter().map(|d| d.abs() as f64).sum::<f64>() / diffs.len() as f64;
    let max = diffs.iter().map(|d| d.abs()).max().unwrap_or(0);
    // Smooth interiors differ only by second-order shading variation within a pixel.
    assert!(mean_abs < 0.05, "mean |diff| {mean_abs} DN");
    assert!(max <= 3, "max |diff| {max} DN");
}

/// What a frame of the sphere shows: area and centroid of the pixels above
/// `threshold` (brightest channel), the largest sample, and whether all
/// three channels agree everywhere.
fn frame_moments(f: &spinbench::Frame, threshold: f64) -> (f64, f64, f64, u16, bool) {
    let d = f.data.to_u16();
    let (mut n, mut su, mut sv) = (0.0, 0.0, 0.0);
    let mut grey = true;
    for (i, px) in d.chunks_exact(3).enumerate() {
        grey &= px[0] == px[1] && px[1] == px[2];
        if *px.iter().max().unwrap_or(&0) as f64 > threshold {
            let (u, v) = ((i % f.width as usize) as f64, (i / f.width as usize) as f64);
            n += 1.0;
            su += u;
            sv += v;
        }
    }
    (
        n,
        su / n,
        sv / n,
        d.iter().copied().max().unwrap_or(0),
        grey,
    )
}

proptest::proptest! {
    #![proptest_config(crate::helpers::proptest_config(6, 0x5eed_0b0e))]
    /// Every new surface, sensor and lens option draws what the truth says:
    /// a bumpy surface, a monochrome sensor, 8–16-bit data and a wide-angle
    /// pinhole with the ball anywhere in the frame. The outline is checked
    /// independently of the renderer's own sampling: the area and centroid
    /// of the thresholded frame against the truth's analytic ellipse.
    #[test]
    fn new_surface_sensor_and_lens_options_agree_with_truth(
        bump_deg in 0.0f64..8.0,
        bump_scale_deg in 5.0f64..40.0,
        mono in proptest::bool::ANY,
        bits_i in 0usize..4,
        // Ball position as a fraction of the frame's half-extent that keeps
        // its image inside the frame.
        fx in -0.62f64..0.62,
        fy in -0.55f64..0.55,
        seed in 0u64..1000,
    ) {
        let bits = [8u32, 10, 12, 16][bits_i];
        // A 90-degree pinhole (focal 160 px on a 320 px frame); a 60 mm ball
        // at 200 mm.
        let (w, h, f) = (320.0, 240.0, 160.0);
        let (x, y) = (fx * 200.0 * (w / 2.0) / f, fy * 200.0 * (h / 2.0) / f);
        let text = format!(
            "seed = {seed}\n[camera]\nkind = \"perspective\"\nwidth = 320\nheight = 240\nfocal_length_mm = 1.6\npixel_pitch_mm = 0.01\nposition_mm = [0, 0, 200]\nfps = 100\nframes = 1\n\
             [light]\nambient = 0.5\n[[light.point]]\nposition_mm = [0, 0, 200]\nintensity = 2.0\n[background]\ncolor = 0.0\n\
             [[spheres]]\ndiameter_mm = 60\nposition_mm = [{x}, {y}, 0]\norientation = {{ axis = [1, 1, 0], angle_deg = {} }}\n[spheres.material]\nalbedo = 0.8\nbump_deg = {bump_deg}\nbump_scale_deg = {bump_scale_deg}\n\
             [[spheres.stickers]]\ncount = 10\ndiameter_mm = 8\ncolor = [0.9, 0.7, 0.3]\n\
             [sensor]\nsupersampling = 4\nmonochrome = {mono}\nbit_depth = {bits}\n",
            seed % 360
        );
        let s = scene(&text);
        let r = Renderer::new(&s);
        let frame = r.frame(0);
        let max_dn = ((1u32 << bits) - 1) as f64;
        // The light sits at the pinhole, so the limb (where rays graze the
        // ball) gets ambient light only, all round: half that level
        // (0.5 × albedo) is the outline at half coverage, whatever the
        // bumps do to the lit shading inside.
        let (area, cu, cv, top, grey) = frame_moments(&frame, 0.25 * 0.8 * max_dn);
        let (truth, _) = frame_truth(&s, &r.camera, 0);
        let o = truth[0].outline.expect("ball in view");
        proptest::prop_assert!(top as f64 <= max_dn, "sample {top} above the {bits}-bit white level");
        // The brightest lit surface reaches at least 60 % of the white level.
        proptest::prop_assert!(top as f64 >= 0.6 * max_dn, "top {top} of {max_dn}");
        proptest::prop_assert_eq!(frame.data.bit_depth(), if bits == 8 { 8 } else { 16 });
        proptest::prop_assert!(!mono || grey, "a monochrome frame has equal channels");
        proptest::prop_assert!(mono || !grey, "a colour frame of coloured stickers is not grey");
        // A pixel-quantised outline of perimeter P: area within P/2 px², and
        // its centroid within 0.15 px (the binary mask quantises: 0.07 px
        // seen in 100 cases).
        let perimeter = std::f64::consts::PI * (o.semi_major + o.semi_minor);
        proptest::prop_assert!((area - o.area()).abs() < 0.5 * perimeter, "area {area} vs {}", o.area());
        proptest::prop_assert!(
            (cu - o.center.x).abs() < 0.15 && (cv - o.center.y).abs() < 0.15,
            "centroid ({cu:.2}, {cv:.2}) vs ({:.2}, {:.2})", o.center.x, o.center.y
        );
        // Bumps change the lit shading, nothing else: the same ball drawn
        // smooth differs inside, has the same outline.
        if bump_deg > 1.0 {
            let smooth = scene(&text.replace(&format!("bump_deg = {bump_deg}\n"), ""));
            let sf = Renderer::new(&smooth).frame(0);
            let (sa, ..) = frame_moments(&sf, 0.25 * 0.8 * max_dn);
            proptest::prop_assert!((sa - area).abs() < 0.1 * perimeter, "bumps moved the outline: {sa} vs {area}");
            let diff: f64 = frame.data.to_u16().iter().zip(sf.data.to_u16())
                .map(|(a, b)| (*a as f64 - b as f64).abs()).sum::<f64>() / area;
            proptest::prop_assert!(diff > 0.002 * max_dn, "bumps left the shading unchanged ({diff} DN per pixel)");
        }
    }
}

#[test]
fn dropped_frames_leave_gaps_in_files_and_truth() {
    let s = scene(&format!(
        "{}dropped_frames = [1, 4, 5]\n[[spheres]]\ndiameter_mm = 10\n[[spheres.stickers]]\ncount = 4\ndiameter_mm = 2\ncolor = [1, 0, 0]\n[sensor]\nsupersampling = 1\nmonochrome = true\nbit_depth = 12\n",
        ortho(60, 50, 0.25, 100.0, 8)
    ));
    let dir = tempfile::tempdir().unwrap();
    spinbench::sequence::write_sequence(&s, dir.path(), |_, _| {}).unwrap();
    let written: Vec<bool> = (0..8)
        .map(|i| dir.path().join(spinbench::sequence::frame_name(i)).exists())
        .collect();
    assert_eq!(written, [true, false, true, true, false, false, true, true]);
    let truth = std::fs::read_to_string(dir.path().join("truth.csv")).unwrap();
    let frames: Vec<&str> = truth
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(frames, ["0", "2", "3", "6", "7"]);
    // A monochrome 12-bit frame is written as a 16-bit grey PNG.
    let img = image::open(dir.path().join("frame_00000.png")).unwrap();
    assert!(
        matches!(img, image::DynamicImage::ImageLuma16(_)),
        "{:?}",
        img.color()
    );
    assert!(img.to_luma16().iter().all(|&x| x <= 4095));
    // A scene that drops frames outside the sequence is refused.
    let bad = format!(
        "{}dropped_frames = [9]\n[[spheres]]\ndiameter_mm = 10\n",
        ortho(60, 50, 0.25, 100.0, 8)
    );
    let e = spinbench::Scene::from_toml(&bad, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("dropped_frames"), "{e}");
}

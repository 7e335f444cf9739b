//! Hardening: random valid scenes, arbitrary images and arbitrary bytes.
//! Nothing here may panic; every bad input is a typed error naming what is
//! wrong. Seeded, with a fixed case count in CI; `PROPTEST_CASES=N` runs
//! longer (see FUZZING.md).

use proptest::prelude::*;
use spinbench::Renderer;
use spinbench::frame::{Frame, Samples};
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::{MeasureOptions, Measurer, Method, WindowResult};
use spinbench::scene::{Projection, Scene};
use spinbench::truth::frame_truth;

use crate::helpers::scene;

/// A random scene within the documented ranges, as TOML: camera kind and
/// size, 1-3 spheres inside the view, any spin, 0-30 stickers of any valid
/// size and layout, any sensor settings.
#[allow(clippy::too_many_arguments)]
fn scene_text(
    perspective: bool,
    (w, h): (u32, u32),
    spheres: &[(f64, f64, f64, f64, f64, f64)],
    (count, frac, layout): (u32, f64, bool),
    (ss, ts, noise, bayer, defocus, bits): (u32, u32, f64, bool, f64, u32),
    seed: u64,
) -> String {
    let mut t = format!("seed = {seed}\n[camera]\n");
    // Field of view: 0.2 mm per pixel at the sphere plane either way.
    if perspective {
        t += &format!(
            "kind = \"perspective\"\nwidth = {w}\nheight = {h}\nfocal_length_mm = 20\npixel_pitch_mm = 0.02\n\
             position_mm = [0, 0, 200]\nlook_at_mm = [0, 0, 0]\n"
        );
    } else {
        t += &format!("kind = \"orthographic\"\nwidth = {w}\nheight = {h}\nmm_per_px = 0.2\n");
    }
    t += "fps = 500\nexposure_s = 0.0005\nframes = 6\n";
    let (half_w, half_h) = (0.1 * w as f64, 0.1 * h as f64);
    for &(d, x, y, polar, az, speed) in spheres {
        // Diameter as a share of the short half-side; centre anywhere that
        // keeps the sphere inside the frame.
        let r = d * half_w.min(half_h);
        let (cx, cy) = (x * (half_w - r), y * (half_h - r));
        t += &format!(
            "[[spheres]]\ndiameter_mm = {}\nposition_mm = [{cx}, {cy}, 0]\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {polar}, azimuth_deg = {az}, deg_per_frame = {speed} }}\n\
             [spheres.material]\nalbedo = 0.85\n",
            2.0 * r
        );
        if count > 0 {
            t += &format!(
                "[[spheres.stickers]]\ncount = {count}\nlayout = \"{}\"\ndiameter_mm = {}\ncolor = [0.08, 0.62, 0.12]\n",
                if layout { "random" } else { "fibonacci" },
                frac * 2.0 * r
            );
        }
    }
    t += &format!(
        "[sensor]\nsupersampling = {ss}\ntime_samples = {ts}\nread_noise_dn = {noise}\nbayer = {bayer}\n\
         defocus_sigma_px = {defocus}\nbit_depth = {bits}\nseed = {seed}\n"
    );
    t
}

fn arb_scene() -> impl Strategy<Value = String> {
    (
        any::<bool>(),
        (48u32..160, 48u32..140),
        prop::collection::vec(
            (
                0.3f64..0.95,
                -1.0f64..1.0,
                -1.0f64..1.0,
                0.0f64..90.0,
                -180.0f64..180.0,
                0.0f64..30.0,
            ),
            1..=3,
        ),
        (0u32..30, 0.03f64..0.4, any::<bool>()),
        (
            1u32..=2,
            1u32..=3,
            0.0f64..8.0,
            any::<bool>(),
            0.0f64..1.5,
            prop::sample::select(vec![8u32, 16]),
        ),
        0u64..1_000_000,
    )
        .prop_map(|(p, size, spheres, st, sensor, seed)| {
            scene_text(p, size, &spheres, st, sensor, seed)
        })
}

/// Every window: ω finite with a finite residual, or a typed failure.
fn check_windows(rows: &[WindowResult]) -> Result<(), TestCaseError> {
    for r in rows {
        let outcomes = std::iter::once(&r.outcome).chain(r.also.iter().map(|(_, o)| o));
        for e in outcomes.flatten() {
            prop_assert!(
                e.omega.is_finite() && e.residual.is_finite() && e.stickers > 0,
                "ok row with {e:?}"
            );
        }
        // The CSV row of a failure has its ω fields empty, never "NaN".
        prop_assert!(!r.csv_row().contains("NaN") && !r.csv_row().contains("inf"));
    }
    Ok(())
}

fn measure_all(frames: &[Frame]) -> Vec<WindowResult> {
    let mut o = MeasureOptions::new(500.0);
    o.stickers.kinds = vec![StickerKind::Color([20.0, 158.0, 31.0])];
    o.also = vec![Method::Paper, Method::Tls, Method::Rigid];
    let mut m = Measurer::new(o).unwrap();
    let mut out = Vec::new();
    for f in frames {
        out.extend(m.push(f).unwrap());
    }
    out.extend(m.finish());
    out
}

proptest! {
    #![proptest_config(crate::helpers::proptest_config(10, 5150))]

    /// Any valid scene renders, and its truth agrees with its geometry.
    #[test]
    fn any_valid_scene_renders_with_consistent_truth(text in arb_scene()) {
        let s = scene(&text);
        let r = Renderer::new(&s);
        let f = r.frame(1);
        prop_assert_eq!(f.data.len(), (s.camera.width * s.camera.height * 3) as usize);
        let max = if s.sensor.bit_depth == 16 { 65535 } else { 255 };
        prop_assert_eq!(f.bit_depth(), s.sensor.bit_depth);
        prop_assert!(f.data.to_u16().iter().all(|&x| x <= max));
        let (spheres, stickers) = frame_truth(&s, &r.camera, 1);
        prop_assert_eq!(spheres.len(), s.spheres.len());
        for t in &spheres {
            prop_assert!((t.camera_from_body.length() - 1.0).abs() < 1e-9);
            prop_assert!(t.omega.is_finite());
            // Every sphere was placed inside the frame: its outline is there.
            prop_assert!(t.outline.is_some(), "sphere {} has no outline", t.sphere);
        }
        for st in &stickers {
            prop_assert!((0.0..=1.0).contains(&st.visible_fraction));
            prop_assert!((st.direction.length() - 1.0).abs() < 1e-9);
            prop_assert_eq!(st.centroid_px.is_some(), st.visible_fraction > 0.0);
            if matches!(s.camera.projection, Projection::Orthographic { .. }) {
                // Seen only from the front (a cap can peek over the limb by
                // its own angular radius, at most 0.4 of the diameter here).
                if st.visible_fraction > 0.0 {
                    prop_assert!(st.direction.z > -0.45, "{st:?}");
                }
            }
        }
        // (scene, seed) rebuilds the frame bit for bit.
        prop_assert_eq!(&Renderer::new(&scene(&text)).frame(1).data, &f.data);
    }

    /// Measuring any rendered sequence gives, for every window and method,
    /// a finite ω or a typed failure (the accuracy bound of auto's valid
    /// region is `measure_roundtrip::auto_is_accurate_in_its_valid_region`).
    #[test]
    fn measuring_any_scene_gives_finite_omega_or_a_typed_failure(text in arb_scene()) {
        let s = scene(&text);
        let r = Renderer::new(&s);
        let frames: Vec<Frame> = (0..6).map(|i| r.frame(i)).collect();
        check_windows(&measure_all(&frames))?;
    }

    /// Random little images (any size from 1 x 1, any content) never make
    /// the measurement panic.
    #[test]
    fn arbitrary_small_images_never_panic(
        w in 1u32..48, h in 1u32..48, bytes in prop::collection::vec(any::<u8>(), 64), sixteen in any::<bool>()
    ) {
        let n = (w * h * 3) as usize;
        let data: Vec<u16> = (0..n)
            .map(|i| {
                let b = bytes[i % bytes.len()] as u16;
                if sixteen { b * 257 } else { b }
            })
            .collect();
        let frames: Vec<Frame> = (0..6u32)
            .map(|i| Frame { index: i, time_s: 0.0, width: w, height: h, data: Samples::from_u16(if sixteen { 16 } else { 8 }, data.clone()) })
            .collect();
        check_windows(&measure_all(&frames))?;
    }

    /// Arbitrary bytes as a scene file: an error naming the file.
    #[test]
    fn arbitrary_bytes_as_a_scene_name_the_file(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("fuzzed_scene.toml");
        std::fs::write(&p, &bytes).unwrap();
        if let Err(e) = Scene::load(&p) {
            prop_assert!(e.to_string().contains("fuzzed_scene.toml"), "{e}");
        }
    }

    /// A valid scene with one value replaced by nonsense: an error naming
    /// the file and the key.
    #[test]
    fn a_bad_value_names_its_key(
        key in prop::sample::select(vec![
            ("diameter_mm = 40", "spheres[0].diameter_mm"),
            ("fps = 500", "camera.fps"),
            ("mm_per_px = 0.2", "camera.mm_per_px"),
            ("count = 14", "spheres[0].stickers[0].count"),
            ("read_noise_dn = 1.5", "sensor.read_noise_dn"),
            ("albedo = 0.92", "spheres[0].material.albedo"),
        ]),
        bad in prop::sample::select(vec!["-1", "nan", "inf", "\"x\"", "[1, 2]", "1e309", "-0.0"]),
    ) {
        let base = "[camera]\nkind = \"orthographic\"\nwidth = 64\nheight = 64\nmm_per_px = 0.2\nfps = 500\nframes = 2\n\
                    [[spheres]]\ndiameter_mm = 40\n[spheres.material]\nalbedo = 0.92\n\
                    [[spheres.stickers]]\ncount = 14\ndiameter_mm = 5\ncolor = [0.1, 0.6, 0.1]\n\
                    [sensor]\nread_noise_dn = 1.5\n";
        prop_assert!(base.contains(key.0));
        let (name, _) = key.0.split_once(" = ").unwrap();
        let text = base.replace(key.0, &format!("{name} = {bad}"));
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("edited.toml");
        std::fs::write(&p, &text).unwrap();
        // Some replacements are valid (a noise of 0, say); the others must
        // say which file and which key.
        if let Err(e) = Scene::load(&p) {
            let e = e.to_string();
            prop_assert!(e.contains("edited.toml"), "{e}");
            prop_assert!(e.contains(key.1) || e.contains(name), "{bad} for {}: {e}", key.1);
        }
    }

    /// Arbitrary bytes, and truncated real files, as image files: an error
    /// naming the file, never a panic.
    #[test]
    fn arbitrary_bytes_as_an_image_name_the_file(
        bytes in prop::collection::vec(any::<u8>(), 0..300),
        ext in prop::sample::select(vec!["png", "tif", "jpg", "bmp"]),
        cut in 0.0f64..1.0,
    ) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(format!("fuzzed.{ext}"));
        std::fs::write(&p, &bytes).unwrap();
        if let Err(e) = Frame::load(&p, 0, 0.0) {
            prop_assert!(e.to_string().contains("fuzzed."), "{e}");
        }
        // A real image of that format, cut short.
        let img = image::RgbImage::from_fn(40, 30, |u, v| image::Rgb([(u * 6) as u8, (v * 8) as u8, 90]));
        let real = d.path().join(format!("real.{ext}"));
        img.save(&real).unwrap();
        let all = std::fs::read(&real).unwrap();
        let cut_at = ((all.len() as f64 * cut) as usize).min(all.len().saturating_sub(1));
        let short = d.path().join(format!("short.{ext}"));
        std::fs::write(&short, &all[..cut_at]).unwrap();
        if let Err(e) = Frame::load(&short, 0, 0.0) {
            prop_assert!(e.to_string().contains("short."), "{e}");
        }
    }
}

/// Named hard images: each gives typed failures (or ω), never a panic.
#[test]
fn hard_images_give_typed_failures() {
    let flat = |w: u32, h: u32, v: u8| Frame {
        index: 0,
        time_s: 0.0,
        width: w,
        height: h,
        data: Samples::Eight(vec![v; (w * h * 3) as usize]),
    };
    let noise = {
        let mut x = 12345u32;
        let data = (0..200 * 150 * 3)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (x % 256) as u8
            })
            .collect();
        Frame {
            data: Samples::Eight(data),
            ..flat(200, 150, 0)
        }
    };
    let rendered = |body: &str| {
        let s = scene(&format!(
            "[camera]\nkind = \"orthographic\"\nwidth = 160\nheight = 120\nmm_per_px = 0.25\nfps = 500\nframes = 6\n{body}\
             [sensor]\nsupersampling = 2\nread_noise_dn = 2\n"
        ));
        let r = Renderer::new(&s);
        (0..6).map(|i| r.frame(i)).collect::<Vec<_>>()
    };
    let ball = |d: f64, x: f64, y: f64| {
        format!(
            "[[spheres]]\ndiameter_mm = {d}\nposition_mm = [{x}, {y}, 0]\nspin = {{ polar_deg = 30, deg_per_frame = 6 }}\n\
             [spheres.material]\nalbedo = 0.9\n[[spheres.stickers]]\ncount = 16\ndiameter_mm = {}\ncolor = [0.08, 0.62, 0.12]\n",
            0.12 * d
        )
    };
    let touching: String = (0..4)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .map(|(i, j)| ball(9.9, -15.0 + 10.0 * i as f64, -10.0 + 10.0 * j as f64))
        .collect();
    let cases: Vec<(&str, Vec<Frame>)> = vec![
        ("noise", vec![noise; 6]),
        ("all black", vec![flat(120, 90, 0); 6]),
        ("all white", vec![flat(120, 90, 255); 6]),
        ("1 x 1", vec![flat(1, 1, 128); 6]),
        ("1 x 20000", vec![flat(1, 20000, 128); 6]),
        ("20000 x 1", vec![flat(20000, 1, 128); 6]),
        (
            "sphere cut by the frame edge",
            rendered(&ball(24.0, 17.0, 0.0)),
        ),
        ("sphere filling the frame", rendered(&ball(44.0, 0.0, 0.0))),
        ("many touching spheres", rendered(&touching)),
        (
            "saturated highlights",
            rendered(&format!(
                "[light]\nambient = 0.6\n[[light.directional]]\ndirection = [0.2, 0.3, 1]\nintensity = 3\n{}",
                ball(20.0, 0.0, 0.0)
                    .replace("albedo = 0.9", "albedo = 0.9\nspecular = 1\nshininess = 20")
            )),
        ),
    ];
    for (name, frames) in cases {
        let rows = measure_all(&frames);
        assert!(!rows.is_empty(), "{name}: no rows");
        check_windows(&rows).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Saturation clips the sphere, but the sphere is still found.
        if name == "saturated highlights" {
            assert!(
                rows.iter().any(|r| r.radius.is_some()),
                "{name}: sphere lost"
            );
        }
    }
}

/// Frames a library user builds by hand with inconsistent fields are
/// refused with a typed error, not an index panic.
#[test]
fn inconsistent_frames_are_refused() {
    let mut m = Measurer::new(MeasureOptions::new(100.0)).unwrap();
    let short = Frame {
        index: 0,
        time_s: 0.0,
        width: 10,
        height: 10,
        data: Samples::Eight(vec![0; 299]),
    };
    let e = m.push(&short).unwrap_err().to_string();
    assert!(e.contains("299 samples"), "{e}");
    // (A bit depth other than 8 or 16 cannot be built: `Samples` has no such variant.)
    let eight = Frame {
        data: Samples::Eight(vec![0; 300]),
        ..short.clone()
    };
    m.push(&eight).unwrap();
    let sixteen = Frame {
        index: 1,
        data: Samples::Sixteen(vec![0; 300]),
        ..eight.clone()
    };
    let e = m.push(&sixteen).unwrap_err().to_string();
    assert!(e.contains("16-bit") && e.contains("8-bit"), "{e}");
}

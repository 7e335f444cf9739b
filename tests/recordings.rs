//! Real recordings in: frame numbers from file names, dropped frames,
//! timestamps files, camera bit depths, and what `measure` says when
//! nothing works. Each test renders a sequence, turns it into what a camera
//! would have written, and checks every `ok` row against the truth.

use std::path::Path;
use std::process::Command;

use spinbench::Renderer;
use spinbench::frame::{Frame, Samples};
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::{MeasureOptions, measure_frames};

use crate::helpers::{crop, scene};

const SCENE: &str = r#"
seed = 11
[camera]
kind = "orthographic"
width = 200
height = 170
mm_per_px = 0.25
fps = 1000
frames = 16
[[spheres]]
diameter_mm = 36
position_mm = [1.0, -1.5, 0]
spin = { polar_deg = 35, azimuth_deg = 50, deg_per_frame = 5 }
[spheres.material]
albedo = [0.95, 0.55, 0.15]
[[spheres.stickers]]
count = 20
diameter_mm = 4
color = [0.03, 0.03, 0.03]
[sensor]
supersampling = 2
read_noise_dn = 2
"#;

/// |ω| of the scene, rad/s (5°/frame at 1000 fps).
const TRUE_W: f64 = 5.0 * std::f64::consts::PI / 180.0 * 1000.0;

fn render_to(dir: &Path) {
    let s = scene(SCENE);
    let r = Renderer::new(&s);
    for i in 0..s.camera.frames {
        r.frame(i)
            .save_png(&dir.join(format!("img{i:04}.png")))
            .unwrap();
    }
}

fn measure(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .arg("measure")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// (frame_start, frame_end, |ω|) of the ok rows; the number of rows.
fn ok_rows(csv_text: &str) -> (Vec<(u32, u32, f64)>, usize) {
    let mut rdr = csv::Reader::from_reader(csv_text.as_bytes());
    let h = rdr.headers().unwrap().clone();
    let c = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (mut ok, mut n) = (Vec::new(), 0);
    for r in rdr.records() {
        let r = r.unwrap();
        n += 1;
        if &r[c("status")] == "ok" {
            ok.push((
                r[c("frame_start")].parse().unwrap(),
                r[c("frame_end")].parse().unwrap(),
                r[c("omega_rad_s")].parse().unwrap(),
            ));
        }
    }
    (ok, n)
}

#[test]
fn a_dropped_frame_is_a_gap_of_the_right_length() {
    // img0007.png missing: frame numbers come from the names, so windows
    // across the gap span 5 frames of 6 periods and still give the true ω
    // (before, every such window was 20-30 % high, status ok).
    let d = tempfile::tempdir().unwrap();
    render_to(d.path());
    std::fs::remove_file(d.path().join("img0007.png")).unwrap();
    let dir = d.path().to_str().unwrap();
    let (code, out, err) = measure(&[dir, "--fps", "1000", "--markers", "dark"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 missing"), "{err}");
    let (ok, n) = ok_rows(&out);
    assert!(n >= 10 && ok.len() >= 9, "{n} rows, {} ok\n{out}", ok.len());
    let across = ok.iter().filter(|(a, b, _)| *a < 7 && *b > 7).count();
    assert!(across >= 3, "{ok:?}");
    for (a, b, w) in &ok {
        assert!(
            (w / TRUE_W - 1.0).abs() < 0.02,
            "frames {a}-{b}: {w} vs {TRUE_W}"
        );
    }
    // The dry run lists what would be read, with numbers and times.
    let (code, out, _) = measure(&[dir, "--fps", "1000", "--dry-run"]);
    assert_eq!(code, 0);
    assert!(
        out.lines().any(|l| l.starts_with("8,0.008000000,")),
        "{out}"
    );
    assert!(!out.contains("img0007"));
}

#[test]
fn a_timestamps_file_gives_the_times_of_unnumbered_files() {
    // Names without numbers and two frames dropped: only the timestamps
    // file knows the times; with it every ok row is within 2 %.
    let d = tempfile::tempdir().unwrap();
    render_to(d.path());
    let dir = d.path().join("seq");
    std::fs::create_dir(&dir).unwrap();
    let names = [
        "a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n",
    ];
    let mut csv_text = String::from("file,time_s\n");
    let kept: Vec<u32> = (0..16).filter(|i| *i != 5 && *i != 9).collect();
    for (name, i) in names.iter().zip(&kept) {
        let file = format!("shot_{name}.png");
        std::fs::copy(d.path().join(format!("img{i:04}.png")), dir.join(&file)).unwrap();
        csv_text.push_str(&format!("{file},{}\n", *i as f64 / 1000.0));
    }
    let ts = d.path().join("times.csv");
    std::fs::write(&ts, csv_text).unwrap();
    let (code, out, err) = measure(&[
        dir.to_str().unwrap(),
        "--fps",
        "1000",
        "--timestamps",
        ts.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (ok, _) = ok_rows(&out);
    assert!(ok.len() >= 6, "{out}\n{err}");
    for (a, b, w) in &ok {
        assert!(
            (w / TRUE_W - 1.0).abs() < 0.02,
            "frames {a}-{b}: {w} vs {TRUE_W}"
        );
    }
    // A file the timestamps do not list is an input error naming it.
    std::fs::copy(dir.join("shot_a.png"), dir.join("shot_z.png")).unwrap();
    let (code, _, err) = measure(&[
        dir.to_str().unwrap(),
        "--fps",
        "1000",
        "--timestamps",
        ts.to_str().unwrap(),
    ]);
    assert_eq!(code, 4, "{err}");
    assert!(err.contains("shot_z.png"), "{err}");
}

#[test]
fn no_window_ok_exits_7_with_its_rows_written() {
    let d = tempfile::tempdir().unwrap();
    render_to(d.path());
    let (code, out, err) = measure(&[
        d.path().to_str().unwrap(),
        "--fps",
        "1000",
        "--markers",
        "green",
    ]);
    assert_eq!(code, 7, "{err}");
    let (ok, n) = ok_rows(&out);
    assert!(ok.is_empty() && n >= 10, "{out}");
    assert!(out.contains("no_markers"), "{out}");
    assert!(err.contains("0 windows ok"), "{err}");
}

#[test]
fn twelve_bit_data_in_16_bit_files_measures_like_full_range() {
    // The same frames as 16-bit samples, and as a 12-bit camera stores them
    // (values up to 4095 in a 16-bit file): the white level is detected
    // from the first frame and both give the same ω (within 0.2 %).
    let s = scene(SCENE);
    let r = Renderer::new(&s);
    let full: Vec<Frame> = (0..s.camera.frames)
        .map(|i| {
            let f = r.frame(i);
            let d: Vec<u16> = f.data.to_u16().iter().map(|&x| x * 257).collect();
            Frame {
                data: Samples::from_u16(16, d),
                ..f
            }
        })
        .collect();
    let twelve: Vec<Frame> = full
        .iter()
        .map(|f| {
            let d: Vec<u16> = f.data.to_u16().iter().map(|&x| x >> 4).collect();
            Frame {
                data: Samples::from_u16(16, d),
                ..f.clone()
            }
        })
        .collect();
    let mut o = MeasureOptions::new(1000.0);
    o.stickers.kinds = vec![StickerKind::Dark];
    let mean_w = |frames: &[Frame]| {
        let rows = measure_frames(frames, o.clone()).unwrap();
        let w: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok().map(|e| e.omega.length()))
            .collect();
        assert!(w.len() >= 10, "{} ok of {}", w.len(), rows.len());
        w.iter().sum::<f64>() / w.len() as f64
    };
    let (a, b) = (mean_w(&full), mean_w(&twelve));
    assert!((a / TRUE_W - 1.0).abs() < 0.01, "{a}");
    assert!((b / a - 1.0).abs() < 0.002, "12-bit {b} vs 16-bit {a}");
}

#[test]
fn a_tiff_stack_gives_the_same_rows_as_its_pages_as_files() {
    // The 16 frames as one multi-page TIFF (how Fiji saves a sequence),
    // and as 16 PNGs: the same rows, number for number.
    use tiff::encoder::{TiffEncoder, colortype};
    let d = tempfile::tempdir().unwrap();
    render_to(d.path());
    let s = scene(SCENE);
    let stack = d.path().join("stack").join("run.tif");
    std::fs::create_dir_all(stack.parent().unwrap()).unwrap();
    {
        let mut enc = TiffEncoder::new(std::fs::File::create(&stack).unwrap()).unwrap();
        let r = Renderer::new(&s);
        for i in 0..s.camera.frames {
            let f = r.frame(i);
            let Samples::Eight(data) = &f.data else {
                panic!("8-bit scene")
            };
            enc.write_image::<colortype::RGB8>(f.width, f.height, data)
                .unwrap();
        }
    }
    let dir = d.path().to_str().unwrap();
    let (code, pngs, err) = measure(&[dir, "--fps", "1000", "--markers", "dark"]);
    assert_eq!(code, 0, "{err}");
    let (code, pages, err) = measure(&[
        stack.to_str().unwrap(),
        "--fps",
        "1000",
        "--markers",
        "dark",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("a TIFF stack of 16 pages"), "{err}");
    assert_eq!(pngs, pages);
    let (ok, n) = ok_rows(&pages);
    assert!(n == 12 && ok.len() == 12, "{n} rows, {} ok", ok.len());
    // A stack cut short is an input error after the rows it could give.
    let bytes = std::fs::read(&stack).unwrap();
    std::fs::write(&stack, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let (code, _, err) = measure(&[
        stack.to_str().unwrap(),
        "--fps",
        "1000",
        "--markers",
        "dark",
    ]);
    assert_eq!(code, 4, "{err}");
}

#[test]
fn crops_of_varying_size_measure_like_the_full_frames() {
    // Per-ball crops, as SpinDOE stores its table-tennis frames: each frame
    // cut around the ball with a margin that changes from frame to frame
    // (12-20 px), so the crops differ in size and the ball sits at a
    // different place in each. With the crop origins in the timestamps
    // file the centres come out in full-frame pixels; ω matches the full
    // frames' within 0.2 % per window.
    let d = tempfile::tempdir().unwrap();
    let s = scene(SCENE);
    let r = Renderer::new(&s);
    let full = d.path().join("full");
    let crops = d.path().join("crops");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::create_dir_all(&crops).unwrap();
    let mut stamps = String::from("file,time_s,x0_px,y0_px\n");
    // The ball: centre (104, 91) px, radius 72 px in this scene.
    for i in 0..s.camera.frames {
        let f = r.frame(i);
        f.save_png(&full.join(format!("img{i:04}.png"))).unwrap();
        let m = 12 + (i * 5) % 9;
        let (x0, y0) = (104 - 72 - m as i64, 91 - 72 - (m as i64 + i as i64 % 3));
        let (x0, y0) = (x0.max(0) as u32, y0.max(0) as u32);
        let (w, h) = (
            (104 + 72 + m).min(f.width) - x0,
            (91 + 72 + m).min(f.height) - y0,
        );
        let c = crop(&f, x0, y0, w, h);
        let name = format!("ball_{i:04}.png");
        c.save_png(&crops.join(&name)).unwrap();
        stamps.push_str(&format!("{name},{},{x0},{y0}\n", i as f64 / 1000.0));
    }
    let ts = d.path().join("times.csv");
    std::fs::write(&ts, stamps).unwrap();
    let (code, out_full, err) =
        measure(&[full.to_str().unwrap(), "--fps", "1000", "--markers", "dark"]);
    assert_eq!(code, 0, "{err}");
    let args = [
        crops.to_str().unwrap(),
        "--fps",
        "1000",
        "--markers",
        "dark",
    ];
    // Without being told, crops of changing size are an input error that
    // says what to do.
    let (code, _, err) = measure(&args);
    assert_eq!(code, 4, "{err}");
    assert!(err.contains("--crops"), "{err}");
    let mut told = args.to_vec();
    told.extend(["--timestamps", ts.to_str().unwrap()]);
    let (code, out_crops, err) = measure(&told);
    assert_eq!(code, 0, "{err}");
    let (a, _) = ok_rows(&out_full);
    let (b, _) = ok_rows(&out_crops);
    assert_eq!(a.len(), 12);
    assert_eq!(b.len(), 12, "{out_crops}");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.0, x.1), (y.0, y.1));
        assert!((y.2 / x.2 - 1.0).abs() < 0.002, "{x:?} vs {y:?}");
        assert!((y.2 / TRUE_W - 1.0).abs() < 0.02, "{y:?}");
    }
    // Centres in full-frame pixels.
    let centre = |text: &str| -> Vec<(f64, f64)> {
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        rdr.deserialize::<std::collections::HashMap<String, String>>()
            .map(|r| {
                let r = r.unwrap();
                (
                    r["center_x_px"].parse().unwrap(),
                    r["center_y_px"].parse().unwrap(),
                )
            })
            .collect()
    };
    for (p, q) in centre(&out_full).iter().zip(centre(&out_crops).iter()) {
        assert!(
            (p.0 - q.0).abs() < 0.05 && (p.1 - q.1).abs() < 0.05,
            "{p:?} vs {q:?}"
        );
    }
}

/// The scene's frames rendered once, as PNG bytes (the property test below
/// copies them into a new folder per case).
fn rendered_pngs() -> &'static Vec<Vec<u8>> {
    static PNGS: std::sync::OnceLock<Vec<Vec<u8>>> = std::sync::OnceLock::new();
    PNGS.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        render_to(d.path());
        (0..16)
            .map(|i| std::fs::read(d.path().join(format!("img{i:04}.png"))).unwrap())
            .collect()
    })
}

proptest::proptest! {
    // 8 seeded cases in CI; PROPTEST_CASES=200 to fuzz longer.
    #![proptest_config(crate::helpers::proptest_config(8, 20261217))]

    /// What happens to real folders: frames dropped, a frame saved twice
    /// under another name, names re-cased, stray files of other types.
    /// Every `ok` row must be within 2 % of the truth, or the run refused
    /// with an input error naming the problem; never a confident wrong ω.
    #[test]
    fn damaged_folders_never_give_a_confident_wrong_omega(
        dropped in proptest::collection::btree_set(1u32..15, 0..4),
        duplicate in proptest::option::of(0u32..16),
        upper in proptest::collection::btree_set(0u32..16, 0..6),
        stray in proptest::bool::ANY,
    ) {
        let d = tempfile::tempdir().unwrap();
        for (i, png) in rendered_pngs().iter().enumerate() {
            let i = i as u32;
            if dropped.contains(&i) {
                continue;
            }
            let name = if upper.contains(&i) { format!("IMG{i:04}.PNG") } else { format!("img{i:04}.png") };
            std::fs::write(d.path().join(name), png).unwrap();
        }
        if let Some(k) = duplicate {
            // The same frame number again, under another name.
            std::fs::write(d.path().join(format!("img{k:04}_copy.png")), &rendered_pngs()[k as usize]).unwrap();
        }
        if stray {
            std::fs::write(d.path().join("notes.txt"), "exposure 1/2000").unwrap();
            std::fs::write(d.path().join("img0003.png.bak"), "old").unwrap();
        }
        let dir = d.path().to_str().unwrap();
        let (code, out, err) = measure(&[dir, "--fps", "1000", "--markers", "dark"]);
        // (A copy of a dropped frame fills its place: no duplicate then.)
        if duplicate.is_some_and(|k| !dropped.contains(&k)) {
            // img0005.png and img0005_copy.png carry the same number.
            proptest::prop_assert_eq!(code, 4, "{}", err);
            proptest::prop_assert!(err.contains("appears twice"), "{}", err);
            return Ok(());
        }
        proptest::prop_assert!(code == 0 || code == 7, "exit {}: {}", code, err);
        if stray {
            proptest::prop_assert!(err.contains("skipped 2 files"), "{}", err);
        }
        let (ok, _) = ok_rows(&out);
        for (a, b, w) in &ok {
            proptest::prop_assert!((w / TRUE_W - 1.0).abs() < 0.02,
                "frames {}-{}: {} vs {} (dropped {:?})", a, b, w, TRUE_W, dropped);
        }
        // With at most 3 frames dropped, most windows still measure.
        proptest::prop_assert!(ok.len() >= 4, "{} ok\n{}", ok.len(), out);
    }
}

/// Frames decoded ahead on other threads come out as the plan reads them,
/// one by one in order: each equal to its file loaded in place, with the
/// plan's number and time (so the rows cannot depend on the threads).
#[test]
fn frames_decoded_ahead_are_the_plans_frames_in_order() {
    let d = tempfile::tempdir().unwrap();
    render_to(d.path());
    let rec = spinbench::input::Recording::open(
        &[d.path().to_path_buf()],
        1000.0,
        &spinbench::input::Timing::default(),
    )
    .unwrap();
    let mut n = 0;
    let mut frames = rec.frames();
    while let Some((p, f)) = frames.next() {
        let f = f.unwrap();
        assert_eq!(f, Frame::load(&p.path, p.number, p.time_s).unwrap());
        assert_eq!((f.index, f.time_s), (p.number, p.time_s));
        n += 1;
        // Every other frame given back: the next ones decode into it.
        if n % 2 == 0 {
            frames.recycle(f);
        }
    }
    assert_eq!(n, rec.plan.len());
    // Buffers given back are decoded into whatever the next image's size
    // and kind (RGB, grey, 16-bit).
    let mixed = tempfile::tempdir().unwrap();
    let rgb = |w: u32, h: u32| {
        image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([x as u8, y as u8, 7])
        }))
    };
    let images = [
        rgb(12, 9),
        rgb(30, 4),
        image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(5, 5, |x, _| {
            image::Luma([x as u8])
        })),
        rgb(3, 2),
        image::DynamicImage::ImageRgb16(image::ImageBuffer::from_fn(4, 4, |x, _| {
            image::Rgb([x as u16 * 4000, 9, 60000])
        })),
        rgb(12, 9),
    ];
    for (i, img) in images.iter().enumerate() {
        img.save(mixed.path().join(format!("f{i:02}.png"))).unwrap();
    }
    let rec = spinbench::input::Recording::open(
        &[mixed.path().to_path_buf()],
        1000.0,
        &spinbench::input::Timing::default(),
    )
    .unwrap();
    let mut frames = rec.frames();
    let mut n = 0;
    while let Some((p, f)) = frames.next() {
        let f = f.unwrap();
        assert_eq!(
            f,
            Frame::load(&p.path, p.number, p.time_s).unwrap(),
            "{}",
            p.path.display()
        );
        n += 1;
        frames.recycle(f);
    }
    assert_eq!(n, images.len());
    // Stopping early leaves no decoder behind to block (the reader is
    // dropped mid-way).
    let mut early = rec.frames();
    assert!(early.next().is_some_and(|(_, f)| f.is_ok()));
    drop(early);
}

/// A real Photron recording (pyMRAW's `ball_12bit`, MIT, vendored under
/// `tests/data/photron` with its notice): a ball falling in 15 frames of
/// 384 × 384 at 12 bits packed, 30 000 fps. The header's size, depth,
/// rate and first frame are read, the ball is found in all 15 frames, and
/// its centre lies on a parabola in time within 0.1 px (measured 0.005 px
/// at 2.6 px/frame; at 30 000 fps the fall is a straight line to the
/// pixel).
#[test]
fn a_photron_12_bit_recording_is_read_and_its_ball_found_in_every_frame() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photron/ball_12bit.cihx");
    let rec = spinbench::input::Recording::open(
        std::slice::from_ref(&path),
        30000.0,
        &spinbench::input::Timing::default(),
    )
    .unwrap();
    assert_eq!(rec.plan.len(), 15);
    assert_eq!(
        (
            rec.plan.get(0).unwrap().number,
            rec.plan.get(14).unwrap().number
        ),
        (52, 66)
    );
    assert!((rec.plan.get(0).unwrap().time_s - 52.0 / 30000.0).abs() < 1e-12);
    assert!(
        rec.notes[0].contains("384x384 at 12 bits"),
        "{:?}",
        rec.notes
    );
    let mut m = spinbench::measure::Measurer::new(MeasureOptions::new(30000.0)).unwrap();
    let mut track = Vec::new();
    for (p, f) in rec.frames() {
        let f = f.unwrap();
        assert_eq!(f.bit_depth(), 16);
        m.push(&f).unwrap();
        // The ball: the largest circle found.
        let ball = m
            .latest()
            .into_iter()
            .max_by(|a, b| a.circle.radius.total_cmp(&b.circle.radius))
            .unwrap();
        track.push((p.time_s, ball.circle.center, ball.circle.radius));
    }
    // A parabola through the centres, each axis: y = a + b t + c t².
    let t0 = track[0].0;
    let fit = |axis: usize| -> f64 {
        let rows: Vec<(f64, f64)> = track
            .iter()
            .map(|(t, c, _)| ((t - t0) * 1e3, if axis == 0 { c.x } else { c.y }))
            .collect();
        let a = nalgebra::DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].0.powi(j as i32));
        let b = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
        let x = a.clone().svd(true, true).solve(&b, 1e-12).unwrap();
        ((&a * x - b).norm_squared() / rows.len() as f64).sqrt()
    };
    let (rx, ry) = (fit(0), fit(1));
    assert!(
        rx < 0.1 && ry < 0.1,
        "rms about a parabola: x {rx:.3} px, y {ry:.3} px"
    );
}

/// Photron `.mraw` at 8 and 16 bits (a `.cih` text header) reads back the
/// samples written, frame by frame, grey in all three channels; a `.mraw`
/// shorter than its header says, and a colour recording, are refused.
#[test]
fn photron_8_and_16_bit_files_read_back_what_was_written() {
    let d = tempfile::tempdir().unwrap();
    let (w, h, n) = (4u32, 3u32, 2u32);
    for bits in [8u32, 16] {
        let cih = d.path().join(format!("r{bits}.cih"));
        std::fs::write(
            &cih,
            format!(
                "#Camera Information Header\nRecord Rate(fps) : 1000\nTotal Frame : {n}\nStart Frame : -5\n\
                 Image Width : {w}\nImage Height : {h}\nColor Type : Mono\nColor Bit : {bits}\n"
            ),
        )
        .unwrap();
        let value = |k: u32, i: u32| (k * 100 + i * 7) as u16;
        let mut raw = Vec::new();
        for k in 0..n {
            for i in 0..w * h {
                match bits {
                    8 => raw.push(value(k, i) as u8),
                    _ => raw.extend((value(k, i) * 40).to_le_bytes()),
                }
            }
        }
        std::fs::write(cih.with_extension("mraw"), &raw).unwrap();
        let rec = spinbench::input::Recording::open(
            std::slice::from_ref(&cih),
            1000.0,
            &spinbench::input::Timing::default(),
        )
        .unwrap();
        // The first saved frame is 5 before the trigger: numbered from 0,
        // timed from the trigger.
        assert_eq!(rec.plan.get(1).unwrap().number, 1);
        assert!((rec.plan.get(0).unwrap().time_s + 0.005).abs() < 1e-12);
        for (k, (_, f)) in rec.frames().enumerate() {
            let f = f.unwrap();
            for i in 0..w * h {
                let want = if bits == 8 {
                    value(k as u32, i) as u8 as u16
                } else {
                    value(k as u32, i) * 40
                };
                let rgb = f.rgb(i % w, i / w).unwrap();
                assert_eq!(rgb, [want; 3], "{bits}-bit frame {k} pixel {i}");
            }
        }
        // Short files and colour are refused with the reason.
        std::fs::write(cih.with_extension("mraw"), &raw[..raw.len() - 1]).unwrap();
        let e = spinbench::input::Recording::open(
            std::slice::from_ref(&cih),
            1000.0,
            &Default::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("bytes, but the header"), "{e}");
    }
    let colour = d.path().join("c.cih");
    std::fs::write(&colour, "Record Rate(fps) : 1000\nTotal Frame : 1\nImage Width : 2\nImage Height : 2\nColor Type : Color\nColor Bit : 24\n").unwrap();
    let e = spinbench::input::Recording::open(&[colour], 1000.0, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("colour"), "{e}");
    // The camera's rate rules: another --fps is refused, naming the rate.
    let cih = d.path().join("r16.cih");
    std::fs::write(
        cih.with_extension("mraw"),
        vec![0u8; (w * h * 2 * n) as usize],
    )
    .unwrap();
    let e = spinbench::input::Recording::open(&[cih], 500.0, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("give --fps 1000"), "{e}");
}

/// Median |ω| of a measure CSV's `ok` rows, and how many there are.
fn ok_median(csv_text: &str) -> (f64, usize) {
    let (ok, _) = ok_rows(csv_text);
    let w: Vec<f64> = ok.iter().map(|r| r.2).collect();
    (spinbench::stats::median(&w).unwrap_or(f64::NAN), w.len())
}

/// A rendered sequence encoded with x264 at 240 fps (yuv420p, crf 14, as a
/// phone or camera would write it) measures within 1 % of its PNG frames
/// (measured 0.15 %), every window answered; the same stream stored to
/// play at 30 fps (a phone's slow motion) is read with its times scaled to
/// `--fps 240`, and says so.
#[test]
#[ignore = "needs the ffmpeg program (.ci/run installs Debian's ffmpeg): run with --ignored video_"]
fn video_an_x264_encoding_measures_as_its_frames() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("png");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/calibration_motor.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .args(["render", scene, "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success());
    let encode = |rate: &str, name: &str| {
        let file = d.path().join(name);
        let out = Command::new("ffmpeg")
            .args(["-v", "error", "-framerate", rate, "-i"])
            .arg(png.join("frame_%05d.png"))
            .args(["-c:v", "libx264", "-crf", "14", "-pix_fmt", "yuv420p"])
            .arg(&file)
            .output()
            .expect("the ffmpeg program (apt install ffmpeg)");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        file
    };
    let (code, frames, _) = measure(&[png.to_str().unwrap(), "--fps", "240"]);
    assert_eq!(code, 0);
    let (want, n) = ok_median(&frames);
    for (rate, name) in [("240", "a.mp4"), ("30", "slow.mp4")] {
        let file = encode(rate, name);
        let (code, rows, err) = measure(&[file.to_str().unwrap(), "--fps", "240"]);
        assert_eq!(code, 0, "{err}");
        let (got, m) = ok_median(&rows);
        assert_eq!(m, n, "{err}");
        assert!(
            (got / want - 1.0).abs() < 0.01,
            "video {got}, frames {want}"
        );
        assert_eq!(
            rate == "30",
            err.contains("slow motion, times scaled"),
            "{err}"
        );
    }
}

/// Without ffmpeg on PATH a video is refused in one line that names the
/// program and how to install it.
#[test]
fn a_video_without_ffmpeg_names_the_program_to_install() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("clip.mp4");
    std::fs::write(&file, b"not really a video").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .env("PATH", d.path())
        .args(["measure", file.to_str().unwrap(), "--fps", "240"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(
        err.contains("ffprobe program, not found on PATH") && err.contains("apt install ffmpeg"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// Frames out of time order, as SpinDOE's cropped frames are: numbered in
/// the text order of the true frames' names (`_0, _1, _10, …, _19, _2,
/// _20, …`). Every window across a jump fails to link; stderr names the
/// places (a step, or a frame out of its place) and does not send the
/// user to the lens. In time order: no such note.
#[test]
fn frames_out_of_time_order_are_named_as_jumps() {
    let s = scene(&SCENE.replace("frames = 16", "frames = 30"));
    let r = Renderer::new(&s);
    let mut text: Vec<String> = (0..30).map(|i| format!("_{i}")).collect();
    text.sort();
    let (sorted, scrambled) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for (k, name) in text.iter().enumerate() {
        let f = r.frame(name[1..].parse().unwrap());
        f.save_png(&scrambled.path().join(format!("img{k:04}.png")))
            .unwrap();
        f.save_png(&sorted.path().join(format!("img{:04}.png", f.index)))
            .unwrap();
    }
    let run = |d: &Path| {
        let (code, _, err) = measure(&[d.to_str().unwrap(), "--fps", "1000", "--markers", "dark"]);
        assert_eq!(code, 0, "{err}");
        err
    };
    let err = run(scrambled.path());
    // Text order: 0 1 10..19 2 20..29 3..9, so frame 12 (_2) is out of its
    // place and 22|23 (_29 to _3) a step; 1|2 has no answer before it.
    let line = (err.lines())
        .find(|l| l.starts_with("frames: sphere 0's marks jump"))
        .unwrap_or_else(|| panic!("no jump named: {err}"));
    assert!(
        line.contains("frame 12") && line.contains("22|23"),
        "{line}"
    );
    assert!(!err.contains("check the lens"), "{err}");
    let err = run(sorted.path());
    assert!(!err.contains("jump"), "{err}");
}

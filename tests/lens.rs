//! Through a real lens (issue "Through a real lens"): pinhole close-ups
//! rendered at 10-30 ball radii, off the optical axis, measured with the
//! default options and no focal length: the measurement estimates the lens
//! from the frames and must read ω as if it had been told.

use spinbench::measure::lens::{FocalEstimate, LensVerdict};
use spinbench::measure::{MeasureOptions, Measurer};
use spinbench::sweep::compare::median;
use spinbench::{Renderer, StickerKind};

use crate::helpers::scene;

/// A ball of 40 mm seen from `radii` radii through a lens of `focal_px`
/// (pitch 10 µm), its centre `offset_px` right of and above the image
/// centre, `frames` frames at `deg` per frame, marks `mark` (an RGB albedo).
fn closeup(
    radii: f64,
    focal_px: f64,
    offset_px: f64,
    deg: f64,
    frames: u32,
    mark: [f64; 3],
) -> String {
    let distance = radii * 20.0;
    let x = offset_px / focal_px * distance;
    format!(
        r#"seed = 31
[camera]
kind = "perspective"
width = 800
height = 600
focal_length_mm = {f}
pixel_pitch_mm = 0.01
position_mm = [0, 0, {distance}]
look_at_mm = [0, 0, 0]
fps = 500
exposure_s = 0.0001
frames = {frames}
[light]
ambient = 0.3
[[light.directional]]
direction = [-0.3, 0.4, 1.0]
intensity = 0.7
[background]
color = 0.05
[[spheres]]
diameter_mm = 40
position_mm = [{x}, {y}, 0]
orientation = {{ axis = [1, 2, 0.5], angle_deg = 40 }}
spin = {{ polar_deg = 40, azimuth_deg = 30, deg_per_frame = {deg} }}
[spheres.material]
albedo = 0.85
[[spheres.stickers]]
count = 20
layout = "spread"
angular_radius_deg = 6
color = [{r}, {g}, {b}]
[sensor]
supersampling = 2
time_samples = 1
read_noise_dn = 1.0
"#,
        f = focal_px * 0.01,
        y = 0.6 * x,
        r = mark[0],
        g = mark[1],
        b = mark[2],
    )
}

/// Median |ω| error (fraction), median axis error (degrees), the share of
/// windows answered, and the focal estimate.
fn measure(text: &str) -> (f64, f64, f64, Option<FocalEstimate>) {
    let sc = scene(text);
    let r = Renderer::new(&sc);
    let mut opts = MeasureOptions::new(sc.camera.fps);
    opts.stickers.kinds = vec![StickerKind::Auto];
    opts.estimate_focal = true;
    let mut m = Measurer::new(opts).unwrap();
    let mut windows = Vec::new();
    for k in 0..sc.camera.frames {
        windows.extend(m.push(&r.frame(k)).unwrap());
    }
    windows.extend(m.finish());
    let (mut speed, mut axis, mut ok) = (Vec::new(), Vec::new(), 0usize);
    for w in &windows {
        let Ok(e) = &w.outcome else { continue };
        ok += 1;
        let truth = sc.omega_camera(0, w.time_s);
        speed.push((e.omega.length() / truth.length() - 1.0).abs());
        axis.push(spinbench::geom::angle_between(e.omega, truth).to_degrees());
    }
    let focal = m.focal_estimate().copied();
    (
        median(&speed).unwrap_or(f64::NAN),
        median(&axis).unwrap_or(f64::NAN),
        ok as f64 / windows.len().max(1) as f64,
        focal,
    )
}

#[test]
fn closeups_through_an_unknown_lens_measure_as_if_it_were_known() {
    // (radii, image radius px, offset px, marks): dark dots and coloured
    // stickers, near and far, off the axis.
    let cases = [
        (10.0, 60.0, 180.0, [0.04, 0.04, 0.04]),
        (14.0, 70.0, 200.0, [0.04, 0.04, 0.04]),
        (20.0, 60.0, 150.0, [0.08, 0.62, 0.12]),
        (30.0, 50.0, 120.0, [0.75, 0.1, 0.1]),
    ];
    for (radii, r_px, offset, mark) in cases {
        // f from the image radius at this distance (r = f R / sqrt(D² − R²)).
        let focal = r_px * (radii * radii - 1.0f64).sqrt();
        let text = closeup(radii, focal, offset, 8.0, 60, mark);
        let (speed, axis, ok, est) = measure(&text);
        eprintln!(
            "{radii} radii, f {focal:.0}: |w| {speed:.4}, axis {axis:.3} deg, ok {ok:.2}, lens {est:?}"
        );
        assert!(ok >= 0.95, "{radii} radii: {ok} of windows answered");
        assert!(speed <= 0.005, "{radii} radii: median |w| error {speed}");
        // (Measured 0.24-0.46°; at 10 radii 0.61° when the rigidity alone
        // set the focal length, 3 % short.)
        assert!(axis <= 0.5, "{radii} radii: median axis error {axis} deg");
        let est = est.expect("a lens estimate");
        assert_eq!(est.verdict, LensVerdict::Pinned, "{radii} radii");
        let f = est.focal_px;
        // Within 5 % to 20 radii (measured 0.2-0.8 %); at 30 radii the
        // rigidity and the outline both read long (1537 and 1627 px for
        // 1499) and their combination 6.3 %, within its interval (±25 %).
        let f_tol = if radii <= 20.0 { 0.05 } else { 0.10 };
        assert!(
            (f / focal - 1.0).abs() <= f_tol,
            "{radii} radii: focal {f} for {focal}"
        );
        assert!(
            est.interval_px.0 <= focal && focal <= est.interval_px.1,
            "{radii} radii: {est:?} for {focal}"
        );
        // The outline alone: within 1 % up to 20 radii (measured 0.2-0.4 %),
        // its interval holding the truth at every distance (at 30 radii the
        // stretch is 0.16 px and it reads 1627 px for 1499).
        let o = est.outline;
        assert_eq!(o.verdict, LensVerdict::Pinned, "{radii} radii: {o:?}");
        if radii <= 20.0 {
            assert!(
                (o.focal_px / focal - 1.0).abs() <= 0.01,
                "{radii} radii: {o:?}"
            );
        }
        assert!(
            o.interval_px.0 <= focal && focal <= o.interval_px.1,
            "{radii} radii: outline {o:?} for {focal}"
        );
    }
}

/// The `recurrence:` line of sphere 0 in `measure`'s stderr and its two
/// two numbers, "... windows +0.00 % in the median (99 %: ±1.41 %), +1.94
/// % at worst: agree" (the interval's number is not parsed: it follows a
/// `±`).
fn recurrence(err: &str) -> (String, Vec<f64>) {
    let line = err
        .lines()
        .find(|l| l.starts_with("recurrence: sphere 0"))
        .unwrap_or_else(|| panic!("no recurrence line: {err}"));
    let nums: Vec<f64> = (line.split("windows ").nth(1).unwrap_or(""))
        .split(['%', ','])
        .filter_map(|t| t.trim().parse().ok())
        .collect();
    assert!(nums.len() >= 2, "{line}");
    (line.to_string(), nums)
}

/// SpinDOE's 155 real frames (a table-tennis ball, 20 dark dots, 300 fps,
/// the ball 270 px off the image centre), from the public repository
/// Pseudoboertjie/spindoe, folder `data/Img/Uncropped`. Not in this
/// repository: `SPINBENCH_SPINDOE` names the folder. The reference is the
/// ball's own recurrence (no lens, radius or marks enter it).
#[test]
#[ignore = "needs SpinDOE's real frames: SPINBENCH_SPINDOE=/path/to/data/Img/Uncropped cargo test -- --ignored real_"]
fn real_spindoe_recording_agrees_with_its_turns_with_default_flags() {
    let dir = std::env::var_os("SPINBENCH_SPINDOE").expect("SPINBENCH_SPINDOE is not set");
    let out = std::env::temp_dir().join("spinbench_spindoe.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .arg("measure")
        .arg(&dir)
        .args(["--fps", "300", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let (line, nums) = recurrence(&err);
    assert!(nums[0].abs() <= 1.0 && nums[1].abs() <= 2.0, "{line}");
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("0,"))
        .collect();
    let ok = rows.iter().filter(|l| l.contains(",ok,")).count();
    assert!(
        ok as f64 >= 0.95 * rows.len() as f64,
        "{ok} of {}",
        rows.len()
    );
    assert!(err.contains("lens: focal length"), "{err}");
}

/// The same frames in the layout mode with SpinDOE's dot layout
/// (`cad/ref_pattern.csv` of the same repository, headerless x,y,z rows:
/// `SPINBENCH_SPINDOE_PATTERN` names it): every frame oriented and none
/// flipped (no step between frames over twice the median: the spin is
/// 8-11°/frame), and the windows agree with the turns.
#[test]
#[ignore = "needs SpinDOE's real frames and dot layout: SPINBENCH_SPINDOE=.../data/Img/Uncropped SPINBENCH_SPINDOE_PATTERN=.../cad/ref_pattern.csv cargo test -- --ignored real_"]
fn real_spindoe_recording_in_the_layout_mode_has_no_flips() {
    let dir = std::env::var_os("SPINBENCH_SPINDOE").expect("SPINBENCH_SPINDOE is not set");
    let pattern = std::env::var_os("SPINBENCH_SPINDOE_PATTERN")
        .expect("SPINBENCH_SPINDOE_PATTERN is not set");
    let tmp = std::env::temp_dir();
    let layout = tmp.join("spinbench_spindoe_layout.csv");
    let mut text = String::from("marker,x,y,z\n");
    for (i, l) in std::fs::read_to_string(pattern)
        .unwrap()
        .lines()
        .enumerate()
    {
        if !l.trim().is_empty() {
            text += &format!("{i},{}\n", l.trim());
        }
    }
    std::fs::write(&layout, text).unwrap();
    let (out, orient) = (
        tmp.join("spinbench_spindoe_layout_w.csv"),
        tmp.join("spinbench_spindoe_or.csv"),
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .arg("measure")
        .arg(&dir)
        .args(["--fps", "300", "--layout"])
        .arg(&layout)
        .arg("--orientations")
        .arg(&orient)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let rows: Vec<Vec<String>> = std::fs::read_to_string(&orient)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .filter(|r: &Vec<String>| r[1] == "0")
        .collect();
    let oriented: Vec<[f64; 4]> = (rows.iter())
        .filter(|r| r[11] == "ok")
        .map(|r| [3, 4, 5, 6].map(|k| r[k].parse::<f64>().unwrap()))
        .collect();
    assert!(
        oriented.len() as f64 >= 0.95 * rows.len() as f64,
        "{} of {}",
        oriented.len(),
        rows.len()
    );
    let steps: Vec<f64> = oriented
        .windows(2)
        .map(|w| {
            let d: f64 = (0..4).map(|k| w[0][k] * w[1][k]).sum();
            2.0 * d.abs().min(1.0).acos().to_degrees()
        })
        .collect();
    let median = spinbench::stats::median(&steps).unwrap();
    let worst = steps.iter().copied().fold(0.0, f64::max);
    assert!(
        worst <= 2.0 * median,
        "a step of {worst} deg (median {median})"
    );
    let (line, nums) = recurrence(&err);
    // (Measured -0.20 % / -1.76 %.)
    assert!(nums[0].abs() <= 1.0 && nums[1].abs() <= 2.0, "{line}");
}

/// SpinDOE's frames cut around the ball as its own `data/Img/Cropped`
/// crops are (166 × 166 px, the ball's left and right limb 3-5 px outside
/// the crop, its lower limb 13 px: only the top and the corners show),
/// measured with `--ball-fills-crop` against the full frames with the
/// same orthographic lift (`--telecentric`). (SpinDOE's own crops are
/// these, but named in the order of the full frames' names sorted as
/// text, `_0, _1, _10, _100`: out of time order.) Measured: 151 of 151
/// windows, |ω| +0.57 % in the median and 2.0 % at worst against the full
/// frames', the same turns (53.1 -> 48.6 rad/s); through the lens the turns
/// pin (1144 px), with the crops' origins and `--principal-px` at the
/// sensor's centre, −0.26 % and 1.36 %.
#[test]
#[ignore = "needs SpinDOE's real frames: SPINBENCH_SPINDOE=/path/to/data/Img/Uncropped cargo test -- --ignored real_"]
fn real_spindoe_crops_cut_inside_the_ball_measure_as_its_full_frames() {
    use spinbench::frame::Frame;
    use spinbench::measure::image::Image;
    use spinbench::measure::sphere::{SphereOptions, detect};
    let dir = std::env::var_os("SPINBENCH_SPINDOE").expect("SPINBENCH_SPINDOE is not set");
    let mut files: Vec<(u32, std::path::PathBuf)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?.to_string();
            Some((stem.rsplit('_').next()?.parse().ok()?, p))
        })
        .collect();
    files.sort();
    assert_eq!(files.len(), 155, "SpinDOE's 155 frames");
    let crops = tempfile::tempdir().unwrap();
    let sphere = SphereOptions {
        radius_px: Some((60.0, 120.0)),
        ..SphereOptions::default()
    };
    let mut stamps = String::from("file,time_s,x0_px,y0_px\n");
    for (n, path) in &files {
        let f = Frame::load(path, *n, 0.0).unwrap();
        let ball = detect(&Image::new(&f), &sphere).unwrap()[0];
        let (x0, y0) = (ball.center.x.round() - 82.0, ball.center.y.round() - 92.0);
        let c = crate::helpers::crop(&f, x0 as u32, y0 as u32, 166, 166);
        let name = format!("crop_{n:04}.png");
        c.save_png(&crops.path().join(&name)).unwrap();
        stamps += &format!("{name},{},{x0},{y0}\n", *n as f64 / 300.0);
    }
    let times = crops.path().join("times.csv");
    std::fs::write(&times, stamps).unwrap();
    // Each ok window's |w| by its middle frame, and the turns' first and
    // last |w|.
    let run = |frames: &std::path::Path, args: &[&str]| {
        let out = crops.path().join("rows.csv");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
            .arg("measure")
            .arg(frames)
            .args(["--fps", "300", "--out"])
            .arg(&out)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(0), "{err}");
        let turns = (err.lines())
            .find(|l| l.starts_with("recurrence: sphere 0"))
            .and_then(|l| l.split("|omega| ").nth(1))
            .map(|t| {
                t.split([' ', '-', '>'])
                    .filter_map(|x| x.parse::<f64>().ok())
                    .take(2)
                    .collect::<Vec<f64>>()
            })
            .unwrap_or_else(|| panic!("no turns: {err}"));
        let omega: std::collections::HashMap<String, f64> = std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<&str>>())
            .filter(|r| r[0] == "0" && r[21] == "ok")
            .map(|r| (r[3].to_string(), r[11].parse().unwrap()))
            .collect();
        (omega, turns)
    };
    // The crops (`cut`, read with `extra`) against the full frames read
    // with `lens`: (median, worst) of the windows' |w| ratio less 1.
    let against = |lens: &[&str], extra: &[&str]| {
        let (full, full_turns) = run(std::path::Path::new(&dir), lens);
        let args: Vec<&str> = ["--ball-fills-crop"].iter().chain(extra).copied().collect();
        let (cut, cut_turns) = run(crops.path(), &args);
        assert!(
            full.len() >= 150 && cut.len() >= 150,
            "{} and {} windows ok",
            full.len(),
            cut.len()
        );
        for (a, b) in full_turns.iter().zip(&cut_turns) {
            assert!(
                (a / b - 1.0).abs() < 0.01,
                "turns {full_turns:?} and {cut_turns:?}"
            );
        }
        eprintln!("turns: full frames {full_turns:?}, crops {cut_turns:?}");
        let mut d: Vec<f64> = (cut.iter())
            .filter_map(|(k, w)| Some(w / full.get(k)? - 1.0))
            .collect();
        assert!(d.len() >= 150, "{} windows in both", d.len());
        let m = median(&d).unwrap();
        d.sort_by(f64::total_cmp);
        (m, d[0].abs().max(d[d.len() - 1].abs()))
    };
    // The orthographic lift. (Measured +0.65 % and 2.6 %: the crop's limb
    // reads the radius shorter than the whole limb does.)
    let (m, worst) = against(&["--telecentric"], &[]);
    eprintln!("orthographic: crops against full frames: median {m}, worst {worst}");
    assert!(m.abs() < 0.01 && worst < 0.03, "median {m}, worst {worst}");
    // Through the lens the turns pinned (1144 px; 1160 px since a partly
    // seen limb's held centre takes its outermost arc), the crops' origins
    // and the sensor's centre given. (Measured -0.26 % and 1.51 %.)
    let t = times.to_str().unwrap();
    let (m, worst) = against(
        &["--focal-px", "1144"],
        &[
            "--focal-px",
            "1144",
            "--timestamps",
            t,
            "--principal-px",
            "639.5,511.5",
        ],
    );
    eprintln!("through the lens: crops against full frames: median {m}, worst {worst}");
    assert!(
        m.abs() < 0.01 && worst < 0.03,
        "through the lens: median {m}, worst {worst}"
    );
}

/// Crops that the ball fills (a ball detector's, as SpinDOE's 60 px test
/// crops): a 44 mm ball at 1.5 px/mm in frames of 64 × 64 px, its limb at
/// or past every edge, dark dots of a known layout, 120°/frame. The circle
/// search finds nothing there; `ball_fills_frame` takes the inscribed
/// circle (refined where the limb shows) and the layout mode measures
/// (measured: 10 of 10 windows, median |ω| error 0.09 %).
#[test]
fn crops_the_ball_fills_measure_with_the_layout() {
    use spinbench::sweep::run::layout_of;
    let s = scene(
        "seed = 5\n[camera]\nkind = \"orthographic\"\nwidth = 64\nheight = 64\nmm_per_px = 0.6667\nfps = 400\nframes = 14\n\
         [light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n\
         [background]\ncolor = 0.05\n[[spheres]]\ndiameter_mm = 44\nposition_mm = [0.3, -0.2, 0]\norientation = { random = true }\n\
         spin = { polar_deg = 40, azimuth_deg = 20, deg_per_frame = 120 }\n[spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n\
         [[spheres.stickers]]\ncount = 20\nlayout = \"spread\"\ndiameter_mm = 5\ncolor = 0.04\n[sensor]\nread_noise_dn = 2\n",
    );
    let layout = layout_of(&s.spheres[0]).unwrap();
    let measure = |fills: bool| {
        let mut o = MeasureOptions::new(400.0);
        o.stickers.kinds = vec![StickerKind::Dark];
        o.layout = Some(layout.clone().shared());
        o.max_speed_rad_s = Some(1.3 * 120f64.to_radians() * 400.0);
        o.ball_fills_frame = fills;
        o.crops = fills;
        let r = Renderer::new(&s);
        let mut m = Measurer::new(o).unwrap();
        let mut w = Vec::new();
        for k in 0..s.camera.frames {
            w.extend(m.push(&r.frame(k)).unwrap());
        }
        w.extend(m.finish());
        w
    };
    // Without it: no circle is found.
    assert!(measure(false).iter().all(|w| w.outcome.is_err()));
    let windows = measure(true);
    let truth = s.omega_camera(0, 0.0);
    let errors: Vec<f64> = windows
        .iter()
        .filter_map(|w| w.outcome.as_ref().ok())
        .map(|e| (e.omega.length() / truth.length() - 1.0).abs())
        .collect();
    assert!(
        errors.len() * 10 >= windows.len() * 8,
        "{} of {} windows",
        errors.len(),
        windows.len()
    );
    let m = median(&errors).unwrap();
    assert!(m < 0.01, "median |w| error {m}");
}

/// Crops cut inside the ball (as SpinDOE's full-frame crops are: the ball
/// a few pixels larger than the crop and off its centre): a ball of r 80
/// px in crops of 152 × 152 px, its centre 8 px below the crop's and
/// wandering by ±2 px from frame to frame, so the limb shows only at the
/// top and the corners, and the rays there run off the crop.
/// `ball_fills_frame` fits the limb the crop shows (its edges continued
/// outward, no limb read at them). Measured: 12 of 12 windows, radius
/// −0.007 px and |ω| +0.06 % in the median, as the full frames (−0.008 px,
/// +0.04 %); before, the limb rays that ran off the crop were lost, the
/// inscribed circle (8 px off) stood and no window answered.
#[test]
fn crops_cut_inside_the_ball_measure_as_the_full_frames() {
    use crate::helpers::crop;
    let s = scene(&format!(
        "seed = 3\n{}[light]\nambient = 0.25\n[[light.directional]]\ndirection = [0.3, 0.5, 1]\nintensity = 0.75\n\
         [background]\ncolor = 0.05\n[[spheres]]\ndiameter_mm = 40\nposition_mm = [0, 0, 0]\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = 50, azimuth_deg = 30, deg_per_frame = 6 }}\n[spheres.material]\nalbedo = 0.9\n\
         [[spheres.stickers]]\ncount = 20\nlayout = \"spread\"\ndiameter_mm = 5\ncolor = 0.05\n[sensor]\nread_noise_dn = 2\n",
        crate::helpers::ortho(220, 220, 0.25, 300.0, 16)
    ));
    let truth = s.omega_camera(0, 0.0).length();
    // (answered windows, of all; median |w| error; median radius error, px)
    let measure = |cut: bool| {
        let mut o = MeasureOptions::new(300.0);
        o.stickers.kinds = vec![StickerKind::Dark];
        o.ball_fills_frame = cut;
        o.crops = cut;
        let r = Renderer::new(&s);
        let mut m = Measurer::new(o).unwrap();
        let mut w = Vec::new();
        for k in 0..s.camera.frames {
            let f = r.frame(k);
            let f = if cut {
                crop(&f, 32 + (k * 2) % 5, 24 + (k * 3) % 5, 152, 152)
            } else {
                f
            };
            w.extend(m.push(&f).unwrap());
        }
        w.extend(m.finish());
        let (mut dw, mut dr) = (Vec::new(), Vec::new());
        for w in &w {
            if let (Ok(e), Some(r)) = (&w.outcome, w.radius) {
                dw.push(e.omega.length() / truth - 1.0);
                // (The ball's image radius: 20 mm at 0.25 mm/px.)
                dr.push(r - 80.0);
            }
        }
        let m = |v: &[f64]| median(v).unwrap_or(f64::NAN);
        ((dw.len(), w.len()), m(&dw), m(&dr))
    };
    for cut in [false, true] {
        let (answered, dw, dr) = measure(cut);
        let what = if cut { "crops" } else { "full frames" };
        assert!(
            answered.0 + 1 >= answered.1,
            "{what}: {answered:?} windows answered"
        );
        assert!(dw.abs() < 0.003, "{what}: median |w| error {dw}");
        assert!(dr.abs() < 0.1, "{what}: median radius error {dr} px");
    }
}

/// Crops cut inside the ball through a lens: a ball of 40 mm at 14 radii,
/// 250 px right of and 150 px above the axis of a 1100 px lens, cut to
/// 150 × 150 px crops (its limb showing at the top and the corners) with
/// their origins in the timestamps file, measured with `--focal-px` and
/// `--ball-fills-crop`. With `--principal-px` (where the axis meets the
/// full frame) the crops read |ω| and the axis as the full frames do;
/// without it the ball is taken to lie on the axis, and the axis turns by
/// about the ball's angle off it (15°; |ω| moves too, its outline's
/// stretch read as the lens's). Measured: 16 of 16 windows, |ω| −0.18 %,
/// axis 0.47° with it (the full frames −0.15 %, 0.31°); without it |ω|
/// −4.5 %, axis 13.2°.
#[test]
fn crops_through_a_lens_need_the_principal_point_for_their_axis() {
    let s = scene(&closeup(14.0, 1100.0, 250.0, 8.0, 20, [0.05, 0.05, 0.05]));
    let r = Renderer::new(&s);
    let d = tempfile::tempdir().unwrap();
    let (full, crops) = (d.path().join("full"), d.path().join("crops"));
    std::fs::create_dir_all(&full).unwrap();
    std::fs::create_dir_all(&crops).unwrap();
    let mut stamps = String::from("file,time_s,x0_px,y0_px\n");
    for k in 0..s.camera.frames {
        let f = r.frame(k);
        f.save_png(&full.join(format!("f{k:03}.png"))).unwrap();
        let (t, _) = spinbench::truth::frame_truth(&s, &r.camera, k);
        let c = t[0].outline.unwrap().center;
        let (x0, y0) = (c.x.round() - 73.0, c.y.round() - 81.0);
        let name = format!("c{k:03}.png");
        crate::helpers::crop(&f, x0 as u32, y0 as u32, 150, 150)
            .save_png(&crops.join(&name))
            .unwrap();
        stamps += &format!("{name},{},{x0},{y0}\n", k as f64 / 500.0);
    }
    let times = d.path().join("times.csv");
    std::fs::write(&times, stamps).unwrap();
    let truth = s.omega_camera(0, 0.0);
    // Median |w| error and axis error (deg) of the ok windows, and their count.
    let run = |frames: &std::path::Path, extra: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
            .arg("measure")
            .arg(frames)
            .args(["--fps", "500", "--markers", "dark", "--focal-px", "1100"])
            .args(extra)
            .output()
            .unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_eq!(o.status.code(), Some(0), "{err}");
        let (mut dw, mut da) = (Vec::new(), Vec::new());
        for r in out
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<&str>>())
        {
            if r[21] == "ok" {
                let w = glam::DVec3::new(
                    r[8].parse().unwrap(),
                    r[9].parse().unwrap(),
                    r[10].parse().unwrap(),
                );
                dw.push(w.length() / truth.length() - 1.0);
                da.push(w.angle_between(truth).to_degrees());
            }
        }
        (
            median(&dw).unwrap_or(f64::NAN),
            median(&da).unwrap_or(f64::NAN),
            dw.len(),
            err.contains("no --principal-px"),
        )
    };
    let t = times.to_str().unwrap();
    let whole = run(&full, &[]);
    let told = run(
        &crops,
        &[
            "--ball-fills-crop",
            "--timestamps",
            t,
            "--principal-px",
            "399.5,299.5",
        ],
    );
    let guessed = run(&crops, &["--ball-fills-crop", "--timestamps", t]);
    for (what, (dw, da, n, warned)) in [("full frames", whole), ("crops", told)] {
        assert!(n >= 15 && !warned, "{what}: {n} of 16 windows ok");
        assert!(
            dw.abs() < 0.005 && da < 1.0,
            "{what}: |w| {dw}, axis {da} deg"
        );
    }
    let (dw, da, _, warned) = guessed;
    assert!(
        da > 5.0,
        "without the principal point: axis {da} deg, |w| {dw}"
    );
    assert!(warned, "no note that the ball was taken to lie on the axis");
}

//! The command line on real files: rendered folders, bad input, exit codes.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spinbench"))
}

const SCENE: &str = r#"
name = "cli"
seed = 3
[camera]
kind = "orthographic"
width = 220
height = 180
mm_per_px = 0.25
fps = 400
frames = 8
[[spheres]]
diameter_mm = 34
position_mm = [-1.5, 1.0, 0]
spin = { polar_deg = 40, azimuth_deg = 60, deg_per_frame = 6 }
[spheres.material]
albedo = 0.9
[[spheres.stickers]]
count = 20
diameter_mm = 4
color = [0.85, 0.08, 0.08]
[sensor]
supersampling = 2
read_noise_dn = 2
"#;

fn render(dir: &Path) {
    let scene = dir.join("scene_in.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = bin()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("frames"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn col(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn measure_on_a_rendered_folder_agrees_with_truth_csv() {
    let d = tempfile::tempdir().unwrap();
    render(d.path());
    let frames = d.path().join("frames");
    // The folder also holds truth.csv, stickers.csv and scene.toml: skipped as non-images.
    let csv = d.path().join("omega.csv");
    let out = bin()
        .args(["measure"])
        .arg(&frames)
        .args(["--fps", "400", "--sticker-color", "red", "--out"])
        .arg(&csv)
        .arg("--overlay")
        .arg(d.path().join("overlay"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // One annotated frame per input frame, the input's size, with the circle drawn in yellow.
    for i in 0..8 {
        let o = image::open(d.path().join(format!("overlay/frame_{i:05}_overlay.png")))
            .unwrap()
            .to_rgb8();
        assert_eq!(o.dimensions(), (220, 180));
        assert!(
            o.pixels().any(|p| p[0] > 240 && p[1] > 200 && p[2] < 40),
            "no circle drawn in frame {i}"
        );
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(
        header,
        "sphere,frame_start,frame_end,frame_mid,time_mid_s,center_x_px,center_y_px,radius_px,omega_x,omega_y,omega_z,omega_rad_s,omega_rpm,stickers,residual,omega_se_rad_s,axis_se_deg,focal_px,focal_lo_px,focal_hi_px,lens,status,detail,velocity_x_px_s,velocity_y_px_s"
    );
    let truth = std::fs::read_to_string(frames.join("truth.csv")).unwrap();
    let mut tl = truth.lines();
    let th = tl.next().unwrap();
    let t0: Vec<&str> = tl.next().unwrap().split(',').collect();
    let true_w: f64 = t0[col(th, "omega_rad_s")].parse().unwrap();
    let true_cx: f64 = t0[col(th, "center_x_px")].parse().unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "8 frames, window 5: 4 windows");
    for r in &rows {
        assert_eq!(r[col(header, "status")], "ok", "{r:?}");
        let w: f64 = r[col(header, "omega_rad_s")].parse().unwrap();
        let cx: f64 = r[col(header, "center_x_px")].parse().unwrap();
        let rpm: f64 = r[col(header, "omega_rpm")].parse().unwrap();
        assert!(
            (rpm / (w * 60.0 / std::f64::consts::TAU) - 1.0).abs() < 1e-6,
            "rpm {rpm} for {w} rad/s"
        );
        assert!((w / true_w - 1.0).abs() < 0.02, "omega {w} vs {true_w}");
        assert!((cx - true_cx).abs() < 0.1, "centre {cx} vs {true_cx}");
    }
}

#[test]
fn bad_input_gets_one_line_and_a_distinct_exit_code() {
    let d = tempfile::tempdir().unwrap();
    render(d.path());
    let frames = d.path().join("frames");
    let f = frames.to_str().unwrap();
    // fps of 0: usage error.
    let (code, err) = run(&["measure", f, "--fps", "0", "--sticker-color", "red"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--fps") && !err.contains("panicked"));
    // Empty folder and a missing path: input error.
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (code, err) = run(&[
        "measure",
        empty.to_str().unwrap(),
        "--fps",
        "400",
        "--sticker-color",
        "red",
    ]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("no image files"));
    // A truncated frame: input error naming the file, rows before it kept.
    let broken = d.path().join("broken");
    std::fs::create_dir(&broken).unwrap();
    for i in 0..7 {
        let name = format!("frame_{i:05}.png");
        std::fs::copy(frames.join(&name), broken.join(&name)).unwrap();
    }
    let last = std::fs::read(frames.join("frame_00007.png")).unwrap();
    std::fs::write(broken.join("frame_00007.png"), &last[..last.len() / 3]).unwrap();
    let csv = d.path().join("partial.csv");
    let o = bin()
        .args([
            "measure",
            broken.to_str().unwrap(),
            "--fps",
            "400",
            "--sticker-color",
            "red",
            "--out",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(4));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("frame_00007.png") && !err.contains("panicked"),
        "{err}"
    );
    let kept = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        kept.lines().count(),
        1 + 3,
        "header and the 3 windows finished before the bad frame"
    );
    // Mixed frame sizes: input error.
    let mixed = d.path().join("mixed");
    std::fs::create_dir(&mixed).unwrap();
    std::fs::copy(frames.join("frame_00000.png"), mixed.join("a_1.png")).unwrap();
    image::RgbImage::new(50, 40)
        .save(mixed.join("a_2.png"))
        .unwrap();
    let (code, err) = run(&[
        "measure",
        mixed.to_str().unwrap(),
        "--fps",
        "400",
        "--sticker-color",
        "red",
    ]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("differs"), "{err}");
    // A bad scene: its own code, naming the file and key.
    let bad = d.path().join("bad.toml");
    std::fs::write(&bad, SCENE.replace("diameter_mm = 34", "diameter_mm = -3")).unwrap();
    let (code, err) = run(&[
        "render",
        bad.to_str().unwrap(),
        "--out",
        d.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("spheres[0].diameter_mm must be > 0, got -3"),
        "{err}"
    );
    // Arbitrary bytes as a scene file.
    std::fs::write(&bad, [0xff, 0x00, 0x13, 0x37]).unwrap();
    let (code, err) = run(&["verify", bad.to_str().unwrap()]);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("bad.toml"));
}

#[test]
fn verify_passes_the_embedded_calibration_scene() {
    let o = bin().arg("verify").output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(out.contains("PASS"));
}

/// Runs the binary; (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = bin().args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// One line on stderr, no Rust panic text.
/// Renders the shipped scene `scenes/NAME.toml` into `dir` with the CLI.
fn render_shipped(name: &str, dir: &Path) {
    let scene = format!("{}/scenes/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let (code, err) = run(&["render", &scene, "--out", dir.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
}

fn one_clean_line(err: &str) {
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{err}"
    );
}

#[test]
fn unwritable_outputs_conflicting_flags_and_mixed_depths_are_clean_errors() {
    let d = tempfile::tempdir().unwrap();
    render(d.path());
    let frames = d.path().join("frames");
    let f = frames.to_str().unwrap();
    // A regular file where a folder is needed makes every output unwritable
    // (permissions would not stop root, who runs CI).
    let file = d.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    let under = file.join("sub");
    let u = under.to_str().unwrap();
    let csv = under.join("omega.csv");
    let measure = ["measure", f, "--fps", "400", "--sticker-color", "red"];
    for extra in [vec!["--out", csv.to_str().unwrap()], vec!["--overlay", u]] {
        let args: Vec<&str> = measure.iter().copied().chain(extra).collect();
        let (code, err) = run(&args);
        assert_eq!(code, Some(5), "{args:?}: {err}");
        one_clean_line(&err);
        assert!(err.contains("a_file"), "{err}");
    }
    let scene = d.path().join("scene_in.toml");
    let (code, err) = run(&["render", scene.to_str().unwrap(), "--out", u]);
    assert_eq!(code, Some(5), "{err}");
    one_clean_line(&err);
    let (code, err) = run(&["sweep", "--quick", "--out", u]);
    assert_eq!(code, Some(5), "{err}");
    one_clean_line(&err);
    // Flags out of range or in conflict: usage errors.
    for args in [
        vec!["measure", f, "--fps", "-5", "--sticker-color", "red"],
        vec!["measure", f, "--fps", "nan", "--sticker-color", "red"],
        vec![
            "measure",
            f,
            "--fps",
            "400",
            "--sticker-color",
            "red",
            "--radius-px",
            "50:10",
        ],
        vec![
            "measure",
            f,
            "--fps",
            "400",
            "--sticker-color",
            "red",
            "--window",
            "1",
        ],
        vec!["measure", f, "--fps", "400", "--sticker-color", "300,0,0"],
        vec!["sweep", "scenes/sweeps/quick.toml", "--quick"],
        vec!["sweep", "--quick", "--shard", "3/2"],
    ] {
        let (code, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // A missing file, and a folder mixing 8- and 16-bit frames: input errors
    // naming the file.
    let (code, err) = run(&[
        "measure",
        "no/such/frames",
        "--fps",
        "400",
        "--sticker-color",
        "red",
    ]);
    assert_eq!(code, Some(4), "{err}");
    one_clean_line(&err);
    assert!(err.contains("no/such/frames"), "{err}");
    let mixed = d.path().join("mixed_depths");
    std::fs::create_dir(&mixed).unwrap();
    std::fs::copy(frames.join("frame_00000.png"), mixed.join("f_1.png")).unwrap();
    let img = image::open(frames.join("frame_00001.png"))
        .unwrap()
        .to_rgb16();
    img.save(mixed.join("f_2.png")).unwrap();
    let (code, err) = run(&[
        "measure",
        mixed.to_str().unwrap(),
        "--fps",
        "400",
        "--sticker-color",
        "red",
    ]);
    assert_eq!(code, Some(4), "{err}");
    one_clean_line(&err);
    assert!(err.contains("f_2.png") && err.contains("16-bit"), "{err}");
}

/// Peak resident memory (kB) of a child process, polled from /proc.
fn peak_rss_kb(mut child: std::process::Child) -> (std::process::ExitStatus, u64) {
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(s) = std::fs::read_to_string(&status_path) {
            // VmHWM: the high-water mark, so short peaks between polls count.
            if let Some(kb) = s
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
            {
                peak = peak.max(kb);
            }
        }
        if let Some(st) = child.try_wait().unwrap() {
            return (st, peak);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The peak memory (kB) of `peak` on `small` frames and on `big` (each
/// a `measure_peak` run giving its peak and rows written), each of which
/// must write a row for every window but the first 15 frames' (windows
/// of 5: the first ends on frame 4; a window that does not answer grows,
/// up to 15 frames by default, and windows grown to the same frames, or
/// to the same answer, are written once: a still ball's first windows,
/// uncertain at 5 frames, give one row for frames 0-12).
fn small_and_big(peak: impl Fn(usize) -> (u64, usize), small: usize, big: usize) -> (u64, u64) {
    let (small_kb, rows_small) = peak(small);
    let (big_kb, rows_big) = peak(big);
    eprintln!("peak RSS: {small_kb} kB at {small} frames, {big_kb} kB at {big} ({rows_big} rows)");
    assert!(
        rows_small >= small - 15 && rows_big >= big - 15,
        "{rows_small} rows of {small} frames, {rows_big} of {big}"
    );
    (small_kb, big_kb)
}

/// Peak resident memory (kB) of `spinbench measure ARGS --out CSV`, which
/// must succeed, and the lines it wrote to `csv`.
fn measure_peak(args: &[&str], csv: &Path) -> (u64, usize) {
    let child = bin()
        .arg("measure")
        .args(args)
        .arg("--out")
        .arg(csv)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (st, kb) = peak_rss_kb(child);
    assert!(st.success(), "measure {args:?}: {st:?}");
    let rows = std::fs::read_to_string(csv).unwrap().lines().count();
    (kb, rows)
}

#[test]
#[ignore = "slow (50 000 files, about 8 s): runs in .ci/run; cargo test --release -- --ignored slow_"]
fn slow_a_50000_frame_folder_runs_in_bounded_memory() {
    // 50 000 hard links to one small frame (a sphere with stickers), so the
    // folder costs no disk; memory must not grow with the frame count.
    let d = tempfile::tempdir().unwrap();
    let s = SCENE
        .replace("width = 220", "width = 64")
        .replace("height = 180", "height = 56")
        .replace("mm_per_px = 0.25", "mm_per_px = 1.0")
        .replace("frames = 8", "frames = 1");
    let scene = d.path().join("small.toml");
    std::fs::write(&scene, s).unwrap();
    let one = d.path().join("one");
    let (code, err) = run(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let peak = |n: usize| {
        let dir = d.path().join(format!("n{n}"));
        std::fs::create_dir(&dir).unwrap();
        for i in 0..n {
            std::fs::hard_link(one.join("frame_00000.png"), dir.join(format!("f{i}.png"))).unwrap();
        }
        let csv = d.path().join(format!("n{n}.csv"));
        let args = [
            dir.to_str().unwrap(),
            "--fps",
            "400",
            "--sticker-color",
            "red",
        ];
        measure_peak(&args, &csv)
    };
    let (small, big) = small_and_big(peak, 500, 50_000);
    // Measured: 9.8 MB peak at 500 frames, 19.4 MB at 50 000 (about 195
    // bytes a frame: the list of files and the plan made from it; 24 MB
    // while each decoder held its own copy of its share of the plan).
    assert!(
        big < small + 16 * 1024,
        "peak {small} kB at 500 frames, {big} kB at 50000"
    );
    assert!(big < 200 * 1024, "peak {big} kB");
}

#[test]
#[ignore = "slow (a 100 000-frame Photron file of 230 MB, about 20 s): runs in .ci/run; cargo test --release -- --ignored slow_"]
fn slow_a_100000_frame_photron_file_runs_in_flat_memory() {
    // An 8-bit Photron recording of 48 x 48 px, every frame a grey ball
    // (r 16 px) with three dark dots; peak memory on 100 000 frames
    // against 500.
    let d = tempfile::tempdir().unwrap();
    let (w, h) = (48usize, 48usize);
    let mut frame = vec![30u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as f64 - 23.7, v as f64 - 24.2);
            if x * x + y * y < 16.0 * 16.0 {
                frame[v * w + u] = 200;
            }
            for (dx, dy) in [(-6.0, -4.0), (5.0, -6.0), (1.0, 7.0)] {
                if (x - dx).powi(2) + (y - dy).powi(2) < 2.5 * 2.5 {
                    frame[v * w + u] = 40;
                }
            }
        }
    }
    let peak = |n: usize| {
        let cih = d.path().join(format!("r{n}.cih"));
        std::fs::write(
            &cih,
            format!(
                "#Camera Information Header\nRecord Rate(fps) : 1000\nTotal Frame : {n}\nStart Frame : 0\n\
                 Image Width : {w}\nImage Height : {h}\nColor Type : Mono\nColor Bit : 8\n"
            ),
        )
        .unwrap();
        {
            use std::io::Write;
            let mut f =
                std::io::BufWriter::new(std::fs::File::create(cih.with_extension("mraw")).unwrap());
            for _ in 0..n {
                f.write_all(&frame).unwrap();
            }
        }
        let csv = d.path().join(format!("r{n}.csv"));
        let args = [cih.to_str().unwrap(), "--fps", "1000", "--markers", "dark"];
        let (kb, rows) = measure_peak(&args, &csv);
        std::fs::remove_file(cih.with_extension("mraw")).unwrap();
        (kb, rows)
    };
    let (small, big) = small_and_big(peak, 500, 100_000);
    // Measured: 9.4 MB peak at 500 frames, 9.6 MB at 100 000 (2 bytes a
    // frame). The frames' plan is a few bytes whatever their count (listed
    // one by one it took 12 MB), and the summary and the bead table keep
    // each window's values for their medians only up to 4096 windows, in
    // a sketch beyond (keeping all, 48 bytes a window, it peaked at 13.7
    // MB). Held here at 8 bytes a frame.
    assert!(
        (big - small.min(big)) * 1024 < 8 * 99_500,
        "peak {small} kB at 500 frames, {big} kB at 100000"
    );
}

#[test]
fn render_of_the_first_frames_writes_a_scene_that_says_so() {
    // `render --frames 3` used to write 3 frames beside a scene.toml that
    // said 30; the copy must rebuild exactly what was written.
    let d = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["render", "--frames", "3", "--out"])
        .arg(d.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let copy = spinbench::Scene::load(&d.path().join("scene.toml")).unwrap();
    assert_eq!(copy.camera.frames, 3);
    let pngs = std::fs::read_dir(d.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, 3);
}

#[test]
fn verify_joins_truth_by_position_on_the_avalanche_wall() {
    let d = tempfile::tempdir().unwrap();
    let joined = d.path().join("joined.csv");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/avalanche_wall.toml");
    let (code, err) = run(&["verify", scene, "--out", joined.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let mut r = csv::Reader::from_path(&joined).unwrap();
    let rows: Vec<spinbench::sweep::compare::JoinedRow> =
        r.deserialize().map(|x| x.unwrap()).collect();
    // A window for each frame from the fifth (12 frames: 8 per sphere),
    // fewer where windows of the first frames, grown over the frames after
    // them, came to the same frames and were given once (43 measured).
    assert!((7 * 4..=7 * 8).contains(&rows.len()), "{} rows", rows.len());
    // Each measured sphere lies on one scene sphere, and no two on the same.
    let mut pairs: Vec<(usize, usize)> = rows
        .iter()
        .map(|x| (x.sphere.unwrap(), x.truth_sphere.unwrap()))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut truths: Vec<usize> = pairs.iter().map(|p| p.1).collect();
    truths.dedup();
    assert_eq!(pairs.len(), 7, "{pairs:?}");
    assert_eq!(truths.len(), 7, "{pairs:?}");
    // The error columns are the measured and true columns' own.
    for x in rows.iter().filter(|x| x.status == "ok") {
        let (m, t) = (x.omega_rad_s.unwrap(), x.truth_omega_rad_s.unwrap());
        assert!((x.omega_err.unwrap() - (m / t - 1.0)).abs() < 1e-6);
        assert!((x.omega_rpm.unwrap() - m * 60.0 / std::f64::consts::TAU).abs() < 1e-3);
        assert_eq!(
            x.frame_mid,
            x.frame_start + (x.frame_end - x.frame_start) / 2
        );
    }
}

#[test]
fn measure_writes_one_bead_row_per_bead_of_the_avalanche_wall() {
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("av");
    render_shipped("avalanche_wall", &frames);
    let beads = d.path().join("beads.csv");
    let (code, err) = run(&[
        "measure",
        frames.to_str().unwrap(),
        "--fps",
        "2000",
        "--markers",
        "red",
        "--markers",
        "green",
        "--mm-per-px",
        "0.05",
        "--beads",
        beads.to_str().unwrap(),
        "--out",
        d.path().join("omega.csv").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    // The beads never answered say why: the one cut by the frame edge, and
    // the one with a single whole sticker in view.
    assert!(
        err.contains("seen only cut by the limb or the frame's edge"),
        "{err}"
    );
    assert!(
        err.contains("every answer's interval is wider than --tolerance"),
        "{err}"
    );
    let mut r = csv::Reader::from_path(&beads).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    // The scene's seven beads, each seen in its 12 frames or fewer.
    assert_eq!(rows.len(), 7, "{rows:?}");
    for row in &rows {
        let seen: usize = row[col("frames_seen")].parse().unwrap();
        assert!((1..=12).contains(&seen), "{row:?}");
        // The scene's beads move at about 60 mm/s (0.05 mm/px).
        if let Ok(v) = row[col("speed_mm_s")].parse::<f64>() {
            assert!((40.0..80.0).contains(&v), "{row:?}");
            let px: f64 = row[col("speed_px_s")].parse().unwrap();
            assert!((px * 0.05 - v).abs() < 1e-3, "{row:?}");
        }
        let ok: usize = row[col("windows_ok")].parse().unwrap();
        assert_eq!(ok == 0, row[col("omega_rad_s")].is_empty(), "{row:?}");
        assert!(ok > 0 || !row[col("failures")].is_empty(), "{row:?}");
    }
    let (code, err) = run(&[
        "measure",
        frames.to_str().unwrap(),
        "--fps",
        "2000",
        "--mm-per-px=0",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--mm-per-px"), "{err}");
}

/// Issue #27's timestamped recording: the frames of `dropped_frames`
/// (4 of 30 dropped) renamed by nanosecond timestamps, as cameras name
/// them, measure with `--timestamps timestamps.csv` to the very rows of the
/// plainly numbered frames, gaps included; so do the names alone.
#[test]
fn timestamped_files_measure_as_the_plainly_numbered_ones() {
    let d = tempfile::tempdir().unwrap();
    let plain = d.path().join("plain");
    render_shipped("dropped_frames", &plain);
    let stamped = d.path().join("stamped");
    std::fs::create_dir(&stamped).unwrap();
    let mut csv = String::from("file,time_s\n");
    for e in std::fs::read_dir(&plain).unwrap() {
        let p = e.unwrap().path();
        let Some(k) = p
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("frame_"))
            .and_then(|n| n.strip_suffix(".png"))
            .and_then(|n| n.parse::<u64>().ok())
        else {
            continue;
        };
        let name = format!("{}.png", 1_700_000_000_000_000_000u64 + k * 1_000_000);
        std::fs::copy(&p, stamped.join(&name)).unwrap();
        csv += &format!("{name},{}\n", k as f64 / 1000.0);
    }
    let stamps = d.path().join("timestamps.csv");
    std::fs::write(&stamps, csv).unwrap();
    let measure = |dir: &Path, extra: &[&str]| {
        let out = bin()
            .args(["measure", dir.to_str().unwrap(), "--fps", "1000"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (
            String::from_utf8(out.stdout).unwrap(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (want, notes) = measure(&plain, &[]);
    assert!(notes.contains("4 missing in 3 gaps"), "{notes}");
    assert!(want.lines().count() > 20, "{want}");
    let (got, notes) = measure(&stamped, &["--timestamps", stamps.to_str().unwrap()]);
    assert_eq!(got, want);
    assert!(notes.contains("4 missing in 3 gaps"), "{notes}");
    let (got, _) = measure(
        &stamped,
        &["--timestamps", stamps.to_str().unwrap(), "--names", "ns"],
    );
    assert_eq!(got, want);
    let (got, notes) = measure(&stamped, &[]);
    assert!(notes.contains("timestamps in ns"), "{notes}");
    assert_eq!(got, want);
}

/// `--start`, `--end` and `--every` pick frames without copying files: the
/// rows lie within the range, and every second frame of `calibration_motor`
/// (7.2 deg/frame, so 14.4 per frame read) measures its |omega| within 0.5 %
/// of all frames' (measured 0.01 %).
#[test]
fn start_end_and_every_select_frames() {
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("f");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/calibration_motor.toml");
    let (code, err) = run(&["render", scene, "--out", frames.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let fps = spinbench::Scene::load(std::path::Path::new(scene))
        .unwrap()
        .camera
        .fps
        .to_string();
    let measure = |extra: &[&str]| -> Vec<(u32, u32, f64)> {
        let out = bin()
            .args(["measure", frames.to_str().unwrap(), "--fps", &fps])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let mut r = csv::Reader::from_reader(text.as_bytes());
        r.deserialize::<spinbench::measure::MeasureRow>()
            .map(|x| x.unwrap())
            .filter(|x| x.status == "ok")
            .map(|x| (x.frame_start, x.frame_end, x.omega_rad_s.unwrap()))
            .collect()
    };
    let all = measure(&[]);
    let some = measure(&["--start", "6", "--end", "20"]);
    assert!(
        !some.is_empty() && some.iter().all(|r| r.0 >= 6 && r.1 <= 20),
        "{some:?}"
    );
    let half = measure(&["--every", "2"]);
    assert!(half.len() >= 5, "{half:?}");
    assert!(
        half.iter().all(|r| r.0 % 2 == 0 && r.1 % 2 == 0),
        "{half:?}"
    );
    let med = |v: &[(u32, u32, f64)]| {
        spinbench::stats::median(&v.iter().map(|r| r.2).collect::<Vec<_>>()).unwrap()
    };
    let (a, h) = (med(&all), med(&half));
    assert!((h / a - 1.0).abs() < 0.005, "all {a}, every 2nd {h}");
    let (code, err) = run(&[
        "measure",
        frames.to_str().unwrap(),
        "--fps",
        &fps,
        "--start",
        "1000",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no frame left"), "{err}");
}

#[test]
fn layout_designs_an_unambiguous_layout_and_checks_it() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("layout.csv");
    let (code, err) = run(&["layout", "--design", "10", "--out", file.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let layout = spinbench::measure::known_layout::Layout::from_csv(
        &std::fs::read_to_string(&file).unwrap(),
    )
    .unwrap();
    assert_eq!(layout.dirs.len(), 10);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .args(["layout", file.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("no symmetry"), "{text}");
    let (code, _) = run(&["layout", "--design", "2"]);
    assert_eq!(code, Some(2));
}

/// `layout FRAMES --out`: learn a ball's layout from a slow take, then
/// `measure --layout` its fast take (120 deg/frame, beyond tracking) with
/// it; a fast take refuses to teach a layout.
#[test]
fn layout_learned_from_slow_frames_measures_a_fast_take() {
    let d = tempfile::tempdir().unwrap();
    let take = |deg: f64, frames: u32, name: &str| {
        let scene = format!(
            "seed = 71\n[camera]\nkind = \"orthographic\"\nwidth = 130\nheight = 120\nmm_per_px = 0.5\nfps = 400\nframes = {frames}\n\
             [light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n[background]\ncolor = 0.08\n\
             [[spheres]]\ndiameter_mm = 44\norientation = {{ random = true }}\nspin = {{ polar_deg = 55, azimuth_deg = 20, deg_per_frame = {deg} }}\n\
             [spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n[[spheres.stickers]]\ncount = 16\nlayout = \"random\"\ndiameter_mm = 5\ncolor = 0.04\n\
             [sensor]\nread_noise_dn = 2\n"
        );
        let file = d.path().join(format!("{name}.toml"));
        std::fs::write(&file, scene).unwrap();
        let dir = d.path().join(name);
        let (code, err) = run(&[
            "render",
            file.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(0), "{err}");
        dir.to_str().unwrap().to_string()
    };
    let (slow, fast) = (take(15.0, 30, "slow"), take(120.0, 16, "fast"));
    let learned = d.path().join("learned.csv");
    let out = bin()
        .args([
            "layout",
            &slow,
            "--fps",
            "400",
            "--markers",
            "dark",
            "--out",
        ])
        .arg(&learned)
        .args(["--truth", &format!("{slow}/layout_0.csv")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // (Measured: 10 of 16 stickers, the rest never whole in view; 0.12 deg.)
    let rms: f64 = text
        .split("on known ones, rms ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(rms <= 1.0, "{text}");
    let out = bin()
        .args([
            "measure",
            &fast,
            "--fps",
            "400",
            "--markers",
            "dark",
            "--max-rpm",
            "10000",
            "--layout",
        ])
        .arg(&learned)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = String::from_utf8_lossy(&out.stdout);
    let rpm: Vec<f64> = rows
        .lines()
        .skip(1)
        .filter(|l| l.contains(",ok,"))
        .map(|l| l.split(',').nth(12).unwrap().parse().unwrap())
        .collect();
    // Truth: 120 deg/frame at 400 fps = 8000 rpm.
    assert!(rpm.len() >= 10, "{rows}");
    assert!(
        rpm.iter().all(|r| (r / 8000.0 - 1.0).abs() < 0.01),
        "{rpm:?}"
    );
    let (code, err) = run(&["layout", &fast, "--fps", "400", "--markers", "dark"]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("slower frames"), "{err}");
}

/// A rig that needs a known layout: `advise --layout-out` writes a designed
/// layout of the recommended count, which `layout --check` reads back
/// without symmetry, and prints where to glue its stickers.
#[test]
fn advise_writes_the_layout_a_fast_rig_needs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("layout.csv");
    let out = bin()
        .args(["advise", "--sphere-diameter-mm", "40", "--px-per-mm", "2"])
        .args(["--fps", "1000", "--max-rpm", "15000", "--axis", "45:45"])
        .args(["--trials", "2", "--layout-out"])
        .arg(&file)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("this rig needs a known layout"), "{text}");
    assert!(text.contains("placement guide"), "{text}");
    // The recommendation measured again on fresh trials follows it.
    let rec = text
        .find("recommendation: ")
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        text[rec..].contains("\non fresh trials (2x as many, another seed): "),
        "{text}"
    );
    // The recommended count, e.g. "recommendation: 12 stickers of 6.00 mm".
    let count: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("recommendation: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    let rows = std::fs::read_to_string(&file).unwrap().lines().count();
    assert_eq!(rows, count + 1, "{text}");
    let check = bin()
        .arg("layout")
        .arg("--check")
        .arg(&file)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&check.stdout);
    assert!(check.status.success(), "{report}");
    assert!(report.contains("no symmetry"), "{report}");
}

/// `advise` with the user's lens says what the orthographic lift would
/// cost (about R/D: 40 mm ball, 4.35 px/mm, 12 mm lens on 10 µm pixels is
/// a camera 276 mm away, 13.8 radii) and what to tell `measure`; a working
/// distance inside the ball is a usage error.
#[test]
fn advise_says_what_the_lens_costs_and_what_to_tell_measure() {
    let rig = [
        "advise",
        "--sphere-diameter-mm",
        "40",
        "--px-per-mm",
        "4.35",
        "--fps",
        "300",
        "--max-rpm",
        "500",
        "--trials",
        "1",
    ];
    let out = bin()
        .args(rig)
        .args(["--lens-mm", "12", "--pixel-um", "10"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("13.8 ball radii away") && text.contains("about 7.2 % high"),
        "{text}"
    );
    assert!(
        text.contains("Tell measure --lens-mm 12 --pixel-um 10"),
        "{text}"
    );
    assert!(text.contains("36 frames at 500 rpm"), "{text}");
    let inside = bin()
        .args(rig)
        .args(["--working-distance-mm", "10"])
        .output()
        .unwrap();
    assert_eq!(inside.status.code(), Some(2));
}

/// `layout --refine`: a slow take of a ball whose layout file is 2-3° off
/// its dots (as a pattern whose dots were drawn through a stencil): the
/// refined file is closer to the dots the renderer drew than the pattern.
#[test]
fn layout_refine_moves_a_pattern_onto_the_dots() {
    let d = tempfile::tempdir().unwrap();
    let scene = "seed = 71\n[camera]\nkind = \"orthographic\"\nwidth = 130\nheight = 120\nmm_per_px = 0.5\nfps = 400\nframes = 40\n\
         [light]\nambient = 0.3\n[[light.directional]]\ndirection = [-0.3, 0.4, 1]\nintensity = 0.7\n[background]\ncolor = 0.08\n\
         [[spheres]]\ndiameter_mm = 44\norientation = { random = true }\nspin = { polar_deg = 55, azimuth_deg = 20, deg_per_frame = 10 }\n\
         [spheres.material]\nalbedo = [0.95, 0.55, 0.15]\n[[spheres.stickers]]\ncount = 16\nlayout = \"random\"\ndiameter_mm = 5\ncolor = 0.04\n\
         [sensor]\nread_noise_dn = 2\n";
    let file = d.path().join("slow.toml");
    std::fs::write(&file, scene).unwrap();
    let dir = d.path().join("slow");
    let (code, err) = run(&[
        "render",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    // The drawn dots, and a pattern with each moved 2.5° about an axis of
    // its own (deterministic: the sticker's number picks it).
    let truth = std::fs::read_to_string(dir.join("layout_0.csv")).unwrap();
    let drawn: Vec<[f64; 3]> = truth
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .skip(1)
                .take(3)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let moved = |i: usize, v: [f64; 3]| {
        let d = glam::DVec3::from_array(v).normalize();
        let e = d.any_orthonormal_vector();
        let a = i as f64 * 2.4;
        let axis = (e * a.cos() + d.cross(e) * a.sin()).normalize();
        glam::DQuat::from_axis_angle(axis, 2.5f64.to_radians()) * d
    };
    let mut pattern = String::from("marker,x,y,z\n");
    for (i, v) in drawn.iter().enumerate() {
        let p = moved(i, *v);
        pattern += &format!("{i},{},{},{}\n", p.x, p.y, p.z);
    }
    let pattern_file = d.path().join("pattern.csv");
    std::fs::write(&pattern_file, pattern).unwrap();
    let refined = d.path().join("refined.csv");
    let out = bin()
        .args([
            "layout",
            dir.to_str().unwrap(),
            "--fps",
            "400",
            "--markers",
            "dark",
            "--refine",
        ])
        .arg(&pattern_file)
        .arg("--out")
        .arg(&refined)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("moved, by"), "{text}");
    // Each sticker the frames saw: within 1° of its dot, up to the one
    // rotation the body frame is free to take (fitted here); the pattern
    // was 2.5° off every one.
    let got: Vec<glam::DVec3> = std::fs::read_to_string(&refined)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .skip(1)
                .take(3)
                .map(|t| t.parse().unwrap())
                .collect();
            glam::DVec3::new(v[0], v[1], v[2]).normalize()
        })
        .collect();
    let drawn: Vec<glam::DVec3> = drawn
        .iter()
        .map(|v| glam::DVec3::from_array(*v).normalize())
        .collect();
    let patterned: Vec<glam::DVec3> = (0..drawn.len())
        .map(|i| moved(i, drawn[i].to_array()))
        .collect();
    // The stickers the frames moved (beyond the small turn of the whole),
    // by their pair angles, which no choice of body frame changes.
    let seen: Vec<usize> = (0..got.len())
        .filter(|&i| {
            got[i]
                .dot(patterned[i])
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
                > 1.0
        })
        .collect();
    assert!(seen.len() >= 6, "{} markers moved: {text}", seen.len());
    let angle = |a: glam::DVec3, b: glam::DVec3| a.dot(b).clamp(-1.0, 1.0).acos().to_degrees();
    let (mut worst, mut before) = (0.0f64, 0.0f64);
    for (x, &i) in seen.iter().enumerate() {
        for &j in &seen[x + 1..] {
            let truth = angle(drawn[i], drawn[j]);
            worst = worst.max((angle(got[i], got[j]) - truth).abs());
            before = before.max((angle(patterned[i], patterned[j]) - truth).abs());
        }
    }
    // (Measured: 0.41°, the pattern's 4.57°.)
    assert!(
        worst < 1.0 && worst < 0.5 * before,
        "pair angles off by {worst} deg at most (the pattern's: {before}): {text}"
    );
}

/// `--tolerance`: the same windows, held to a bound their 95 % intervals
/// reach past, are written `uncertain` with their values and standard
/// errors; held to none, `ok`; a bad bound is refused naming the flag.
#[test]
fn windows_beyond_the_tolerance_are_uncertain_with_their_values() {
    let d = tempfile::tempdir().unwrap();
    render(d.path());
    let frames = d.path().join("frames");
    let rows = |tol: &str| {
        let out = bin()
            .args(["measure"])
            .arg(&frames)
            .args(["--fps", "400", "--sticker-color", "red", "--tolerance", tol])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        if text.is_empty() {
            return (out.status.code(), Vec::new(), err);
        }
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        let h = rdr.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let (st, w, se) = (col("status"), col("omega_rad_s"), col("omega_se_rad_s"));
        let rows: Vec<(String, f64, f64)> = rdr
            .records()
            .map(|r| {
                let r = r.unwrap();
                (
                    r[st].to_string(),
                    r[w].parse().unwrap_or(f64::NAN),
                    r[se].parse().unwrap_or(f64::NAN),
                )
            })
            .collect();
        (out.status.code(), rows, err)
    };
    let (code, loose, err) = rows("none");
    assert_eq!(code, Some(0), "{err}");
    assert!(
        loose.len() >= 3 && loose.iter().all(|r| r.0 == "ok"),
        "{loose:?}"
    );
    // Every ok window has its standard error, a small fraction of |ω|.
    assert!(
        loose.iter().all(|r| r.2 > 0.0 && r.2 < 0.05 * r.1),
        "{loose:?}"
    );
    let (_, tight, err) = rows("0.001%,0.001deg");
    assert!(
        tight.iter().all(|r| r.0 == "uncertain" && r.1.is_finite()),
        "{tight:?}"
    );
    assert!(err.contains("uncertain"), "{err}");
    let (code, _, err) = rows("5");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--tolerance"), "{err}");
}

//! The paper's own application (#25): an avalanche of small beads seen at
//! the side wall, each with a few stickers, drifting slowly past a textured
//! wall while they turn. Rendered in randomised looks and checked bead by
//! bead against the truth.

use rand::{Rng, SeedableRng};
use spinbench::StickerKind;
use spinbench::measure::{MeasureOptions, Method};
use spinbench::sweep::compare::{Compared, verify};

use crate::helpers::scene;

/// One avalanche: `beads` beads of radius `r_px` on a jittered grid (every
/// third one touching its right-hand neighbour), `stickers` of 15° each
/// placed at random, 3.5–7.7°/frame about random axes, drifting
/// 0.1–0.4 px/frame, a grain wall, 2–4 DN of read noise, 24 frames at
/// 1000 fps; bead, sticker and wall colours drawn from `seed`. Returns
/// the scene's TOML and the stickers' colour, 8-bit, as a user would name
/// it.
fn avalanche(seed: u64, beads: usize, r_px: f64, stickers: u32) -> (String, [f32; 3]) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let (w, h, mm_per_px) = (640.0, 480.0, 0.05);
    let r_mm = r_px * mm_per_px;
    let beads_colours: [[f64; 3]; 4] = [
        [0.15, 0.22, 0.7],
        [0.45, 0.2, 0.55],
        [0.75, 0.75, 0.72],
        [0.2, 0.55, 0.6],
    ];
    let sticker_colours: [[f64; 3]; 4] = [
        [0.85, 0.1, 0.08],
        [0.9, 0.8, 0.1],
        [0.1, 0.7, 0.15],
        [0.85, 0.1, 0.7],
    ];
    let bead = beads_colours[rng.gen_range(0..beads_colours.len())];
    let mark = loop {
        let m = sticker_colours[rng.gen_range(0..sticker_colours.len())];
        // Not the bead's own hue (a green sticker on a teal bead).
        if (0..3).map(|i| (m[i] - bead[i]).abs()).sum::<f64>() > 0.6 {
            break m;
        }
    };
    let mut text = format!(
        "seed = {seed}\n[camera]\nkind = \"orthographic\"\nwidth = {w}\nheight = {h}\nmm_per_px = {mm_per_px}\n\
         fps = 1000\nexposure_s = 0.0001\nframes = 24\n\
         [light]\nambient = {:.2}\n[[light.directional]]\ndirection = [{:.2}, 0.6, 1.0]\nintensity = 0.7\n\
         [background]\ncolor = 0.05\n[background.wall]\npoint_mm = [0, 0, -4]\nnormal = [0, 0, 1]\n\
         color = {:.2}\ntexture = \"grain\"\nscale_mm = {:.2}\n\
         [sensor]\nread_noise_dn = {:.1}\nseed = {seed}\n",
        rng.gen_range(0.2..0.35),
        rng.gen_range(-0.4..0.4),
        rng.gen_range(0.2..0.5),
        rng.gen_range(0.2..0.5),
        rng.gen_range(2.0..4.0),
    );
    let cols = ((beads as f64 * w / h).sqrt()).round().max(1.0) as usize;
    let rows = beads.div_ceil(cols);
    let (cw, ch) = (w / cols as f64, h / rows as f64);
    let mut last_x = f64::NAN;
    for i in 0..beads {
        let (c, r) = (i % cols, i / cols);
        let mut x = ((c as f64 + 0.5) * cw - w / 2.0 + rng.gen_range(-0.2..0.2) * cw) * mm_per_px;
        let y = ((r as f64 + 0.5) * ch - h / 2.0 + rng.gen_range(-0.2..0.2) * ch) * mm_per_px;
        if i % 3 == 1 && c > 0 {
            // Touching the bead before it (on the same row, 0.5 px apart).
            x = last_x + 2.0 * r_mm + 0.5 * mm_per_px;
        }
        last_x = x;
        let (v, a) = (
            rng.gen_range(0.1..0.4) * mm_per_px * 1000.0,
            rng.gen_range(0.0..std::f64::consts::TAU),
        );
        text += &format!(
            "[[spheres]]\ndiameter_mm = {:.4}\nposition_mm = [{x:.4}, {y:.4}, 0]\n\
             velocity_mm_s = [{:.4}, {:.4}, 0]\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {:.1}, azimuth_deg = {:.1}, deg_per_frame = {:.2} }}\n\
             [spheres.material]\nalbedo = [{}, {}, {}]\nspecular = 0.5\nshininess = 60\n\
             [[spheres.stickers]]\ncount = {stickers}\nlayout = \"random\"\nangular_radius_deg = 7.5\n\
             color = [{}, {}, {}]\nseed = {}\n",
            2.0 * r_mm,
            v * a.cos(),
            v * a.sin(),
            rng.gen_range(0.0..70.0),
            rng.gen_range(0.0..360.0),
            rng.gen_range(3.5..7.7),
            bead[0],
            bead[1],
            bead[2],
            mark[0],
            mark[1],
            mark[2],
            seed * 100 + i as u64,
        );
    }
    (text, mark.map(|x| (x * 255.0) as f32))
}

/// The windows of one avalanche, measured as a user would (the stickers'
/// colour named), windows growing up to `max_window` frames.
fn measured(seed: u64, beads: usize, r_px: f64, stickers: u32, max_window: usize) -> Vec<Compared> {
    measured_by(seed, beads, r_px, stickers, max_window, Method::Auto)
}

/// [`measured`] by `method`.
fn measured_by(
    seed: u64,
    beads: usize,
    r_px: f64,
    stickers: u32,
    max_window: usize,
    method: Method,
) -> Vec<Compared> {
    let (text, mark) = avalanche(seed, beads, r_px, stickers);
    let s = scene(&text);
    let mut o = MeasureOptions::new(s.camera.fps);
    o.method = method;
    o.stickers.kinds = vec![StickerKind::Color(mark)];
    o.max_window = Some(max_window);
    verify(&s, o, |_, _| {}).unwrap()
}

/// Share of windows `ok`.
fn ok_share(c: &[Compared]) -> f64 {
    c.iter().filter(|c| c.result.is_ok()).count() as f64 / c.len().max(1) as f64
}

/// Growing windows answer the beads that five frames cannot: over four
/// rendered avalanches (12 beads of r 24 px, 7 stickers of 15°), the share
/// of windows `ok` rises from 0.51 with fixed 5-frame windows to 0.79
/// with windows grown up to 15 frames (measured, 724 of 918 windows: the
/// windows of the first frames grow over the frames after them, and those
/// that come to the same frames are given once; both take the whole
/// stickers near the limb where they must), and the answers stay right:
/// the median error of the `ok` windows is 0.68 % in |ω| and 0.73° in the
/// axis (measured; bound here at 1.5 and 1.5), and 1 of them is off by
/// more than the 10 %/10° tolerance it claims (bound at 3 %). The
/// paper's method keeps its 5 frames.
#[test]
fn growing_windows_answer_avalanche_beads_that_five_frames_cannot() {
    let (mut fixed, mut grown) = (Vec::new(), Vec::new());
    // Each bead's windows, and how many of them are ok.
    let mut beads = std::collections::BTreeMap::<(u64, usize), (usize, usize)>::new();
    for seed in 1..=4 {
        fixed.extend(measured(seed, 12, 24.0, 7, 5));
        let g = measured(seed, 12, 24.0, 7, 15);
        for c in &g {
            if let Some(b) = c.truth_sphere {
                let e = beads.entry((seed, b)).or_default();
                *e = (e.0 + 1, e.1 + usize::from(c.result.is_ok()));
            }
        }
        grown.extend(g);
    }
    let well = beads
        .values()
        .filter(|(n, ok)| *ok as f64 >= 0.8 * *n as f64)
        .count();
    eprintln!(
        "{well} of {} beads with 80 % of their windows ok",
        beads.len()
    );
    // (Measured: 36 of 48; the rest show one sticker or none at a time.)
    assert!(
        well >= 30,
        "{well} of {} beads with 80 % of their windows ok",
        beads.len()
    );
    let (f, g) = (ok_share(&fixed), ok_share(&grown));
    eprintln!(
        "ok share fixed {f:.3} of {}, grown {g:.3} of {}",
        fixed.len(),
        grown.len()
    );
    assert!(
        g > 0.7 && g - f > 0.2,
        "ok share fixed {f:.3}, grown {g:.3}"
    );
    let ok: Vec<&Compared> = grown.iter().filter(|c| c.result.is_ok()).collect();
    let speed: Vec<f64> = ok
        .iter()
        .filter_map(|c| c.speed_error.map(f64::abs))
        .collect();
    let axis: Vec<f64> = ok
        .iter()
        .filter_map(|c| c.axis_error.map(f64::to_degrees))
        .collect();
    let (ms, ma) = (
        spinbench::stats::median(&speed).unwrap(),
        spinbench::stats::median(&axis).unwrap(),
    );
    eprintln!("median |w| {:.2} %, axis {ma:.2} deg", 100.0 * ms);
    assert!(
        ms < 0.015 && ma < 1.5,
        "median |w| {:.2} %, axis {ma:.2} deg",
        100.0 * ms
    );
    let wrong = speed
        .iter()
        .zip(&axis)
        .filter(|(s, a)| **s > 0.10 || **a > 10.0)
        .count();
    eprintln!("{wrong} of {} ok windows beyond 10 % or 10 deg", ok.len());
    assert!(
        wrong as f64 <= 0.03 * ok.len() as f64,
        "{wrong} of {} ok windows beyond 10 % or 10 deg",
        ok.len()
    );
    // Grown windows say which frames they used: some span more than 5, and
    // each answer's first and last frames hold sightings it used (a
    // window grown over frames that added no usable mark does not name
    // them).
    for c in &grown {
        if let Ok(e) = &c.result.outcome {
            let t = |f: u32| f64::from(f) / 1000.0;
            assert!(
                (t(c.result.frame_start) - e.span_s.0).abs() < 1e-9
                    && (t(c.result.frame_end) - e.span_s.1).abs() < 1e-9,
                "frames {}-{} named, sightings at {:?} s",
                c.result.frame_start,
                c.result.frame_end,
                e.span_s
            );
        }
    }
    let longest = ok
        .iter()
        .map(|c| c.result.frame_end - c.result.frame_start + 1)
        .max()
        .unwrap_or(0);
    assert!(
        (6..=15).contains(&longest),
        "longest window {longest} frames"
    );
    let paper = measured_by(1, 12, 24.0, 7, 15, Method::Paper);
    // (Its rows name the frames of the track it used: 5 or fewer.)
    assert!(
        paper
            .iter()
            .all(|c| c.result.frame_end - c.result.frame_start < 5),
        "the paper's windows grew"
    );
}

/// The bead table reads each bead as the truth has it: over eight
/// rendered avalanches in randomised looks (12 beads each, r 24 px, 7
/// stickers), the median bead's |ω| is within 1 % of the truth, its
/// centre speed (0.1–0.4 px/frame of drift) within 2 % and its radius
/// within 0.1 px (measured: 0.47 %, 1.00 %, 0.03 px), each bead keeps one
/// id through the recording, and a bead without an `ok` window names why
/// (`no_markers`, `degenerate_fit`, ...). The worst
/// beads are those of light beads on a dark wall, whose limb is read short
/// (see `defect_light_beads_on_a_dark_wall_read_short`).
#[test]
fn the_bead_table_reads_each_bead_as_the_truth_has_it() {
    let errors = bead_errors(1..=8);
    let med = |i: usize| {
        let v: Vec<f64> = errors.iter().filter_map(|e| e[i]).map(f64::abs).collect();
        spinbench::stats::median(&v).unwrap()
    };
    let (w, v, r) = (med(0), med(1), med(2));
    eprintln!("median bead: |w| {w:.4}, speed {v:.4}, radius {r:.3} px");
    assert!(
        w < 0.01 && v < 0.02 && r < 0.1,
        "median bead: |w| {w:.4}, speed {v:.4}, radius {r:.3} px"
    );
}

/// Known defect (#25): a light grey bead on a dark grain wall, lit from
/// above, has a shadowed side as dark as the wall, and its limb there is
/// read on the terminator, 1-4 px inside. The outline fit leans on the lit
/// side (its points weighted by their steps' heights), which leaves the
/// radius up to 0.5 px short of 24 (seeds 5 and 9 of these avalanches:
/// measured 0.46 px; 1.54 px with equal weights) and |ω| a few % high.
/// Held here until the shaded side is read on its limb or left out:
/// every bead's radius within 0.3 px.
#[test]
#[ignore = "known defect (#25): the limb of a light bead on a dark wall is read on its terminator"]
fn defect_light_beads_on_a_dark_wall_read_short() {
    let errors = bead_errors([5, 9]);
    let worst = errors
        .iter()
        .filter_map(|e| e[2])
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(worst < 0.3, "worst radius error {worst:.2} px");
}

/// Per bead of the avalanches of `seeds` (12 beads of r 24 px, 7
/// stickers): the bead table's relative |ω| error (beads with `ok`
/// windows), relative centre-speed error and radius error, px. Asserts
/// that a bead with no `ok` window says why.
fn bead_errors(seeds: impl IntoIterator<Item = u64>) -> Vec<[Option<f64>; 3]> {
    use spinbench::measure::beads::BeadTable;
    let mut out = Vec::new();
    for seed in seeds {
        let (text, mark) = avalanche(seed, 12, 24.0, 7);
        let s = scene(&text);
        let mut o = MeasureOptions::new(s.camera.fps);
        o.stickers.kinds = vec![StickerKind::Color(mark)];
        let c = verify(&s, o, |_, _| {}).unwrap();
        let mut table = BeadTable::new(Some(0.05));
        for w in &c {
            table.add_window(&w.result);
        }
        // Ids stay stable through the recording: every window of a measured
        // bead lies on one scene bead, and no scene bead has two ids.
        let mut pairs: Vec<(usize, usize)> = c
            .iter()
            .filter_map(|w| Some((w.result.sphere?, w.truth_sphere?)))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let mut ids: Vec<usize> = pairs.iter().map(|p| p.0).collect();
        let mut truths: Vec<usize> = pairs.iter().map(|p| p.1).collect();
        ids.dedup();
        truths.sort_unstable();
        truths.dedup();
        assert!(
            ids.len() == pairs.len() && truths.len() == pairs.len(),
            "seed {seed}: {pairs:?}"
        );
        for row in table.rows() {
            // The truth bead of the measured one.
            let Some(k) = c
                .iter()
                .filter(|w| w.result.sphere == Some(row.sphere))
                .find_map(|w| w.truth_sphere)
            else {
                continue;
            };
            let motion = &s.spheres[k].motion;
            let speed_px_s = motion.velocity_mm_s.truncate().length() / 0.05;
            let w = row
                .omega_rad_s
                .map(|w| w / motion.omega_rad_s.length() - 1.0);
            if w.is_some() {
                assert!(row.windows_ok > 0 && row.rolling_ratio.is_some(), "{row:?}");
            } else {
                assert!(row.windows_ok == 0 && !row.failures.is_empty(), "{row:?}");
            }
            out.push([
                w,
                row.speed_px_s.map(|v| v / speed_px_s - 1.0),
                row.radius_px.map(|r| r - 24.0),
            ]);
        }
    }
    out
}

/// The spheres of a frame are observed on several threads, with the very
/// windows of one thread: an avalanche of 12 beads measured on one core
/// and on every core gives equal results, window by window.
#[test]
fn many_beads_measure_alike_on_one_core_and_on_all() {
    let (text, mark) = avalanche(3, 12, 24.0, 7);
    let s = scene(&text);
    let mut o = MeasureOptions::new(s.camera.fps);
    o.stickers.kinds = vec![StickerKind::Color(mark)];
    let all = verify(&s, o.clone(), |_, _| {}).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let single = one.install(|| verify(&s, o, |_, _| {}).unwrap());
    assert_eq!(all.len(), single.len());
    for (a, b) in all.iter().zip(&single) {
        assert_eq!(a.result, b.result);
    }
}

/// A bead whose first frames show one sticker (a second one turns into
/// view at frame 7): the windows ending at frames 4-7 cannot answer alone
/// and have no frames before them to grow over, so they grow over the
/// frames after them, from the first frame, and answer as frames 0-12
/// (measured: before, 4 windows `degenerate_fit`; frames 0-14 while the
/// limb's misread arc widened the radius's error). The
/// windows that came to the same frames (uncertain alone) are given once:
/// every row names its own frames.
#[test]
fn windows_of_the_first_frames_grow_over_the_frames_after_them() {
    let s = scene(
        "seed = 3\n[camera]\nkind = \"orthographic\"\nwidth = 200\nheight = 200\nmm_per_px = 0.25\n\
         fps = 500\nframes = 20\n[[spheres]]\ndiameter_mm = 20\nposition_mm = [0, 0, 0]\n\
         spin = { polar_deg = 90, azimuth_deg = 90, deg_per_frame = 6 }\n\
         [spheres.material]\nalbedo = 0.9\n[[spheres.stickers]]\n\
         directions = [[0.2, 0.3, 1.0], [-0.94, 0.1, -0.34]]\nangular_radius_deg = 10\n\
         color = [0.75, 0.1, 0.7]\n[sensor]\nread_noise_dn = 1.0\n",
    );
    let mut o = MeasureOptions::new(s.camera.fps);
    o.stickers.kinds = vec![StickerKind::Color([191.0, 25.0, 178.0])];
    let rows = verify(&s, o, |_, _| {}).unwrap();
    let frames: Vec<(u32, u32)> = (rows.iter())
        .map(|c| (c.result.frame_start, c.result.frame_end))
        .collect();
    let first = &rows[0];
    assert_eq!(frames[0], (0, 12), "{frames:?}");
    let (speed, axis) = (first.speed_error.unwrap(), first.axis_error.unwrap());
    assert!(first.result.is_ok(), "{:?}", first.result.outcome);
    // (Measured 0.42 % and 0.53 deg; the scene's tolerance is 5 % and 5 deg.)
    assert!(
        speed.abs() < 0.02 && axis.to_degrees() < 2.0,
        "{speed} {axis}"
    );
    let mut distinct = frames.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), frames.len(), "{frames:?}");
    // 16 windows of 5 frames; 11 rows, all ok (measured: the windows
    // ending at frames 9-11 answer from their own frames too).
    let ok = rows.iter().filter(|c| c.result.is_ok()).count();
    assert!(
        rows.len() >= 9 && ok + 1 >= rows.len(),
        "{} rows, {ok} ok: {frames:?}",
        rows.len()
    );
}

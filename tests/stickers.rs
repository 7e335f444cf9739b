//! Stickers of any look, on spheres of any colour, under any light: the
//! default measurement (stickers `auto`, learned from the sphere's own
//! surface) must find them without being told their colour. Our renderer
//! is one camera among many: nothing here uses the colours the measurement
//! once had presets for.

use proptest::prelude::*;
use spinbench::measure::stickers::kind::StickerKind;
use spinbench::measure::{Failure, MeasureOptions, Method};
use spinbench::scene::Scene;
use spinbench::sweep::compare::{Compared, verify};
use spinbench::sweep::look::hsv;

use crate::helpers::{medians, scene};

/// A look: sphere colour, sticker colour, light direction and levels.
#[derive(Debug, Clone)]
struct Look {
    sphere: [f64; 3],
    sticker: [f64; 3],
    light: [f64; 3],
    ambient: f64,
    background: f64,
}

fn look_scene(look: &Look, polar: f64, speed: f64, seed: u64) -> Scene {
    let f = |c: [f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", c[0], c[1], c[2]);
    scene(&format!(
        "seed = {seed}\n[camera]\nkind = \"orthographic\"\nwidth = 240\nheight = 200\nmm_per_px = 0.25\n\
         fps = 500\nframes = 9\n[light]\nambient = {:.3}\n[[light.directional]]\ndirection = {}\n\
         intensity = {:.3}\n[background]\ncolor = {:.3}\n\
         [[spheres]]\ndiameter_mm = 36\nposition_mm = [1.5, -2.0, 0]\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = {polar}, azimuth_deg = 40, deg_per_frame = {speed} }}\n\
         [spheres.material]\nalbedo = {}\n\
         [[spheres.stickers]]\ncount = 20\nlayout = \"fibonacci\"\ndiameter_mm = 4.5\ncolor = {}\n\
         [sensor]\nsupersampling = 2\nread_noise_dn = 2\nseed = {seed}\n",
        look.ambient,
        f(look.light),
        1.0 - look.ambient,
        look.background,
        f(look.sphere),
        f(look.sticker),
    ))
}

fn run(s: &Scene, stickers: Vec<StickerKind>) -> Vec<Compared> {
    let mut o = MeasureOptions::new(s.camera.fps);
    o.method = Method::Auto;
    o.stickers.kinds = stickers;
    verify(s, o, |_, _| {}).unwrap()
}

/// Looks: coloured marks at least 60° of hue from a sphere of any hue and
/// saturation up to 0.6; black marks on a light sphere; white marks on a
/// dark one. The light comes from anywhere in front.
fn any_look() -> impl Strategy<Value = Look> {
    (
        0usize..3,
        0.0f64..360.0,
        0.0f64..0.6,
        60.0f64..300.0,
        0.6f64..1.0,
        (-0.8f64..0.8, -0.8f64..0.8),
        0.15f64..0.4,
        0.02f64..0.12,
    )
        .prop_map(|(kind, hue, sat, offset, msat, (lx, ly), ambient, bg)| {
            let light = [lx, ly, 1.0];
            match kind {
                // Coloured marks.
                0 => Look {
                    sphere: hsv(hue, sat, 0.85),
                    sticker: hsv(hue + offset, msat, 0.8),
                    light,
                    ambient,
                    background: bg,
                },
                // Black dots.
                1 => Look {
                    sphere: hsv(hue, sat, 0.85),
                    sticker: [0.04, 0.04, 0.04],
                    light,
                    ambient,
                    background: bg,
                },
                // White dots on a dark ball.
                _ => Look {
                    sphere: hsv(hue, sat * 0.5, 0.3),
                    sticker: [0.95, 0.95, 0.95],
                    light,
                    ambient,
                    background: 0.5 * bg,
                },
            }
        })
}

proptest! {
    // 12 seeded cases in CI; PROPTEST_CASES=200 to fuzz longer.
    #![proptest_config(crate::helpers::proptest_config(12, 20261216))]

    /// The default (auto) finds the stickers and measures ω within 3 % and
    /// 3° (median over the windows), or within 1 % and 2° of what the same
    /// geometry gives with green stickers on a white ball told by name (a
    /// few sticker layouts at some axes are hard whatever their colour:
    /// seed 18 at 10° from the optical axis gives 3.0° for both; the worst
    /// look of 600 cases, violet marks on a pink ball lit from below, 3.5°
    /// against 1.8°).
    #[test]
    fn auto_stickers_measure_any_look(
        look in any_look(), polar in 0.0f64..80.0, speed in 5.0f64..10.0, seed in 0u64..1000
    ) {
        let s = look_scene(&look, polar, speed, seed);
        let c = run(&s, vec![StickerKind::Auto]);
        let (sp, ax, ok) = medians(&c);
        prop_assert!(ok >= 3, "seed {seed} {look:?}: {ok} ok windows: {:?}",
            c.iter().map(|x| x.result.outcome.as_ref().err().map(Failure::name)).collect::<Vec<_>>());
        if !(sp < 0.03 && ax < 3.0) {
            let preset = Look { sphere: [0.9; 3], sticker: [0.08, 0.62, 0.12], ..look.clone() };
            let named = StickerKind::parse("green").unwrap();
            let (psp, pax, _) = medians(&run(&look_scene(&preset, polar, speed, seed), vec![named]));
            prop_assert!(sp < psp + 0.01 && ax < pax + 2.0,
                "seed {seed} {look:?}: {:.2} % {ax:.2} deg (preset {:.2} % {pax:.2} deg)", 100.0 * sp, 100.0 * psp);
        }
    }
}

#[test]
fn a_sticker_that_is_not_on_the_sphere_fails_as_no_markers() {
    // Green marks on a white ball, looked for as red: every window fails,
    // as no_markers, saying what was looked for.
    let look = Look {
        sphere: [0.9, 0.9, 0.9],
        sticker: [0.1, 0.7, 0.15],
        light: [0.3, 0.4, 1.0],
        ambient: 0.25,
        background: 0.05,
    };
    let s = look_scene(&look, 30.0, 6.0, 5);
    let c = run(&s, vec![StickerKind::parse("red").unwrap()]);
    assert!(!c.is_empty());
    for x in &c {
        match &x.result.outcome {
            Err(Failure::NoMarkers { looked_for }) => assert_eq!(looked_for, "red"),
            other => panic!("{other:?}"),
        }
    }
    // Told the right words, or nothing (auto), the same frames measure.
    for m in [StickerKind::parse("green").unwrap(), StickerKind::Auto] {
        let (sp, ax, ok) = medians(&run(&s, vec![m]));
        assert!(ok == 5 && sp < 0.01 && ax < 1.0, "{m:?}: {ok} {sp} {ax}");
    }
}

#[test]
fn a_shading_misfit_at_the_terminator_is_not_a_dark_mark() {
    // Black dots on a pink ball lit from the upper left with little
    // ambient light (a look the property test once drew): the fitted
    // shading, smooth in the normal, overshoots the dim crescent at the
    // terminator, whose pixels then read as dark. Before blobs were held
    // to their contrast with the surface beside them, 4 such blobs per
    // frame were linked as stickers and every window failed as
    // track_ambiguous (misfit 0.053-0.067 radii). Measured since: 5 of 5
    // windows ok, 0.60 % / 0.40 deg.
    let look = Look {
        sphere: [0.85, 0.5815, 0.5815],
        sticker: [0.04, 0.04, 0.04],
        light: [-0.5811, 0.6923, 1.0],
        ambient: 0.162,
        background: 0.095,
    };
    let s = look_scene(&look, 68.69, 6.858, 828);
    let (sp, ax, ok) = medians(&run(&s, vec![StickerKind::Auto]));
    eprintln!("terminator look: {ok} ok, {:.2} % {ax:.2} deg", 100.0 * sp);
    assert!(ok == 5 && sp < 0.01 && ax < 1.0, "{ok} ok, {sp} {ax}");
}

/// Lines drawn by hand on a table-tennis ball (`scenes/pen_dashes.toml`,
/// six lines of a 1.2 mm pen): dashes of 20° measure as stickers do, and
/// lines of 50°, which reach the limb in most frames, answer in fewer
/// windows and each answer holds the truth within its 99 % interval.
#[test]
fn hand_drawn_lines_answer_within_their_intervals() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/pen_dashes.toml"
    ))
    .unwrap();
    let p99 = spinbench::measure::Interval::P99;
    let mut ok_counts = Vec::new();
    for length in [20, 50] {
        let s = scene(&text.replace("stroke_deg = 20", &format!("stroke_deg = {length}")));
        // (The CLI's defaults: windows that grow, the markers learned.)
        let o = spinbench::measure::settings::Settings::new(s.camera.fps)
            .options()
            .unwrap();
        let c = verify(&s, o, |_, _| {}).unwrap();
        let ok: Vec<&Compared> = c
            .iter()
            .filter(|w| w.result.outcome.is_ok() && !w.result.uncertain)
            .collect();
        for w in &ok {
            let se = w.result.standard_errors().unwrap();
            let truth = w.truth_omega.unwrap().length();
            let off = (w.speed_error.unwrap() * truth).abs();
            // Measured at 50°: 6.5 % off at a standard error of 3.1 %.
            assert!(
                off <= p99.omega * se.omega_rad_s
                    && w.axis_error.unwrap() <= p99.axis * se.axis_rad,
                "{length}°: {:.2} % off ({:.2} % se), axis {:.2}° ({:.2}° se)",
                100.0 * w.speed_error.unwrap(),
                100.0 * se.omega_rad_s / truth,
                w.axis_error.unwrap().to_degrees(),
                se.axis_rad.to_degrees()
            );
        }
        if length == 20 {
            // Measured: 10 of 12 windows, 0.19 % and 0.37° in the median.
            let (w, a, n) = medians(&c);
            assert!(n >= 9 && w < 0.01 && a < 1.0, "{n} ok, {w:.4} {a:.2}°");
        }
        // No answer is given twice (a window grown over frames that added
        // no mark repeats its sphere's last answer to the bit: measured at
        // 50°, frames 0-4 answered again as 0-5, ..., 0-9).
        let mut answers: Vec<[u64; 3]> = (c.iter())
            .filter_map(|w| w.result.outcome.as_ref().ok())
            .map(|e| e.omega.to_array().map(f64::to_bits))
            .collect();
        let n = answers.len();
        answers.dedup();
        assert_eq!(answers.len(), n, "{length}°: an answer given twice");
        ok_counts.push(ok.len());
    }
    // Measured: 10 and 2 windows ok (the 50° lines answer over frames 0-4
    // and 0-12 only).
    assert!(ok_counts[1] < ok_counts[0], "{ok_counts:?}");
}

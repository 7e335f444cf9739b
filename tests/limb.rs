//! The limb where it is invisible: a bright bead whose shaded side meets
//! the background's level before its limb (ambient × albedo as bright as
//! the floor), so that on that side the rays read the terminator, up to a
//! few pixels inside the limb, and the outline scatters past its limit.
//! The measurement drops those points (a one-sided trim of rays whose step
//! is faint or soft, on a plain background) and fits the outline to the
//! rest.

use spinbench::Renderer;
use spinbench::measure::planes::Image;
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

/// Per frame of trial `seed` of cell `cell`: (centre off, radius off), px,
/// or `None` where no sphere was found.
fn outlines(cell: usize, seed: u64) -> Vec<Option<(f64, f64)>> {
    let cfg = SweepConfig::from_toml(RIG).unwrap();
    let cell = cfg.cells().into_iter().find(|c| c.index == cell).unwrap();
    let look = Look::draw(&cfg.look, seed);
    let scene = trial_scene_with(&cfg, &cell, seed, &look).unwrap();
    let r = Renderer::new(&scene);
    (0..scene.camera.frames)
        .map(|i| {
            let c = detect(&Image::new(&r.frame(i)), &SphereOptions::default()).ok()?;
            let (t, _) = frame_truth(&scene, &r.camera, i);
            let o = t[0].outline.unwrap();
            let c = c.iter().min_by(|a, b| {
                (a.center - o.center)
                    .length()
                    .total_cmp(&(b.center - o.center).length())
            })?;
            Some(((c.center - o.center).length(), c.radius - o.semi_major))
        })
        .collect()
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

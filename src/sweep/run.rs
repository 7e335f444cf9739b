//! Running the sweep: seeded trials per cell through the real renderer and
//! the real measurement, compared with the truth.
//!
//! Takes a config and a cell, gives one [`Outcome`] per trial and method.
//! Each trial builds its own small scene (a frame just around the sphere, for
//! speed) with a random initial orientation and random sticker placement
//! drawn from (config seed, scene group, trial), traces the config's
//! longest window plus one frame once, exposes it at each noise level of
//! the group, and measures each window length's first frames with every
//! method. Failures are data: the outcome
//! records their name and the sweep carries on.

use std::fmt::Write as _;

use super::compare::{Compared, verify_frames};
use super::grid::{Cell, Mode, SweepConfig};
use super::look::Look;
use crate::measure::markers::Marker;
use crate::measure::{MeasureOptions, Method};
use crate::render::Renderer;
use crate::scene::{Scene, sub_seed};

/// One trial's result for one method.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Cell index.
    pub cell: usize,
    /// Trial number within the cell.
    pub trial: u32,
    /// The trial's seed.
    pub seed: u64,
    /// Method.
    pub method: Mode,
    /// Windows measured.
    pub windows: usize,
    /// Windows that gave ω.
    pub ok: usize,
    /// Median signed relative |ω| error over the ok windows.
    pub speed_error: Option<f64>,
    /// Median axis error over the ok windows, degrees.
    pub axis_error_deg: Option<f64>,
    /// Mean number of stickers (tracks) used by the ok windows.
    pub stickers_used: Option<f64>,
    /// The most frequent failure among the failed windows, if any.
    pub failure: Option<&'static str>,
    /// What the trial looked like.
    pub look: Look,
}

/// The scene of one trial: the cell's rig in the trial's look (drawn from
/// the config's `[look]` ranges with the trial's seed).
pub fn trial_scene(cfg: &SweepConfig, cell: &Cell, seed: u64) -> Result<Scene, String> {
    trial_scene_with(cfg, cell, seed, &Look::draw(&cfg.look, seed))
}

/// [`trial_scene`] in a given look.
pub fn trial_scene_with(
    cfg: &SweepConfig,
    cell: &Cell,
    seed: u64,
    look: &Look,
) -> Result<Scene, String> {
    trial_scene_frames(cfg, cell, seed, look, cfg.max_window() as u32 + 1)
}

/// The slow take of a trial's ball (the same ball, look and axis at
/// [`SweepConfig::learn_deg_per_frame`], [`SweepConfig::learn_frames`]
/// frames) that the `learned` mode learns its layout from.
pub fn slow_take(cfg: &SweepConfig, cell: &Cell, seed: u64, look: &Look) -> Result<Scene, String> {
    let slow = Cell {
        deg_per_frame: cfg.learn_deg_per_frame,
        ..*cell
    };
    trial_scene_frames(cfg, &slow, seed, look, cfg.learn_frames)
}

/// [`trial_scene_with`] over `frames` frames.
fn trial_scene_frames(
    cfg: &SweepConfig,
    cell: &Cell,
    seed: u64,
    look: &Look,
    frames: u32,
) -> Result<Scene, String> {
    let mm_per_px = 0.1;
    let diameter = 2.0 * cell.radius_px * mm_per_px;
    // A frame just around the sphere's path; it passes the centre mid-way.
    let (vu, vv) = (look.velocity_px[0], look.velocity_px[1]);
    let travel = frames as f64 * vu.hypot(vv);
    let size = (2.0 * cell.radius_px + 24.0 + travel).ceil() as i64;
    let half = 0.5 * (frames as f64 - 1.0);
    // (World y is up, image v down.)
    let start = [-vu * half * mm_per_px, vv * half * mm_per_px];
    let velocity = [vu * mm_per_px * cfg.fps, -vv * mm_per_px * cfg.fps];
    let c = |x: [f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", x[0], x[1], x[2]);
    // Motion blur: enough time samples (at most 3, for the sweep's time)
    // that the fastest surface point moves about a pixel between them.
    let blur_px =
        look.exposure_share * (cell.deg_per_frame.to_radians() * cell.radius_px + vu.hypot(vv));
    let time_samples = (blur_px.ceil() as i64).clamp(1, 3);
    let exposure = look.exposure_share / cfg.fps;
    let wall = if look.wall {
        format!(
            "[background.wall]\npoint_mm = [0, 0, {:.3}]\nnormal = [0, 0, 1]\ncolor = {:.3}\n\
             texture = \"grain\"\nscale_mm = {:.3}\n",
            -1.5 * diameter,
            (look.background + 0.3).min(0.9),
            0.08 * diameter
        )
    } else {
        String::new()
    };
    let text = format!(
        "seed = {seed}\n[camera]\nkind = \"orthographic\"\nwidth = {size}\nheight = {size}\nmm_per_px = {mm_per_px}\n\
         fps = {fps}\nframes = {frames}\nexposure_s = {exposure:.9}\n\
         [light]\nambient = {amb:.3}\n[[light.directional]]\ndirection = {light}\nintensity = {dir:.3}\n\
         [background]\ncolor = {bg:.3}\n{wall}\
         [[spheres]]\ndiameter_mm = {diameter}\nposition_mm = [{x:.4}, {y:.4}, 0]\n\
         velocity_mm_s = [{vx:.4}, {vy:.4}, 0]\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = {p}, azimuth_deg = {a}, deg_per_frame = {d} }}\n\
         [spheres.material]\nalbedo = {albedo}\nbump_deg = {bump:.3}\nbump_scale_deg = 15\n\
         [[spheres.stickers]]\ncount = {n}\nlayout = \"{placement}\"\ndiameter_mm = {sd}\ncolor = {mark}\n\
         {others}[sensor]\nsupersampling = 2\ntime_samples = {time_samples}\nread_noise_dn = {noise}\nseed = {seed}\n",
        fps = cfg.fps,
        amb = look.ambient,
        light = c(look.light),
        dir = 1.0 - look.ambient,
        bg = look.background,
        x = start[0],
        y = start[1],
        vx = velocity[0],
        vy = velocity[1],
        p = cell.polar_deg,
        a = cell.azimuth_deg,
        d = cell.deg_per_frame,
        albedo = c(look.sphere_rgb),
        bump = look.bump_deg,
        n = cell.sticker_count,
        sd = cell.sticker_size * diameter,
        mark = c(look.mark_rgb),
        noise = cell.noise_dn,
        placement = cfg.sticker_layout,
        others = neighbours(cell, look, diameter, start, velocity, cfg),
    );
    Scene::from_toml(&text, Some("trial")).map_err(|e| e.to_string())
}

/// The `[[spheres]]` of the trial's other beads: the measured bead's twins
/// (size, surface, marks, speed, translation) touching it or a little apart
/// at the look's angles, each spinning about its own axis.
fn neighbours(
    cell: &Cell,
    look: &Look,
    diameter: f64,
    start: [f64; 2],
    velocity: [f64; 2],
    cfg: &SweepConfig,
) -> String {
    let c = |x: [f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", x[0], x[1], x[2]);
    let mut out = String::new();
    for (angle, gap) in &look.neighbours {
        let (sin, cos) = angle.to_radians().sin_cos();
        let d = diameter * (1.0 + gap);
        let _ = write!(
            out,
            "[[spheres]]\ndiameter_mm = {diameter}\nposition_mm = [{:.4}, {:.4}, 0]\n\
             velocity_mm_s = [{:.4}, {:.4}, 0]\norientation = {{ random = true }}\n\
             spin = {{ polar_deg = {:.1}, azimuth_deg = {:.1}, deg_per_frame = {} }}\n\
             [spheres.material]\nalbedo = {}\nbump_deg = {:.3}\nbump_scale_deg = 15\n\
             [[spheres.stickers]]\ncount = {}\nlayout = \"{}\"\ndiameter_mm = {}\ncolor = {}\n",
            start[0] + d * cos,
            start[1] + d * sin,
            velocity[0],
            velocity[1],
            (angle * 7.0) % 90.0,
            (angle * 13.0) % 360.0,
            cell.deg_per_frame,
            c(look.sphere_rgb),
            look.bump_deg,
            cell.sticker_count,
            cfg.sticker_layout,
            cell.sticker_size * diameter,
            c(look.mark_rgb),
        );
    }
    out
}

/// Runs every trial of `cell` with every method (the same outcomes the
/// sweep gives it: the scene is its group's, see [`run_group`]).
pub fn run_cell(cfg: &SweepConfig, cell: &Cell) -> Vec<Outcome> {
    run_group(cfg, std::slice::from_ref(cell))
        .into_iter()
        .flat_map(|(_, o)| o)
        .collect()
}

/// Runs every trial of `cells`, which share one scene group
/// ([`Cell::scene`]): each trial's scene is traced once over the config's
/// longest window, exposed at each cell's noise level, and each cell
/// measures its window's frames with every method. Returns each cell's
/// outcomes, in the order given.
pub fn run_group(cfg: &SweepConfig, cells: &[Cell]) -> Vec<(Cell, Vec<Outcome>)> {
    let mut out: Vec<(Cell, Vec<Outcome>)> = cells.iter().map(|c| (*c, Vec::new())).collect();
    let Some(first) = cells.first() else {
        return out;
    };
    for trial in 0..cfg.trials {
        // 53 bits: a spreadsheet keeps the seed exact (a double's mantissa).
        let seed =
            sub_seed(cfg.seed, ((first.scene as u64) << 20) | trial as u64) & ((1 << 53) - 1);
        let look = Look::draw(&cfg.look, seed);
        let scene = match trial_scene_with(cfg, first, seed, &look) {
            Ok(s) => s,
            Err(_) => continue,
        };
        let renderer = Renderer::new(&scene);
        let radiance: Vec<Vec<[f32; 3]>> = (0..scene.camera.frames)
            .map(|i| renderer.radiance(i))
            .collect();
        let mut exposed: Vec<(f64, Vec<crate::frame::Frame>)> = Vec::new();
        for (cell, outcomes) in out.iter_mut() {
            if !exposed.iter().any(|(n, _)| *n == cell.noise_dn) {
                let mut sensor = scene.sensor.clone();
                sensor.read_noise_dn = cell.noise_dn;
                let frames = radiance
                    .iter()
                    .enumerate()
                    .map(|(i, r)| renderer.expose(&sensor, i as u32, r.clone()))
                    .collect();
                exposed.push((cell.noise_dn, frames));
            }
            let frames = &exposed
                .iter()
                .find(|(n, _)| *n == cell.noise_dn)
                .map(|(_, f)| f)
                .expect("exposed above");
            let frames = &frames[..(cell.window + 1).min(frames.len())];
            let trial = Trial {
                scene: &scene,
                renderer: &renderer,
                index: trial,
                seed,
                look: &look,
            };
            outcomes.extend(measure_trial(cfg, cell, &trial, frames));
        }
    }
    out
}

/// One trial's rendered scene.
struct Trial<'a> {
    scene: &'a Scene,
    renderer: &'a Renderer<'a>,
    index: u32,
    seed: u64,
    look: &'a Look,
}

/// Measures one trial's frames for `cell` with every method of the config:
/// the tracking methods in one measurement (every method on the same
/// tracks: tracking is predicted from the auto estimate, so the methods
/// differ only in the estimator, a bad estimate would otherwise also spoil
/// its method's sticker linking), the layout mode in another, and the
/// learned mode in a third after learning the layout from a slow take.
fn measure_trial(
    cfg: &SweepConfig,
    cell: &Cell,
    t: &Trial,
    frames: &[crate::frame::Frame],
) -> Vec<Outcome> {
    let modes = cfg.methods();
    let o = tracking_options(cfg, cell, &modes);
    let bead = bead_outline(t);
    let on_bead = |c: &Compared| match (c.result.center, bead) {
        (Some(m), Some((at, r))) => c.truth_sphere == Some(0) && (m - at).length() < r,
        _ => c.truth_sphere.is_none_or(|s| s == 0),
    };
    let mine = |c: Vec<Compared>| -> Vec<Compared> { c.into_iter().filter(on_bead).collect() };
    // (Only when some mode tracks: a layout-only config measures nothing
    // else.)
    let tracks = modes
        .iter()
        .any(|m| !matches!(m, Mode::Method(Method::Layout) | Mode::Learned));
    let compared = if tracks {
        mine(verify_frames(t.scene, t.renderer, frames, o.clone()).unwrap_or_default())
    } else {
        Vec::new()
    };
    // The layout modes: with the ball's layout as the renderer wrote it, or
    // as learned from a slow take; a top speed stated as
    // `layout_top_speed` x the truth.
    let with = |layout: crate::measure::layout::Layout| {
        let mut o = o.clone();
        o.also.clear();
        o.method = Method::Layout;
        o.layout = Some(layout.shared());
        o.max_speed_rad_s = Some(cfg.layout_top_speed * cell.deg_per_frame.to_radians() * cfg.fps);
        verify_frames(t.scene, t.renderer, frames, o)
            .map(mine)
            .unwrap_or_default()
    };
    let known = modes
        .contains(&Mode::Method(Method::Layout))
        .then(|| t.scene.spheres.first())
        .flatten()
        .and_then(|s| layout_of(s).ok())
        .map(with)
        .unwrap_or_default();
    let learned = modes
        .contains(&Mode::Learned)
        .then(|| learned_layout(cfg, cell, t).map(with));
    modes
        .iter()
        .map(|&mode| {
            let source = match mode {
                Mode::Method(Method::Layout) => &known,
                Mode::Learned => match &learned {
                    Some(Ok(c)) => c,
                    _ => return unlearned(cell, t, mode, frames.len()),
                },
                Mode::Method(_) => &compared,
            };
            // The method's own outcome for each window.
            let view: Vec<Compared> = source
                .iter()
                .map(|c| {
                    let mut c = c.clone();
                    if let Some((_, r)) = c.result.also.iter().find(|(m, _)| mode == *m) {
                        c.result.outcome = r.clone();
                    }
                    super::compare::score(c)
                })
                .collect();
            let mut o = summarize(cell, t.index, t.seed, mode, &view);
            o.look = t.look.clone();
            o
        })
        .collect()
}

/// The options the tracking methods of `modes` are measured with: `auto`,
/// every other tracking method on its tracks.
fn tracking_options(cfg: &SweepConfig, cell: &Cell, modes: &[Mode]) -> MeasureOptions {
    let mut o = MeasureOptions::new(cfg.fps);
    o.window = cell.window;
    o.method = Method::Auto;
    o.also = modes
        .iter()
        .filter_map(|m| match m {
            Mode::Method(Method::Layout) | Mode::Learned => None,
            Mode::Method(m) => Some(*m),
        })
        .collect();
    // What a user would say of marks they did not name: nothing (auto).
    o.stickers.markers = vec![Marker::Auto];
    o
}

/// The measured bead's outline in the first frame (centre, radius px)
/// when it has neighbours, `None` when it is alone. Only its windows count:
/// its neighbours are clutter, and so is a circle found off the bead
/// (centred farther from its centre than its radius; the bead moves at
/// most a few pixels over a window).
fn bead_outline(t: &Trial) -> Option<(glam::DVec2, f64)> {
    if t.look.neighbours.is_empty() {
        return None;
    }
    let (first, _) = crate::truth::frame_truth(t.scene, &t.renderer.camera, 0);
    first
        .first()
        .and_then(|b| Some((b.projected_center_px?, b.radius_px()?)))
}

/// A ball's known marker layout, as the renderer writes it
/// ([`crate::sequence::markers_of`]).
///
/// # Errors
/// A message for a ball with fewer than 3 stickers.
pub fn layout_of(sphere: &crate::scene::Sphere) -> Result<crate::measure::layout::Layout, String> {
    crate::measure::layout::Layout::new(crate::sequence::markers_of(sphere))
}

/// The layout learned from the trial ball's slow take ([`slow_take`]),
/// drawn alone (a ball turning slowly before the fast part), measured and
/// learned as `spinbench layout` does.
fn learned_layout(
    cfg: &SweepConfig,
    cell: &Cell,
    t: &Trial,
) -> Result<crate::measure::layout::Layout, String> {
    let look = Look {
        neighbours: Vec::new(),
        ..t.look.clone()
    };
    let scene = slow_take(cfg, cell, t.seed, &look)?;
    let renderer = Renderer::new(&scene);
    let mut o = MeasureOptions::new(cfg.fps);
    o.stickers.markers = vec![Marker::Auto];
    o.sightings = true;
    let mut m = crate::measure::Measurer::new(o).map_err(|e| e.to_string())?;
    for i in 0..scene.camera.frames {
        m.push(&renderer.frame(i)).map_err(|e| e.to_string())?;
    }
    let (_, rows, _) = crate::measure::layout::learn::busiest(m.take_sightings())
        .ok_or("no sphere in the slow take")?;
    Ok(crate::measure::layout::learn::learn(&rows)?.layout)
}

/// The outcome of a trial whose layout could not be learned: every window
/// of its frames refused as `layout_unmatched`.
fn unlearned(cell: &Cell, t: &Trial, mode: Mode, frames: usize) -> Outcome {
    let windows = (frames + 1).saturating_sub(cell.window);
    Outcome {
        cell: cell.index,
        trial: t.index,
        seed: t.seed,
        method: mode,
        windows,
        ok: 0,
        speed_error: None,
        axis_error_deg: None,
        stickers_used: None,
        failure: Some(
            crate::measure::Failure::LayoutUnmatched {
                oriented: 0,
                frames: cell.window,
            }
            .name(),
        ),
        look: t.look.clone(),
    }
}

fn summarize(cell: &Cell, trial: u32, seed: u64, method: Mode, compared: &[Compared]) -> Outcome {
    let speed: Vec<f64> = compared.iter().filter_map(|c| c.speed_error).collect();
    let axis: Vec<f64> = compared
        .iter()
        .filter_map(|c| c.axis_error.map(f64::to_degrees))
        .collect();
    let used: Vec<f64> = compared
        .iter()
        .filter_map(|c| c.result.outcome.as_ref().ok().map(|e| e.stickers as f64))
        .collect();
    let fails = super::compare::failure_counts(compared);
    Outcome {
        cell: cell.index,
        trial,
        seed,
        method,
        windows: compared.len(),
        ok: speed.len(),
        speed_error: super::compare::median(&speed),
        axis_error_deg: super::compare::median(&axis),
        stickers_used: (!used.is_empty()).then(|| used.iter().sum::<f64>() / used.len() as f64),
        failure: fails.iter().max_by_key(|(_, c)| *c).map(|(n, _)| *n),
        look: Look::fixed(),
    }
}

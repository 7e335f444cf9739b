//! Running the sweep: seeded trials per cell through the real renderer and
//! the real measurement, compared with the truth.
//!
//! Takes a config and a cell, gives one [`Outcome`] per trial and method.
//! Each trial builds its own small scene (a frame just around the sphere, for
//! speed) with a random initial orientation and random sticker placement
//! drawn from (config seed, cell, trial), renders `window + 1` frames once
//! (two windows),
//! and measures them with every method. Failures are data: the outcome
//! records their name and the sweep carries on.

use super::compare::{Compared, verify_frames};
use super::grid::{Cell, SweepConfig};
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
    pub method: Method,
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
}

/// The scene of one trial.
pub fn trial_scene(cfg: &SweepConfig, cell: &Cell, seed: u64) -> Result<Scene, String> {
    let mm_per_px = 0.1;
    let diameter = 2.0 * cell.radius_px * mm_per_px;
    let size = (2.0 * cell.radius_px + 24.0).ceil() as i64;
    let frames = cell.window + 1;
    let text = format!(
        "seed = {seed}\n[camera]\nkind = \"orthographic\"\nwidth = {size}\nheight = {size}\nmm_per_px = {mm_per_px}\n\
         fps = {fps}\nframes = {frames}\n\
         [[spheres]]\ndiameter_mm = {diameter}\norientation = {{ random = true }}\n\
         spin = {{ polar_deg = {p}, azimuth_deg = {a}, deg_per_frame = {d} }}\n\
         [spheres.material]\nalbedo = 0.9\n\
         [[spheres.stickers]]\ncount = {n}\nlayout = \"random\"\ndiameter_mm = {sd}\ncolor = [0.08, 0.62, 0.12]\n\
         [sensor]\nsupersampling = 2\nread_noise_dn = {noise}\nseed = {seed}\n",
        fps = cfg.fps,
        p = cell.polar_deg,
        a = cell.azimuth_deg,
        d = cell.deg_per_frame,
        n = cell.sticker_count,
        sd = cell.sticker_size * diameter,
        noise = cell.noise_dn,
    );
    Scene::from_toml(&text, Some("trial")).map_err(|e| e.to_string())
}

/// Runs every trial of `cell` with every method.
pub fn run_cell(cfg: &SweepConfig, cell: &Cell) -> Vec<Outcome> {
    let methods = cfg.methods();
    let mut out = Vec::new();
    for trial in 0..cfg.trials {
        let seed = sub_seed(cfg.seed, ((cell.index as u64) << 20) | trial as u64);
        let scene = match trial_scene(cfg, cell, seed) {
            Ok(s) => s,
            Err(_) => continue,
        };
        let renderer = Renderer::new(&scene);
        let frames: Vec<_> = (0..scene.camera.frames)
            .map(|i| renderer.frame(i))
            .collect();
        // One measurement, every method on the same tracks. Tracking is
        // predicted from the auto estimate, so the methods differ only in
        // the estimator (a bad estimate would otherwise also spoil its
        // method's sticker linking).
        let mut o = MeasureOptions::new(cfg.fps);
        o.window = cell.window;
        o.method = Method::Auto;
        o.also = methods.clone();
        o.stickers.markers = vec![Marker::Color([20.0, 158.0, 31.0])];
        let compared = verify_frames(&scene, &renderer, &frames, o).unwrap_or_default();
        for &method in &methods {
            // The method's own outcome for each window.
            let view: Vec<Compared> = compared
                .iter()
                .map(|c| {
                    let mut c = c.clone();
                    if let Some((_, r)) = c.result.also.iter().find(|(m, _)| *m == method) {
                        c.result.outcome = r.clone();
                    }
                    super::compare::score(c)
                })
                .collect();
            out.push(summarize(cell, trial, seed, method, &view));
        }
    }
    out
}

fn summarize(cell: &Cell, trial: u32, seed: u64, method: Method, compared: &[Compared]) -> Outcome {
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
    }
}

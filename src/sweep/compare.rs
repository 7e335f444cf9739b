//! Comparing measurements with ground truth: the only place the two meet.
//!
//! Takes a scene, renders it in memory, measures the frames and pairs each
//! window's result with the truth at the window's middle time; gives per
//! window errors and per sphere summaries.

use glam::DVec3;

use crate::geom::angle_between;
use crate::measure::{MeasureError, MeasureOptions, Measurer, WindowResult};
use crate::render::Renderer;
use crate::scene::Scene;
use crate::truth::sphere_truth;

/// One measured window beside its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    /// The measurement.
    pub result: WindowResult,
    /// Index of the scene sphere it was matched to (nearest image centre).
    pub truth_sphere: Option<usize>,
    /// True ω at the window's middle, rad/s, camera frame.
    pub truth_omega: Option<DVec3>,
    /// Relative |ω| error, signed: (|ω_m| − |ω_t|) / |ω_t|.
    pub speed_error: Option<f64>,
    /// Angle between measured and true ω, rad.
    pub axis_error: Option<f64>,
}

/// Renders `scene`, measures it with `opts`, and compares every window.
/// `progress(done, total)` is called after each frame.
///
/// # Errors
/// [`MeasureError`] from the measurement's options.
pub fn verify(
    scene: &Scene,
    opts: MeasureOptions,
    mut progress: impl FnMut(u32, u32),
) -> Result<Vec<Compared>, MeasureError> {
    let renderer = Renderer::new(scene);
    let mut m = Measurer::new(opts)?;
    let mut results = Vec::new();
    let n = scene.camera.frames;
    for i in 0..n {
        if scene.camera.is_written(i) {
            results.extend(m.push(&renderer.frame(i))?);
        }
        progress(i + 1, n);
    }
    results.extend(m.finish());
    Ok(pair(scene, &renderer, results))
}

/// Like [`verify`] on frames already rendered (the sweep renders once and
/// measures with every method).
///
/// # Errors
/// [`MeasureError`] from the measurement's options.
pub fn verify_frames(
    scene: &Scene,
    renderer: &Renderer,
    frames: &[crate::frame::Frame],
    opts: MeasureOptions,
) -> Result<Vec<Compared>, MeasureError> {
    let mut m = Measurer::new(opts)?;
    let mut results = Vec::new();
    for f in frames {
        results.extend(m.push(f)?);
    }
    results.extend(m.finish());
    Ok(pair(scene, renderer, results))
}

/// Pairs each window result with the truth at its middle.
fn pair(scene: &Scene, renderer: &Renderer, results: Vec<WindowResult>) -> Vec<Compared> {
    let n = scene.camera.frames;
    results
        .into_iter()
        .map(|r| {
            let mid = (r.frame_start + r.frame_end) / 2;
            let truth = sphere_truth(scene, &renderer.camera, mid.min(n - 1));
            let k = r.center.and_then(|c| {
                truth
                    .iter()
                    .filter_map(|t| t.outline.map(|o| ((o.center - c).length(), t.sphere)))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|x| x.1)
            });
            score(Compared {
                truth_omega: k.map(|k| {
                    let t_mid = 0.5
                        * (scene.camera.frame_time_s(r.frame_start)
                            + scene.camera.frame_time_s(r.frame_end));
                    scene.omega_camera(k, t_mid)
                }),
                result: r,
                truth_sphere: k,
                speed_error: None,
                axis_error: None,
            })
        })
        .collect()
}

/// Fills in the errors of a pairing from its outcome and truth.
pub fn score(mut c: Compared) -> Compared {
    (c.speed_error, c.axis_error) = match (&c.result.outcome, c.truth_omega) {
        (Ok(e), Some(w)) if w.length() > 0.0 => (
            Some((e.omega.length() - w.length()) / w.length()),
            Some(angle_between(e.omega, w)),
        ),
        _ => (None, None),
    };
    c
}

/// How many windows failed with each failure mode, in order of first
/// appearance.
pub fn failure_counts(compared: &[Compared]) -> Vec<(&'static str, usize)> {
    let mut fails: Vec<(&'static str, usize)> = Vec::new();
    for c in compared {
        if let Err(f) = &c.result.outcome {
            match fails.iter_mut().find(|(n, _)| *n == f.name()) {
                Some(x) => x.1 += 1,
                None => fails.push((f.name(), 1)),
            }
        }
    }
    fails
}

/// Median of a non-empty slice (NaN-free), or `None`.
pub fn median(xs: &[f64]) -> Option<f64> {
    quantile(xs, 0.5)
}

/// The q-quantile (0–1, linear interpolation) of a slice, or `None` if empty.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    Some(if i + 1 < v.len() {
        v[i] * (1.0 - f) + v[i + 1] * f
    } else {
        v[i]
    })
}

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
    /// The image radius of that sphere at the window's middle frame (its
    /// outline's equal-area radius), px.
    pub truth_radius_px: Option<f64>,
    /// Relative |ω| error, signed: (|ω_m| − |ω_t|) / |ω_t|.
    pub speed_error: Option<f64>,
    /// Angle between measured and true ω, rad.
    pub axis_error: Option<f64>,
}

/// One row of `verify --out joined.csv`: a measured window (the columns of
/// `spinbench measure`) beside the truth of the scene sphere it was
/// matched to by image position, and the errors.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JoinedRow {
    /// The measurement's sphere id (detection order).
    pub sphere: Option<usize>,
    /// The scene sphere it lies on (nearest image centre; its `truth.csv`
    /// `sphere`).
    pub truth_sphere: Option<usize>,
    /// First frame of the window.
    pub frame_start: u32,
    /// Last frame of the window.
    pub frame_end: u32,
    /// Middle frame.
    pub frame_mid: u32,
    /// Middle of the window's frame times, s.
    pub time_mid_s: f64,
    /// Measured ω, rad/s, camera frame: the x component.
    pub omega_x: Option<f64>,
    /// Measured ω, rad/s, camera frame: the y component.
    pub omega_y: Option<f64>,
    /// Measured ω, rad/s, camera frame: the z component.
    pub omega_z: Option<f64>,
    /// Measured |ω|, rad/s.
    pub omega_rad_s: Option<f64>,
    /// Measured |ω|, rpm.
    pub omega_rpm: Option<f64>,
    /// True ω over the window (at its middle), rad/s, camera frame: the x component.
    pub truth_omega_x: Option<f64>,
    /// True ω over the window (at its middle), rad/s, camera frame: the y component.
    pub truth_omega_y: Option<f64>,
    /// True ω over the window (at its middle), rad/s, camera frame: the z component.
    pub truth_omega_z: Option<f64>,
    /// True |ω|, rad/s.
    pub truth_omega_rad_s: Option<f64>,
    /// True |ω|, rpm.
    pub truth_omega_rpm: Option<f64>,
    /// Signed relative |ω| error: (measured − true) / true.
    pub omega_err: Option<f64>,
    /// Angle between measured and true ω, degrees.
    pub axis_err_deg: Option<f64>,
    /// `ok` or the failure's name.
    pub status: String,
    /// The failure in words.
    pub detail: String,
}

impl Compared {
    /// The window as a [`JoinedRow`].
    pub fn joined(&self) -> JoinedRow {
        let m = self.result.row();
        let t = self.truth_omega;
        let r9 = |x: f64| (x * 1e9).round() / 1e9;
        JoinedRow {
            sphere: m.sphere,
            truth_sphere: self.truth_sphere,
            frame_start: m.frame_start,
            frame_end: m.frame_end,
            frame_mid: m.frame_mid,
            time_mid_s: m.time_mid_s,
            omega_x: m.omega_x,
            omega_y: m.omega_y,
            omega_z: m.omega_z,
            omega_rad_s: m.omega_rad_s,
            omega_rpm: m.omega_rpm,
            truth_omega_x: t.map(|w| r9(w.x)),
            truth_omega_y: t.map(|w| r9(w.y)),
            truth_omega_z: t.map(|w| r9(w.z)),
            truth_omega_rad_s: t.map(|w| r9(w.length())),
            truth_omega_rpm: t.map(|w| r9(w.length() * 60.0 / std::f64::consts::TAU)),
            omega_err: self.speed_error.map(r9),
            axis_err_deg: self.axis_error.map(|a| r9(a.to_degrees())),
            status: m.status,
            detail: m.detail,
        }
    }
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
pub(crate) fn verify_frames(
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
            let nearest = r.center.and_then(|c| {
                truth
                    .iter()
                    .filter_map(|t| t.outline.map(|o| ((o.center - c).length(), t)))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|x| x.1)
            });
            let k = nearest.map(|t| t.sphere);
            score(Compared {
                truth_omega: k.map(|k| {
                    let t_mid = 0.5
                        * (scene.camera.frame_time_s(r.frame_start)
                            + scene.camera.frame_time_s(r.frame_end));
                    scene.omega_camera(k, t_mid)
                }),
                truth_radius_px: nearest.and_then(|t| t.radius_px()),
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

/// The status of an answer whose 95 % interval reaches past the
/// tolerance (see [`crate::measure::WindowResult::uncertain`]), counted
/// with the failures.
pub const UNCERTAIN: &str = "uncertain";

/// How many windows failed with each failure mode (and how many were
/// `uncertain`), in order of first appearance.
pub(crate) fn failure_counts(compared: &[Compared]) -> Vec<(&'static str, usize)> {
    let mut fails: Vec<(&'static str, usize)> = Vec::new();
    for c in compared {
        let name = match &c.result.outcome {
            Err(f) => f.name(),
            Ok(_) if c.result.uncertain => UNCERTAIN,
            Ok(_) => continue,
        };
        match fails.iter_mut().find(|(n, _)| *n == name) {
            Some(x) => x.1 += 1,
            None => fails.push((name, 1)),
        }
    }
    fails
}

pub use crate::stats::{median, quantile};

//! What a window yields: ω with its numbers, or a failure; and one row of
//! the output table.

use glam::{DVec2, DVec3};

use super::sphere::Circle;
use super::stickers::Blob;
use super::{Failure, Method};

/// A successful window estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Angular velocity, rad/s, camera frame.
    pub omega: DVec3,
    /// Stickers (tracks) used.
    pub stickers: usize,
    /// RMS misfit of the sticker positions about the fitted rotation, as an
    /// arc on the unit sphere (rad, i.e. sphere radii).
    pub residual: f64,
    /// The estimator that produced it (for `auto`, the one chosen).
    pub method: Method,
}

/// One sphere's result for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowResult {
    /// Sphere id, stable across frames; `None` when no sphere was found at all.
    pub sphere: Option<usize>,
    /// First frame index of the window.
    pub frame_start: u32,
    /// Last frame index of the window.
    pub frame_end: u32,
    /// Middle of the window, s.
    pub time_s: f64,
    /// Mean detected centre over the window, pixels.
    pub center: Option<DVec2>,
    /// Mean detected radius, pixels.
    pub radius: Option<f64>,
    /// ω or why not.
    pub outcome: Result<Estimate, Failure>,
    /// The outcomes of [`MeasureOptions::also`]'s methods on the same tracks.
    pub also: Vec<(Method, Result<Estimate, Failure>)>,
}

/// CSV header of `spinbench measure` (column names shared with `truth.csv`).
pub const CSV_HEADER: &str = "sphere,frame_start,frame_end,time_s,center_x_px,center_y_px,radius_px,omega_x,omega_y,omega_z,omega_rad_s,stickers,residual,status,detail";

impl WindowResult {
    /// One CSV row (no newline); ω fields empty on failure, whose `detail`
    /// says why with its numbers.
    pub fn csv_row(&self) -> String {
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
        let head = format!(
            "{},{},{},{:.9},{},{},{}",
            self.sphere.map(|s| s.to_string()).unwrap_or_default(),
            self.frame_start,
            self.frame_end,
            self.time_s,
            opt(self.center.map(|c| c.x)),
            opt(self.center.map(|c| c.y)),
            opt(self.radius),
        );
        match &self.outcome {
            Ok(e) => format!(
                "{head},{:.9},{:.9},{:.9},{:.9},{},{:.6e},ok,",
                e.omega.x,
                e.omega.y,
                e.omega.z,
                e.omega.length(),
                e.stickers,
                e.residual
            ),
            // The failure's numbers in words (quoted: they hold commas).
            Err(f) => format!(
                "{head},,,,,,,{},\"{}\"",
                f.name(),
                f.to_string().replace('"', "\"\"")
            ),
        }
    }
}

/// One sphere as seen in the latest frame (see [`Measurer::latest`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SphereView {
    /// Sphere id.
    pub id: usize,
    /// Detected circle.
    pub circle: Circle,
    /// Stickers: (track id, blob).
    pub stickers: Vec<(usize, Blob)>,
    /// Latest ω estimate (rad/s, camera frame), if any window succeeded.
    pub omega: Option<DVec3>,
}

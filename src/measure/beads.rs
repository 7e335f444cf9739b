//! What a granular physicist reads next to ω (our addition; #25): each
//! bead over the whole recording, as one row. Fed the frames' spheres and
//! the windows as they are made, it keeps per bead a few sums and the
//! windows' values for their medians (exactly up to 4096 windows, in a
//! sketch of 0.05 % accuracy beyond: see [`Quantiles`], so its memory is
//! flat in the recording's length), and gives the bead table:
//!
//! - frames seen, the first and last frame;
//! - windows made and windows `ok`, and what the others failed as;
//! - the median |ω| of its `ok` windows and their spread (half the
//!   interquartile range);
//! - its radius (median of its windows' radii) and translational speed
//!   (median of its windows' centre speeds), in pixels and, given the
//!   scale, in millimetres;
//! - the rolling ratio `|ω| R / |v|` (1 for a bead rolling without slip
//!   on a wall in the image plane; the centre's speed is the image-plane
//!   part of its velocity), median over its `ok` windows.

use std::collections::BTreeMap;

use serde::Serialize;

use super::WindowResult;
use crate::stats::Quantiles;

/// Header of the bead table (what a table of no bead is written as).
pub const BEADS_HEADER: &str = "sphere,first_frame,last_frame,frames_seen,windows,windows_ok,omega_rad_s,omega_spread_rad_s,radius_px,speed_px_s,speed_mm_s,rolling_ratio,failures";

/// One bead over the recording: a row of the bead table (`measure
/// --beads`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeadRow {
    /// Sphere id, as in the window rows.
    pub sphere: usize,
    /// First frame it was found in.
    pub first_frame: u32,
    /// Last frame it was found in.
    pub last_frame: u32,
    /// Frames it was found in.
    pub frames_seen: usize,
    /// Windows made of it.
    pub windows: usize,
    /// Windows with status `ok`.
    pub windows_ok: usize,
    /// Median |ω| of its `ok` windows, rad/s (empty with none).
    pub omega_rad_s: Option<f64>,
    /// Half the interquartile range of those, rad/s.
    pub omega_spread_rad_s: Option<f64>,
    /// Median radius of its windows, pixels.
    pub radius_px: Option<f64>,
    /// Median speed of its centre over its windows, pixels per second.
    pub speed_px_s: Option<f64>,
    /// The same in millimetres per second (given the scale).
    pub speed_mm_s: Option<f64>,
    /// Median `|ω| R / |v|` over its `ok` windows (each with its own
    /// radius and centre speed).
    pub rolling_ratio: Option<f64>,
    /// Why its other windows gave no `ok`: each failure name with its
    /// count, most common first (`no_markers:20` for a bead whose stickers
    /// were never seen).
    pub failures: String,
}

/// The bead table being gathered.
#[derive(Debug, Clone, Default)]
pub struct BeadTable {
    beads: BTreeMap<usize, Bead>,
    mm_per_px: Option<f64>,
}

#[derive(Debug, Clone, Default)]
struct Bead {
    first: Option<u32>,
    last: u32,
    frames: usize,
    windows: usize,
    ok: usize,
    omega: Quantiles,
    radius: Quantiles,
    speed: Quantiles,
    rolling: Quantiles,
    failures: BTreeMap<&'static str, usize>,
}

impl BeadTable {
    /// An empty table; speeds also in mm/s when `mm_per_px` is given.
    pub fn new(mm_per_px: Option<f64>) -> BeadTable {
        BeadTable {
            beads: BTreeMap::new(),
            mm_per_px,
        }
    }

    /// Frame `index` found the spheres `ids`.
    pub fn add_frame(&mut self, index: u32, ids: impl IntoIterator<Item = usize>) {
        for id in ids {
            let b = self.beads.entry(id).or_default();
            b.first.get_or_insert(index);
            b.last = b.last.max(index);
            b.frames += 1;
        }
    }

    /// One window as written.
    pub fn add_window(&mut self, w: &WindowResult) {
        let Some(id) = w.sphere else { return };
        let b = self.beads.entry(id).or_default();
        b.windows += 1;
        if let Some(r) = w.radius {
            b.radius.push(r);
        }
        let speed = w.velocity.map(|v| v.length());
        if let Some(v) = speed {
            b.speed.push(v);
        }
        match (&w.outcome, w.uncertain) {
            (Ok(e), false) => {
                let wl = e.omega.length();
                b.ok += 1;
                b.omega.push(wl);
                if let (Some(r), Some(v)) = (w.radius, speed.filter(|v| *v > 0.0)) {
                    b.rolling.push(wl * r / v);
                }
            }
            (Ok(_), true) => *b.failures.entry("uncertain").or_default() += 1,
            (Err(f), _) => *b.failures.entry(f.name()).or_default() += 1,
        }
    }

    /// The table, one row per bead in id order.
    pub fn rows(&self) -> Vec<BeadRow> {
        let r6 = |x: f64| (x * 1e6).round() / 1e6;
        (self.beads.iter())
            .map(|(&sphere, b)| {
                let speed = b.speed.median();
                let mut failures: Vec<(&str, usize)> =
                    b.failures.iter().map(|(k, v)| (*k, *v)).collect();
                failures.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
                BeadRow {
                    sphere,
                    first_frame: b.first.unwrap_or(0),
                    last_frame: b.last,
                    frames_seen: b.frames,
                    windows: b.windows,
                    windows_ok: b.ok,
                    omega_rad_s: b.omega.median().map(r6),
                    omega_spread_rad_s: (b.omega.quantile(0.75))
                        .zip(b.omega.quantile(0.25))
                        .map(|(hi, lo)| r6((hi - lo) / 2.0)),
                    radius_px: b.radius.median().map(r6),
                    speed_px_s: speed.map(r6),
                    speed_mm_s: speed.zip(self.mm_per_px).map(|(v, s)| r6(v * s)),
                    rolling_ratio: b.rolling.median().map(r6),
                    failures: (failures.iter())
                        .map(|(k, v)| format!("{k}:{v}"))
                        .collect::<Vec<_>>()
                        .join(" "),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::{BEADS_HEADER, BeadTable};

    /// The header is the row struct's: a table of one bead written with
    /// the csv crate starts with it.
    #[test]
    fn the_header_is_the_rows_struct() {
        let mut t = BeadTable::new(None);
        t.add_frame(3, [0]);
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in t.rows() {
            w.serialize(r).unwrap();
        }
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next(), Some(BEADS_HEADER));
        assert_eq!(text.lines().nth(1), Some("0,3,3,1,0,0,,,,,,,"));
    }
}

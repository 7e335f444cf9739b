//! `cells.csv` as a typed table: one [`CellRow`] per cell and method,
//! written and read with the `csv` crate (the struct is the header), so
//! the sweep, `merge`, `advise` and the report share one definition.

use serde::{Deserialize, Serialize};

use super::grid::Cell;

/// One row of `cells.csv`: a cell of the grid, one method, and how its
/// trials went. Rates are fractions (0–1) with their 95 % Wilson
/// intervals; errors are relative (|ω| error / |ω| true) or degrees; empty
/// where no trial answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    /// Cell index in the grid.
    pub cell: usize,
    /// Rotation axis angle from the optical axis, degrees.
    pub polar_deg: f64,
    /// Rotation axis azimuth in the image plane, degrees.
    pub azimuth_deg: f64,
    /// Speed, degrees per frame.
    pub deg_per_frame: f64,
    /// Speed, rad/s at the config's fps.
    pub omega_rad_s: f64,
    /// Speed, revolutions per minute at the config's fps.
    pub omega_rpm: f64,
    /// Stickers per sphere.
    pub sticker_count: u32,
    /// Sticker diameter / sphere diameter.
    pub sticker_size: f64,
    /// Read noise σ, 8-bit DN.
    pub noise_dn: f64,
    /// Sphere radius, pixels.
    pub radius_px: f64,
    /// Window length, frames.
    pub window: usize,
    /// Method.
    pub method: String,
    /// Trials run.
    pub trials: usize,
    /// Trials answered (most windows gave ω).
    pub answered_rate: f64,
    /// Lower end of its 95 % Wilson interval.
    pub answered_lo: f64,
    /// Upper end.
    pub answered_hi: f64,
    /// Trials answered within the sweep's tolerance.
    pub correct_rate: f64,
    /// Lower end of its 95 % Wilson interval.
    pub correct_lo: f64,
    /// Upper end.
    pub correct_hi: f64,
    /// Trials answered `ok` but off by more than 10 % or 10°.
    pub wrong_rate: f64,
    /// Lower end of its 95 % Wilson interval.
    pub wrong_lo: f64,
    /// Upper end.
    pub wrong_hi: f64,
    /// Median relative |ω| error of the answered trials.
    pub omega_err_median: Option<f64>,
    /// 90th percentile of the same.
    pub omega_err_p90: Option<f64>,
    /// Mean signed relative |ω| error (systematic part).
    pub omega_bias: Option<f64>,
    /// Standard deviation of the signed relative error (random part).
    pub omega_random: Option<f64>,
    /// Median axis error, degrees.
    pub axis_err_median_deg: Option<f64>,
    /// 90th percentile of the axis error, degrees.
    pub axis_err_p90_deg: Option<f64>,
    /// Mean stickers (tracks) used by the answered trials.
    pub stickers_used: Option<f64>,
    /// Coverage of the nominal 95 % |ω| interval: of the answered trials'
    /// windows with standard errors, the share (averaged over trials) whose
    /// true |ω| lies within ±1.96 standard errors.
    pub omega_covered: Option<f64>,
    /// The same for the axis's 95 % cone.
    pub axis_covered: Option<f64>,
    /// The commonest failure of the unanswered trials (empty: none).
    pub dominant_failure: String,
    /// Unanswered trials by failure (see [`crate::measure::Failure`]).
    pub n_sphere_not_found: usize,
    /// ″
    pub n_too_few_sticker_pixels: usize,
    /// ″
    pub n_sticker_at_limb: usize,
    /// ″
    pub n_track_ambiguous: usize,
    /// ″
    pub n_too_few_frames: usize,
    /// ″
    pub n_degenerate_fit: usize,
    /// ″
    pub n_axis_in_image_plane: usize,
    /// ″
    pub n_no_markers: usize,
    /// ″
    pub n_layout_unmatched: usize,
    /// Trials whose scene the validator refused (see
    /// [`super::trial_scene::SCENE_INVALID`]); absent in older tables.
    #[serde(default)]
    pub n_scene_invalid: usize,
    /// Trials whose windows were mostly `uncertain` (answers whose 95 %
    /// interval reaches past the tolerance); absent in older tables.
    #[serde(default)]
    pub n_uncertain: usize,
}

impl CellRow {
    /// The cell's columns, metrics empty (zero), for `method`.
    pub(crate) fn of_cell(cell: &Cell, fps: f64, method: &str) -> CellRow {
        CellRow {
            cell: cell.index,
            polar_deg: cell.polar_deg,
            azimuth_deg: cell.azimuth_deg,
            deg_per_frame: cell.deg_per_frame,
            omega_rad_s: round6(cell.deg_per_frame.to_radians() * fps),
            omega_rpm: round6(cell.deg_per_frame / 360.0 * fps * 60.0),
            sticker_count: cell.sticker_count,
            sticker_size: cell.sticker_size,
            noise_dn: cell.noise_dn,
            radius_px: cell.radius_px,
            window: cell.window,
            method: method.to_string(),
            trials: 0,
            answered_rate: 0.0,
            answered_lo: 0.0,
            answered_hi: 1.0,
            correct_rate: 0.0,
            correct_lo: 0.0,
            correct_hi: 1.0,
            wrong_rate: 0.0,
            wrong_lo: 0.0,
            wrong_hi: 1.0,
            omega_covered: None,
            axis_covered: None,
            omega_err_median: None,
            omega_err_p90: None,
            omega_bias: None,
            omega_random: None,
            axis_err_median_deg: None,
            axis_err_p90_deg: None,
            stickers_used: None,
            dominant_failure: String::new(),
            n_sphere_not_found: 0,
            n_too_few_sticker_pixels: 0,
            n_sticker_at_limb: 0,
            n_track_ambiguous: 0,
            n_too_few_frames: 0,
            n_degenerate_fit: 0,
            n_axis_in_image_plane: 0,
            n_no_markers: 0,
            n_layout_unmatched: 0,
            n_scene_invalid: 0,
            n_uncertain: 0,
        }
    }

    /// The failure counts with their names, in [`super::aggregate::FAILURES`] order.
    pub(crate) fn failure_counts(&self) -> [(&'static str, usize); 11] {
        [
            ("sphere_not_found", self.n_sphere_not_found),
            ("too_few_sticker_pixels", self.n_too_few_sticker_pixels),
            ("sticker_at_limb", self.n_sticker_at_limb),
            ("track_ambiguous", self.n_track_ambiguous),
            ("too_few_frames", self.n_too_few_frames),
            ("degenerate_fit", self.n_degenerate_fit),
            ("axis_in_image_plane", self.n_axis_in_image_plane),
            ("no_markers", self.n_no_markers),
            ("layout_unmatched", self.n_layout_unmatched),
            ("scene_invalid", self.n_scene_invalid),
            ("uncertain", self.n_uncertain),
        ]
    }

    /// Sets the count of failure `name` (unknown names are ignored).
    pub(crate) fn set_failure_count(&mut self, name: &str, n: usize) {
        let slot = match name {
            "sphere_not_found" => &mut self.n_sphere_not_found,
            "too_few_sticker_pixels" => &mut self.n_too_few_sticker_pixels,
            "sticker_at_limb" => &mut self.n_sticker_at_limb,
            "track_ambiguous" => &mut self.n_track_ambiguous,
            "too_few_frames" => &mut self.n_too_few_frames,
            "degenerate_fit" => &mut self.n_degenerate_fit,
            "axis_in_image_plane" => &mut self.n_axis_in_image_plane,
            "no_markers" => &mut self.n_no_markers,
            "layout_unmatched" => &mut self.n_layout_unmatched,
            "scene_invalid" => &mut self.n_scene_invalid,
            "uncertain" => &mut self.n_uncertain,
            _ => return,
        };
        *slot = n;
    }
}

/// One row of `trials.csv`: a trial of a cell with one method, and the
/// look it was drawn in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TrialRow {
    /// Cell index.
    pub cell: usize,
    /// Rotation axis angle from the optical axis, degrees.
    pub polar_deg: f64,
    /// Axis azimuth, degrees.
    pub azimuth_deg: f64,
    /// Speed, degrees per frame.
    pub deg_per_frame: f64,
    /// Speed, rad/s.
    pub omega_rad_s: f64,
    /// Speed, rpm.
    pub omega_rpm: f64,
    /// Stickers per sphere.
    pub sticker_count: u32,
    /// Sticker diameter / sphere diameter.
    pub sticker_size: f64,
    /// Read noise σ, 8-bit DN.
    pub noise_dn: f64,
    /// Sphere radius, px.
    pub radius_px: f64,
    /// Window, frames.
    pub window: usize,
    /// Trial number in the cell.
    pub trial: u32,
    /// The trial's seed (below 2^53, so that spreadsheets keep it exact).
    pub seed: u64,
    /// Method.
    pub method: String,
    /// Windows measured.
    pub windows: usize,
    /// Windows that gave ω.
    pub ok: usize,
    /// Median signed relative |ω| error of those windows.
    pub omega_err: Option<f64>,
    /// Median axis error, degrees.
    pub axis_err_deg: Option<f64>,
    /// Mean stickers used.
    pub stickers_used: Option<f64>,
    /// Share of the ok windows whose true |ω| lies in their 95 % interval.
    pub omega_covered: Option<f64>,
    /// The same for the axis's 95 % cone.
    pub axis_covered: Option<f64>,
    /// The ok windows' median standard error of |ω|, relative.
    pub omega_se: Option<f64>,
    /// The ok windows' median standard error of the axis, degrees.
    pub axis_se_deg: Option<f64>,
    /// The commonest failure of the failed windows (empty: none).
    pub failure: String,
    /// `color`, `dark` or `bright`.
    pub mark: String,
    /// Mark colour, linear RGB 0–1.
    pub mark_r: f64,
    /// ″
    pub mark_g: f64,
    /// ″
    pub mark_b: f64,
    /// Ball colour, linear RGB 0–1.
    pub sphere_r: f64,
    /// ″
    pub sphere_g: f64,
    /// ″
    pub sphere_b: f64,
    /// Light direction from the view, degrees.
    pub light_tilt_deg: f64,
    /// Ambient share of the light.
    pub ambient: f64,
    /// Background level.
    pub background: f64,
    /// A grainy wall behind the ball (1) or not (0).
    pub wall: u8,
    /// Translation, px per frame.
    pub velocity_px: f64,
    /// Exposure, share of the frame period.
    pub exposure_share: f64,
    /// Rms normal tilt of the ball's bumps, degrees.
    pub bump_deg: f64,
    /// Other beads beside the measured one (clutter).
    pub neighbours: usize,
    /// Through a pinhole lens: the camera's distance, ball radii (empty:
    /// telecentric).
    #[serde(default)]
    pub distance_radii: Option<f64>,
    /// Through a pinhole lens: the ball's angle off the optical axis,
    /// degrees.
    #[serde(default)]
    pub off_axis_deg: Option<f64>,
}

impl TrialRow {
    /// The row of outcome `o` in `cell`.
    pub fn of(cell: &Cell, fps: f64, o: &super::run::Outcome) -> TrialRow {
        let c = CellRow::of_cell(cell, fps, o.method.name());
        let l = &o.look;
        let r3 = |x: f64| (x * 1e3).round() / 1e3;
        TrialRow {
            cell: c.cell,
            polar_deg: c.polar_deg,
            azimuth_deg: c.azimuth_deg,
            deg_per_frame: c.deg_per_frame,
            omega_rad_s: c.omega_rad_s,
            omega_rpm: c.omega_rpm,
            sticker_count: c.sticker_count,
            sticker_size: c.sticker_size,
            noise_dn: c.noise_dn,
            radius_px: c.radius_px,
            window: c.window,
            trial: o.trial,
            seed: o.seed,
            method: c.method,
            windows: o.windows,
            ok: o.ok,
            omega_err: o.speed_error.map(round6),
            axis_err_deg: o.axis_error_deg.map(round6),
            stickers_used: o.stickers_used.map(round6),
            omega_covered: o.covered.map(|c| round6(c.0)),
            axis_covered: o.covered.map(|c| round6(c.1)),
            omega_se: o.spread.map(|c| round6(c.0)),
            axis_se_deg: o.spread.map(|c| round6(c.1)),
            failure: o.failure.unwrap_or("").to_string(),
            mark: l.mark.to_string(),
            mark_r: r3(l.mark_rgb[0]),
            mark_g: r3(l.mark_rgb[1]),
            mark_b: r3(l.mark_rgb[2]),
            sphere_r: r3(l.sphere_rgb[0]),
            sphere_g: r3(l.sphere_rgb[1]),
            sphere_b: r3(l.sphere_rgb[2]),
            light_tilt_deg: (l.light[2].clamp(-1.0, 1.0).acos().to_degrees() * 10.0).round() / 10.0,
            ambient: r3(l.ambient),
            background: r3(l.background),
            wall: l.wall as u8,
            velocity_px: r3(l.velocity_px[0].hypot(l.velocity_px[1])),
            exposure_share: r3(l.exposure_share),
            bump_deg: (l.bump_deg * 100.0).round() / 100.0,
            neighbours: l.neighbours.len(),
            distance_radii: l.lens.map(|(d, _)| (d * 100.0).round() / 100.0),
            off_axis_deg: l.lens.map(|(_, a)| (a * 100.0).round() / 100.0),
        }
    }
}

/// The header line of a serde struct's CSV (from one serialised row).
fn header_of<T: Serialize>(row: &T) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.serialize(row);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes)
        .lines()
        .next()
        .unwrap_or_default()
        .to_string()
}

/// Rows of any table as CSV lines without the header (for appending).
pub fn lines<T: Serialize>(rows: &[T]) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    for r in rows {
        let _ = w.serialize(r);
    }
    String::from_utf8_lossy(&w.into_inner().unwrap_or_default()).into_owned()
}

/// The header line of `trials.csv`.
pub(crate) fn trial_header() -> String {
    let o = super::run::Outcome {
        cell: 0,
        trial: 0,
        seed: 0,
        method: super::grid::Mode::Method(crate::measure::Method::Auto),
        windows: 0,
        ok: 0,
        speed_error: None,
        axis_error_deg: None,
        stickers_used: None,
        covered: None,
        spread: None,
        failure: None,
        look: super::look::Look::fixed(),
    };
    header_of(&TrialRow::of(&blank_cell(), 1.0, &o))
}

fn blank_cell() -> Cell {
    Cell {
        index: 0,
        scene: 0,
        polar_deg: 0.0,
        azimuth_deg: 0.0,
        deg_per_frame: 0.0,
        sticker_count: 0,
        sticker_size: 0.0,
        noise_dn: 0.0,
        radius_px: 0.0,
        window: 0,
    }
}

/// Six decimals, as the table shows them (keeps files stable).
pub(crate) fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The header line of `cells.csv`.
pub fn header() -> String {
    header_of(&CellRow::of_cell(&blank_cell(), 1.0, ""))
}

/// Rows as CSV lines without the header (for appending).
pub(crate) fn rows_text(rows: &[CellRow]) -> String {
    lines(rows)
}

/// Parses `cells.csv`.
///
/// # Errors
/// A message naming the line that does not parse.
pub fn read(text: &str) -> Result<Vec<CellRow>, String> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let mut out = Vec::new();
    for (i, row) in r.deserialize::<CellRow>().enumerate() {
        out.push(row.map_err(|e| format!("cells.csv line {}: {e}", i + 2))?);
    }
    if out.is_empty() {
        return Err("cells.csv has no rows".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use crate::sweep::grid::Cell;

    use super::{CellRow, header, read, rows_text};

    #[test]
    fn rows_round_trip_through_the_csv_text() {
        let cell = Cell {
            index: 7,
            scene: 1,
            polar_deg: 45.0,
            azimuth_deg: 30.0,
            deg_per_frame: 6.0,
            sticker_count: 10,
            sticker_size: 0.1,
            noise_dn: 2.0,
            radius_px: 40.0,
            window: 5,
        };
        let mut r = CellRow::of_cell(&cell, 1000.0, "auto");
        r.trials = 20;
        r.omega_err_median = Some(0.012);
        r.set_failure_count("degenerate_fit", 3);
        let text = format!("{}\n{}", header(), rows_text(&[r.clone()]));
        let back = read(&text).unwrap();
        assert_eq!(back, vec![r]);
        // 6 deg per frame at 1000 fps: 1000 rpm, 104.72 rad/s.
        assert!((back[0].omega_rpm - 1000.0).abs() < 1e-9);
        assert!((back[0].omega_rad_s - 104.719755).abs() < 1e-6);
        assert!(
            header().starts_with("cell,polar_deg,azimuth_deg,deg_per_frame,omega_rad_s,omega_rpm,")
        );
        assert!(read("cell\n").is_err());
        // One list of failure names: the table's columns are the sweep's.
        let names: Vec<&str> = back[0].failure_counts().iter().map(|x| x.0).collect();
        assert_eq!(names, crate::sweep::aggregate::FAILURES);
    }
}

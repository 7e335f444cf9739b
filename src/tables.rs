//! The bench's two tables as types: `cells.csv`, one [`CellRow`] per cell
//! and method, and `trials.csv`, one [`TrialRow`] per trial and method,
//! written and read with the `csv` crate (the structs name the columns;
//! both begin with the cell's [`CellKey`]). They
//! sit below the sweep, which writes them, and the report, which reads
//! them, so that neither imports the other.

use serde::{Deserialize, Serialize};

/// The largest share of confidently wrong trials (answered, off by more
/// than 10 % or 10°) a recommended setup may have, in `advise` and in the
/// report alike: one in fifty, the rate at which a campaign of a few dozen
/// beads would hold about one such bead unnoticed.
pub const MAX_CONFIDENTLY_WRONG: f64 = 0.02;

/// A cell's coordinates, the first columns of both tables: which rig,
/// with its speed also in rad/s and rpm at the config's fps.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CellKey {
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
}

/// One row of `cells.csv`: a cell of the grid, one method, and how its
/// trials went. Rates are fractions (0–1) with their 95 % Wilson
/// intervals; errors are relative (|ω| error / |ω| true) or degrees; empty
/// where no trial answered.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    /// The cell's coordinates.
    pub key: CellKey,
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
    /// Trials answered `ok` but wrong: off by more than 10 % or 10°, or
    /// with the truth outside the 99 % intervals of most of their windows.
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
    /// Unanswered trials whose commonest failure was `sphere_not_found`
    /// (one such column per [`crate::measure::Failure`] name).
    pub n_sphere_not_found: usize,
    /// Unanswered trials whose commonest failure was `too_few_sticker_pixels`.
    pub n_too_few_sticker_pixels: usize,
    /// Unanswered trials whose commonest failure was `sticker_at_limb`.
    pub n_sticker_at_limb: usize,
    /// Unanswered trials whose commonest failure was `track_ambiguous`.
    pub n_track_ambiguous: usize,
    /// Unanswered trials whose commonest failure was `too_few_frames`.
    pub n_too_few_frames: usize,
    /// Unanswered trials whose commonest failure was `degenerate_fit`.
    pub n_degenerate_fit: usize,
    /// Unanswered trials whose commonest failure was `axis_in_image_plane`.
    pub n_axis_in_image_plane: usize,
    /// Unanswered trials whose commonest failure was `no_markers`.
    pub n_no_markers: usize,
    /// Unanswered trials whose commonest failure was `layout_unmatched`.
    pub n_layout_unmatched: usize,
    /// Trials whose scene the validator refused (see
    /// `crate::sweep::trial_scene::SCENE_INVALID`).
    pub n_scene_invalid: usize,
    /// Trials whose windows were mostly `uncertain` (answers whose 99 %
    /// interval reaches past the tolerance).
    pub n_uncertain: usize,
}

impl CellRow {
    /// The failure counts with their names, in `crate::sweep::aggregate::FAILURES` order.
    pub fn failure_counts(&self) -> [(&'static str, usize); 11] {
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
    pub fn set_failure_count(&mut self, name: &str, n: usize) {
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
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// The cell's coordinates.
    pub key: CellKey,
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
    /// Share of the ok windows whose truth lies outside the 99 % interval
    /// of |ω| or of the axis.
    pub outside99: Option<f64>,
    /// The ok windows' median standard error of |ω|, relative.
    pub omega_se: Option<f64>,
    /// The ok windows' median standard error of the axis, degrees.
    pub axis_se_deg: Option<f64>,
    /// The ok windows' median radius less the true radius, px (empty in
    /// runs written before the column).
    #[serde(default)]
    pub radius_err_px: Option<f64>,
    /// The commonest failure of the failed windows (empty: none).
    pub failure: String,
    /// `color`, `dark` or `bright`.
    pub mark: String,
    /// Mark colour, linear RGB 0–1: the red channel.
    pub mark_r: f64,
    /// Mark colour, linear RGB 0–1: the green channel.
    pub mark_g: f64,
    /// Mark colour, linear RGB 0–1: the blue channel.
    pub mark_b: f64,
    /// Ball colour, linear RGB 0–1: the red channel.
    pub sphere_r: f64,
    /// Ball colour, linear RGB 0–1: the green channel.
    pub sphere_g: f64,
    /// Ball colour, linear RGB 0–1: the blue channel.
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
    pub distance_radii: Option<f64>,
    /// Through a pinhole lens: the ball's angle off the optical axis,
    /// degrees.
    pub off_axis_deg: Option<f64>,
    /// The quality the frames were stored at as JPEG (empty: lossless).
    #[serde(default)]
    pub jpeg_quality: Option<u8>,
    /// The length of the pen lines drawn as marks, degrees (empty: round
    /// stickers).
    #[serde(default)]
    pub stroke_deg: Option<f64>,
    /// Their width, a share of the diameter (empty: round stickers).
    #[serde(default)]
    pub pen_width: Option<f64>,
    /// The lens's blur the frames were rendered with, σ in pixels (empty:
    /// sharp).
    #[serde(default)]
    pub defocus_px: Option<f64>,
}

/// The field names of a serde struct, nested structs' (such as
/// [`CellKey`]) spliced in place of their field: what the csv crate cannot
/// write as a header itself.
fn names<'de, T: Deserialize<'de>>() -> Vec<&'static str> {
    fn of<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
        let mut got: &'static [&'static str] = &[];
        let _ = T::deserialize(Names(&mut got));
        got
    }
    let key = of::<CellKey>();
    of::<T>()
        .iter()
        .flat_map(|n| if *n == "key" { key.to_vec() } else { vec![*n] })
        .collect()
}

/// A deserializer that only records the field names it is asked for.
struct Names<'a>(&'a mut &'static [&'static str]);

/// Why [`Names`] stops: it has what it came for.
#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("field names taken")
    }
}

impl std::error::Error for Stop {}

impl serde::de::Error for Stop {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        Stop
    }
}

impl<'de> serde::Deserializer<'de> for Names<'_> {
    type Error = Stop;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Stop> {
        *self.0 = fields;
        Err(Stop)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

/// Rows of any table as CSV lines without the header (for appending; a
/// nested struct's fields in place).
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
pub fn trial_header() -> String {
    names::<TrialRow>().join(",")
}

/// Six decimals, as the table shows them (keeps files stable).
pub fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The header line of `cells.csv`.
pub fn header() -> String {
    names::<CellRow>().join(",")
}

/// Rows as CSV lines without the header (for appending).
pub fn rows_text(rows: &[CellRow]) -> String {
    lines(rows)
}

/// Parses `cells.csv`: its header must be this version's ([`header`]);
/// rows are read by position.
///
/// # Errors
/// A message naming the line that does not parse, or a header of another
/// version.
pub fn read(text: &str) -> Result<Vec<CellRow>, String> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let head = r.headers().map_err(|e| format!("cells.csv: {e}"))?;
    if head.iter().collect::<Vec<_>>().join(",") != header() {
        return Err(
            "cells.csv: its header is not this version's (write it again with this spinbench)"
                .into(),
        );
    }
    let mut out = Vec::new();
    for (i, row) in r.records().enumerate() {
        let row = row.map_err(|e| format!("cells.csv line {}: {e}", i + 2))?;
        out.push(
            row.deserialize::<CellRow>(None)
                .map_err(|e| format!("cells.csv line {}: {e}", i + 2))?,
        );
    }
    if out.is_empty() {
        return Err("cells.csv has no rows".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::{CellRow, TrialRow, header, read, rows_text, trial_header};

    #[test]
    fn rows_round_trip_through_the_csv_text() {
        let mut r = CellRow {
            key: super::CellKey {
                cell: 7,
                ..Default::default()
            },
            method: "auto".into(),
            trials: 20,
            omega_err_median: Some(0.012),
            ..CellRow::default()
        };
        r.set_failure_count("degenerate_fit", 3);
        let text = format!("{}\n{}", header(), rows_text(&[r.clone()]));
        let back = read(&text).unwrap();
        assert_eq!(back, vec![r]);
        assert_eq!(back[0].n_degenerate_fit, 3);
        assert!(
            header().starts_with("cell,polar_deg,azimuth_deg,deg_per_frame,omega_rad_s,omega_rpm,")
        );
        assert!(read("cell\n").is_err());
        assert!(trial_header().starts_with("cell,polar_deg,"));
        assert!(trial_header().contains(",trial,seed,method,"));
        let _ = TrialRow::default();
    }
}

//! The sweep's rows of the bench's tables ([`crate::tables`]): a cell's
//! columns, and a trial's outcome and look as a `trials.csv` row.

use crate::tables::{CellKey, CellRow, TrialRow, round6};

use super::grid::Cell;
use super::run::Outcome;

impl CellKey {
    /// The coordinates of `cell` at `fps`.
    pub(crate) fn of(cell: &Cell, fps: f64) -> CellKey {
        CellKey {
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
        }
    }
}

impl CellRow {
    /// The cell's columns, metrics empty (zero, intervals 0-1), for
    /// `method`.
    pub(crate) fn of_cell(cell: &Cell, fps: f64, method: &str) -> CellRow {
        CellRow {
            key: CellKey::of(cell, fps),
            method: method.to_string(),
            answered_hi: 1.0,
            correct_hi: 1.0,
            wrong_hi: 1.0,
            ..CellRow::default()
        }
    }
}

impl TrialRow {
    /// The row of outcome `o` in `cell`.
    pub fn of(cell: &Cell, fps: f64, o: &Outcome) -> TrialRow {
        let l = &o.look;
        let r3 = |x: f64| (x * 1e3).round() / 1e3;
        TrialRow {
            key: CellKey::of(cell, fps),
            trial: o.trial,
            seed: o.seed,
            method: o.method.name().to_string(),
            windows: o.windows,
            ok: o.ok,
            omega_err: o.speed_error.map(round6),
            axis_err_deg: o.axis_error_deg.map(round6),
            stickers_used: o.stickers_used.map(round6),
            omega_covered: o.covered.map(|c| round6(c.omega)),
            axis_covered: o.covered.map(|c| round6(c.axis)),
            outside99: o.covered.map(|c| round6(c.missed99)),
            omega_se: o.spread.map(|c| round6(c.omega_rel)),
            axis_se_deg: o.spread.map(|c| round6(c.axis_deg)),
            radius_err_px: o.radius_error_px.map(round6),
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
            jpeg_quality: l.jpeg,
            stroke_deg: l.pen.map(|p| (p.0 * 10.0).round() / 10.0),
            pen_width: l.pen.map(|p| (p.1 * 1e4).round() / 1e4),
            defocus_px: l.defocus.map(|d| (d * 1e3).round() / 1e3),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::sweep::grid::Cell;
    use crate::tables::{CellRow, header, read, rows_text};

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
        assert!((back[0].key.omega_rpm - 1000.0).abs() < 1e-9);
        assert!((back[0].key.omega_rad_s - 104.719755).abs() < 1e-6);
        assert!(
            header().starts_with("cell,polar_deg,azimuth_deg,deg_per_frame,omega_rad_s,omega_rpm,")
        );
        assert!(read("cell\n").is_err());
        // One list of failure names: the table's columns are the sweep's.
        let names: Vec<&str> = back[0].failure_counts().iter().map(|x| x.0).collect();
        assert_eq!(names, crate::sweep::aggregate::FAILURES);
    }
}

//! What the lens costs a rig: the camera's distance in ball radii, the
//! |ω| error of the paper's orthographic lift there, and what to tell
//! `measure` (or record) so that the lens is known.
//!
//! The orthographic lift reads a ball seen from D as if from infinity: the
//! disc's middle, magnified by about (D + R) / (D − R) relative to its limb,
//! makes |ω| read about R / D high (measured: SpinDOE's real recording at
//! 12.9 radii read +6.7 % against its own turns, R/D = 7.8 %; rendered
//! close-ups read 3-11 %, depending on where the marks and the axis lie).

/// The lens of a rig as far as advice goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensAdvice {
    /// Camera distance over ball radius, D / R.
    pub distance_radii: f64,
    /// Focal length in pixels implied (the image scale at the ball times
    /// the working distance).
    pub focal_px: f64,
    /// About how far the orthographic lift reads |ω| high, R / D (fraction).
    pub orthographic_error: f64,
    /// Frames per turn at the fastest spin: a recording this long lets
    /// `measure` pin the lens from the ball's turns.
    pub frames_per_turn: f64,
}

/// Farther than this many radii a camera is as good as telecentric
/// (orthographic error under 0.5 %, within the 2 % tolerance's margin).
pub const TELECENTRIC_RADII: f64 = 200.0;

/// The lens advice for a ball of `diameter_mm` seen at `px_per_mm`, from a
/// camera `distance_mm` away (lens centre to ball centre), at `fps` up to
/// `max_rpm`. `None` unless every value is finite and positive and the
/// camera is outside the ball.
pub fn lens_advice(
    diameter_mm: f64,
    px_per_mm: f64,
    distance_mm: f64,
    fps: f64,
    max_rpm: f64,
) -> Option<LensAdvice> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(diameter_mm) && ok(px_per_mm) && ok(distance_mm) && ok(fps) && ok(max_rpm)) {
        return None;
    }
    let radii = distance_mm / (0.5 * diameter_mm);
    (radii > 1.0).then(|| LensAdvice {
        distance_radii: radii,
        focal_px: px_per_mm * distance_mm,
        orthographic_error: 1.0 / radii,
        frames_per_turn: fps * 60.0 / max_rpm,
    })
}

/// The working distance (mm) a lens of `focal_px` implies at `px_per_mm`.
pub fn distance_of(focal_px: f64, px_per_mm: f64) -> f64 {
    focal_px / px_per_mm
}

#[cfg(test)]
mod tests {
    use super::lens_advice;

    #[test]
    fn a_table_tennis_ball_at_a_hand_span_costs_seven_percent() {
        // 40 mm ball, 4.35 px/mm (r 87 px), camera 280 mm away: 14 radii.
        let a = lens_advice(40.0, 4.35, 280.0, 300.0, 500.0).unwrap();
        assert!((a.distance_radii - 14.0).abs() < 1e-9);
        assert!((a.orthographic_error - 1.0 / 14.0).abs() < 1e-12);
        assert!((a.focal_px - 1218.0).abs() < 1e-9);
        assert!((a.frames_per_turn - 36.0).abs() < 1e-9);
        assert!(lens_advice(40.0, 4.35, 15.0, 300.0, 500.0).is_none());
        assert!(lens_advice(40.0, f64::NAN, 280.0, 300.0, 500.0).is_none());
    }
}

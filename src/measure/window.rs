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
    /// Standard errors from the window's own marks (see
    /// [`Spread`]); the lens's share is added by
    /// [`WindowResult::standard_errors`].
    pub spread: Spread,
    /// The times of the first and last sightings it used, s.
    pub span_s: (f64, f64),
}

/// A window's standard errors from the scatter of its marks about the
/// fitted rotation (NaN where the data cannot say: no degrees of freedom
/// left, or the layout mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Of |ω|, rad/s.
    pub omega_rad_s: f64,
    /// Of the axis, rad: the standard error of its direction along each of
    /// the two directions across it (a 95 % cone has 2.45 × this half-angle).
    pub axis_rad: f64,
    /// How much wider the 99 % interval is than a normal's of these errors
    /// (≥ 1). The errors above are scaled to Student's t at 95 % where the
    /// marks' scatter is estimated from few degrees of freedom; t's tail is
    /// heavier still at 99 %, where an `ok` answer's interval is judged
    /// (see [`Interval::P99`]). 1 where the errors' own uncertainty is small.
    pub tail: f64,
}

/// The multipliers of a [`Spread`]'s intervals, as the window's status and
/// the bench's coverage judge them: |ω| within `omega` standard errors,
/// the axis within a cone of `axis` of its standard errors (the radius
/// holding that share of a two-dimensional normal, √(−2 ln(1 − p))).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Standard errors of |ω| either side.
    pub omega: f64,
    /// The axis cone's half-angle, in the axis's standard errors.
    pub axis: f64,
}

impl Interval {
    /// The nominal 95 % interval (the one the CSV's errors are read with).
    pub const P95: Interval = Interval {
        omega: crate::stats::Z_975,
        axis: 2.45,
    };
    /// The 99 % interval an `ok` answer must keep within the tolerance,
    /// for errors estimated from many degrees of freedom.
    pub const P99: Interval = Interval {
        omega: crate::stats::Z_995,
        axis: 3.035,
    };

    /// The 99 % interval of `se` (`P99` widened by its [`Spread::tail`]).
    pub fn p99(se: &Spread) -> Interval {
        let k = if se.tail.is_finite() {
            se.tail.max(1.0)
        } else {
            1.0
        };
        Interval {
            omega: Self::P99.omega * k,
            axis: Self::P99.axis * k,
        }
    }
}

impl Estimate {
    /// Whether the 99 % interval of this answer with standard errors `se`
    /// reaches past `tol` over a window of `span_s` seconds (see
    /// [`WindowResult::beyond`]). Wider errors never bring it back within.
    pub(crate) fn beyond(&self, se: Spread, tol: &super::Tolerance, span_s: f64) -> bool {
        let (se_w, se_a) = (se.omega_rad_s, se.axis_rad);
        // An error the data cannot give (a single track's axis) is not
        // within any tolerance.
        if !se_w.is_finite() {
            return true;
        }
        let w = self.omega.length();
        let axis = tol.axis_deg.to_radians();
        let Interval {
            omega: z,
            axis: cone,
        } = Interval::p99(&se);
        if w > z * se_w {
            !se_a.is_finite() || z * se_w > tol.omega_rel * w || cone * se_a > axis
        } else {
            (w + z * se_w) * span_s > tol.omega_rel * axis
        }
    }
}

impl Spread {
    /// Nothing known.
    pub const UNKNOWN: Spread = Spread {
        omega_rad_s: f64::NAN,
        axis_rad: f64::NAN,
        tail: 1.0,
    };

    /// These errors with `along` (rad²/s², of |ω|) and `across` (rad², per
    /// direction across the axis) added in quadrature: errors of a known
    /// size (the outline's, the lens's), whose tail is a normal's, so that
    /// the widened 99 % tail applies to this spread's own share alone.
    pub(crate) fn plus(self, along: f64, across: f64) -> Spread {
        let (w2, a2) = (self.omega_rad_s.powi(2), self.axis_rad.powi(2));
        let k2 = self.tail * self.tail;
        let blend = |own: f64, added: f64| {
            if own + added > 0.0 {
                ((own * k2 + added) / (own + added)).sqrt()
            } else {
                self.tail
            }
        };
        Spread {
            omega_rad_s: (w2 + along).sqrt(),
            axis_rad: (a2 + across).sqrt(),
            tail: blend(w2, along).max(blend(a2, across)),
        }
    }
}

/// One sphere's result for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowResult {
    /// Sphere id, stable across frames; `None` when no sphere was found at all.
    pub sphere: Option<usize>,
    /// First frame index of the window: of an answer, the first frame
    /// whose marks it used.
    pub frame_start: u32,
    /// Last frame index of the window: of an answer, the last frame whose
    /// marks it used.
    pub frame_end: u32,
    /// Middle of the window's first and last frame times, s.
    pub time_s: f64,
    /// The first and last frame indices the window was tried over (a
    /// window grown over frames that added no usable mark reaches past
    /// `frame_start..=frame_end`): where its growth goes on from.
    pub(crate) reach: (u32, u32),
    /// Mean detected centre over the window, pixels.
    pub center: Option<DVec2>,
    /// Mean detected radius, pixels.
    pub radius: Option<f64>,
    /// The centre's velocity over the window, pixels per second (image
    /// axes: x right, y down): the least-squares slope of the detected
    /// centres against their frame times; `None` with fewer than two.
    pub velocity: Option<DVec2>,
    /// ω or why not.
    pub outcome: Result<Estimate, Failure>,
    /// The outcomes of [`MeasureOptions::also`](super::MeasureOptions::also)'s methods on the same tracks.
    pub also: Vec<(Method, Result<Estimate, Failure>)>,
    /// The lens the window's marks were lifted through (set by the
    /// [`Measurer`](super::Measurer); `None` where no measurer made it).
    pub lens: Option<LensUsed>,
    /// An answer whose 99 % interval reaches past the options' tolerance
    /// (see [`MeasureOptions::tolerance`](super::MeasureOptions::tolerance)):
    /// status `uncertain`, the value still given.
    pub uncertain: bool,
}

/// The lens a window's marks were lifted through, and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensUsed {
    /// Focal length, pixels; infinite for the orthographic lift.
    pub focal_px: f64,
    /// Its 95 % interval, pixels (`(f, f)` for a lens given; `(short,
    /// inf)` when a telecentric lens is within it).
    pub interval_px: (f64, f64),
    /// Where it came from: `given` (a focal length given), `orthographic`
    /// (the orthographic lift asked for, or crops, whose lens is not
    /// estimated), or the estimate's verdict: `recurrence` or `rigidity`
    /// (pinned by that evidence), `telecentric`, `unpinned`.
    pub source: &'static str,
}

/// CSV header of `spinbench measure` (column names shared with `truth.csv`;
/// see [`MeasureRow`]).
pub const CSV_HEADER: &str = "sphere,frame_start,frame_end,frame_mid,time_mid_s,center_x_px,center_y_px,radius_px,omega_x,omega_y,omega_z,omega_rad_s,omega_rpm,stickers,residual,omega_se_rad_s,axis_se_deg,focal_px,focal_lo_px,focal_hi_px,lens,status,detail,velocity_x_px_s,velocity_y_px_s";

/// One row of `spinbench measure`'s table (one struct, one header: written
/// with the `csv` crate). Empty fields where a failure leaves no value.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeasureRow {
    /// Sphere id (empty when no sphere was found at all).
    pub sphere: Option<usize>,
    /// First frame number of the window.
    pub frame_start: u32,
    /// Last frame number of the window.
    pub frame_end: u32,
    /// The window's middle frame number (rounded down): where ω is reported.
    pub frame_mid: u32,
    /// Middle of the window's first and last frame times, s (frame times
    /// as the camera gives them: frame number / fps, or the timestamps).
    pub time_mid_s: f64,
    /// Mean detected centre, pixels (full frame): the x component.
    pub center_x_px: Option<f64>,
    /// Mean detected centre, pixels (full frame): the y component.
    pub center_y_px: Option<f64>,
    /// Mean detected radius, pixels.
    pub radius_px: Option<f64>,
    /// ω, rad/s, camera frame (x right, y up, z toward the camera): the x component.
    pub omega_x: Option<f64>,
    /// ω, rad/s, camera frame (x right, y up, z toward the camera): the y component.
    pub omega_y: Option<f64>,
    /// ω, rad/s, camera frame (x right, y up, z toward the camera): the z component.
    pub omega_z: Option<f64>,
    /// |ω|, rad/s.
    pub omega_rad_s: Option<f64>,
    /// |ω|, revolutions per minute.
    pub omega_rpm: Option<f64>,
    /// Stickers (tracks) or layout stickers used.
    pub stickers: Option<usize>,
    /// RMS misfit about the fitted rotation, rad (sphere radii).
    pub residual: Option<f64>,
    /// Standard error of |ω|, rad/s (the marks' scatter and the lens's
    /// interval; empty where the window cannot say).
    pub omega_se_rad_s: Option<f64>,
    /// Standard error of the axis along each direction across it, degrees
    /// (a 95 % cone: 2.45 × this).
    pub axis_se_deg: Option<f64>,
    /// Focal length the marks were lifted through, pixels (empty: the
    /// orthographic lift).
    pub focal_px: Option<f64>,
    /// Its 95 % interval, pixels (the long end empty when a telecentric
    /// lens is within it).
    pub focal_lo_px: Option<f64>,
    /// The long end of the same 95 % interval, px (infinite: the frames allow a telecentric lens).
    pub focal_hi_px: Option<f64>,
    /// Where the lens came from (see [`LensUsed::source`]).
    pub lens: String,
    /// `ok` or the failure's name.
    pub status: String,
    /// The failure in words, with its numbers (empty when ok).
    pub detail: String,
    /// The centre's velocity over the window, pixels per second, image x
    /// (right); the last two columns, so that readers of the earlier
    /// columns by position keep them.
    pub velocity_x_px_s: Option<f64>,
    /// The same along image y (down).
    pub velocity_y_px_s: Option<f64>,
}

impl WindowResult {
    /// Its status as written: `ok`, `uncertain`, or the failure's name.
    pub fn status(&self) -> &'static str {
        match &self.outcome {
            Ok(_) if self.uncertain => "uncertain",
            Ok(_) => "ok",
            Err(f) => f.name(),
        }
    }

    /// The window's middle frame number.
    pub fn frame_mid(&self) -> u32 {
        self.frame_start + (self.frame_end - self.frame_start) / 2
    }

    /// The standard errors of |ω| (rad/s) and of the axis (rad, along each
    /// direction across it): the marks' own scatter ([`Estimate::spread`])
    /// and the lens's, `None` for a failed window. The lens's share of
    /// |ω|: a focal length given or asked orthographic adds none; one
    /// estimated with an interval adds |ω| r Δ(1/f) / 3.92 (the orthographic
    /// lift reads |ω| about r/f high, r the image radius); an unpinned or
    /// telecentric verdict adds the orthographic error bound r/f at the
    /// interval's short end, as a uniform error (÷ √3).
    pub fn standard_errors(&self) -> Option<Spread> {
        let e = self.outcome.as_ref().ok()?;
        let w = e.omega.length();
        let r = self.radius.unwrap_or(0.0);
        let lens = self.lens.map_or(0.0, |l| {
            let (short, long) = l.interval_px;
            match l.source {
                "given" | "orthographic" => 0.0,
                _ if l.focal_px.is_finite() && short > 0.0 => {
                    r * (short.recip() - long.recip()) / 3.92
                }
                _ if short > 0.0 => r / short / 3f64.sqrt(),
                _ => 0.0,
            }
        });
        Some(e.spread.plus((w * lens).powi(2), 0.0))
    }

    /// Whether the answer's 99 % interval reaches past `tol` (see
    /// [`WindowResult::uncertain`]), the window spanning `span_s` seconds;
    /// false for a failure, true where the data cannot give an error (a
    /// single track's axis). 99 %, not 95 %: an honest 95 % interval just
    /// inside the tolerance leaves the truth outside it, and past the
    /// tolerance, in up to one window of twenty (measured on the default
    /// sweep: 1 % of `auto`'s answers off by more than 10 % or 10°, with
    /// 95 % intervals that covered; the 99 % interval holds that to a
    /// few in a thousand). A rotation the window resolves (|ω| over 2.576
    /// standard errors) is held to both bounds (|ω| within 2.576 standard
    /// errors, the axis within its 99 % cone, 3.035 of them); one it does
    /// not (a ball at rest, or nearly) is certain only of being still: the
    /// upper end of its 99 % interval turns the ball over the window by
    /// less than the |ω| bound's share of the axis bound (1° at 10 % and
    /// 10°).
    pub fn beyond(&self, tol: &super::Tolerance, span_s: f64) -> bool {
        let (Ok(e), Some(se)) = (&self.outcome, self.standard_errors()) else {
            return false;
        };
        e.beyond(se, tol, span_s)
    }

    /// Whether the window answered within the tolerance (an `ok` row).
    pub fn is_ok(&self) -> bool {
        self.outcome.is_ok() && !self.uncertain
    }

    /// The window as a [`MeasureRow`].
    pub fn row(&self) -> MeasureRow {
        let r9 = |x: f64| (x * 1e9).round() / 1e9;
        let r6 = |x: f64| (x * 1e6).round() / 1e6;
        let (omega, stickers, residual, status, detail) = match &self.outcome {
            Ok(e) => (
                Some(e.omega),
                Some(e.stickers),
                Some(e.residual),
                self.status().to_string(),
                String::new(),
            ),
            Err(f) => (None, None, None, f.name().to_string(), f.to_string()),
        };
        let se = self.standard_errors();
        MeasureRow {
            sphere: self.sphere,
            frame_start: self.frame_start,
            frame_end: self.frame_end,
            frame_mid: self.frame_mid(),
            time_mid_s: r9(self.time_s),
            center_x_px: self.center.map(|c| r6(c.x)),
            center_y_px: self.center.map(|c| r6(c.y)),
            radius_px: self.radius.map(r6),
            velocity_x_px_s: self.velocity.map(|v| r6(v.x)),
            velocity_y_px_s: self.velocity.map(|v| r6(v.y)),
            omega_x: omega.map(|w| r9(w.x)),
            omega_y: omega.map(|w| r9(w.y)),
            omega_z: omega.map(|w| r9(w.z)),
            omega_rad_s: omega.map(|w| r9(w.length())),
            omega_rpm: omega.map(|w| r6(w.length() * 60.0 / std::f64::consts::TAU)),
            stickers,
            residual: residual.map(|r| (r * 1e9).round() / 1e9),
            omega_se_rad_s: se.map(|s| r9(s.omega_rad_s)).filter(|s| s.is_finite()),
            axis_se_deg: se
                .map(|s| r6(s.axis_rad.to_degrees()))
                .filter(|s| s.is_finite()),
            focal_px: (self.lens)
                .map(|l| l.focal_px)
                .filter(|f| f.is_finite())
                .map(r6),
            focal_lo_px: (self.lens)
                .map(|l| l.interval_px.0)
                .filter(|f| f.is_finite() && *f > 0.0)
                .map(r6),
            focal_hi_px: (self.lens)
                .map(|l| l.interval_px.1)
                .filter(|f| f.is_finite())
                .map(r6),
            lens: self.lens.map_or(String::new(), |l| l.source.to_string()),
            status,
            detail,
        }
    }

    /// One CSV row (no newline) of [`CSV_HEADER`]'s columns.
    pub fn csv_row(&self) -> String {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        let _ = w.serialize(self.row());
        let bytes = w.into_inner().unwrap_or_default();
        String::from_utf8_lossy(&bytes).trim_end().to_string()
    }
}

/// One sphere as seen in the latest frame (see [`Measurer::latest`](super::Measurer::latest)).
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

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use crate::measure::Method;

    use super::{CSV_HEADER, Estimate, LensUsed, WindowResult};

    #[test]
    fn the_header_is_the_rows_struct() {
        let mut w = csv::Writer::from_writer(Vec::new());
        let r = WindowResult {
            sphere: Some(2),
            frame_start: 4,
            frame_end: 8,
            time_s: 0.006,
            reach: (4, 8),
            center: Some(DVec2::new(10.0, 20.0)),
            radius: Some(30.0),
            velocity: None,
            outcome: Ok(Estimate {
                omega: DVec3::new(0.0, 0.0, std::f64::consts::TAU),
                stickers: 5,
                residual: 1e-3,
                method: Method::Tls,
                spread: super::Spread {
                    omega_rad_s: 0.05,
                    axis_rad: 0.01,
                    tail: 1.0,
                },
                span_s: (0.004, 0.008),
            }),
            also: Vec::new(),
            lens: Some(LensUsed {
                focal_px: 1200.0,
                interval_px: (1100.0, f64::INFINITY),
                source: "rigidity",
            }),
            uncertain: false,
        };
        w.serialize(r.row()).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(CSV_HEADER));
        // 2π rad/s is 60 rpm; the middle of frames 4-8 is frame 6; the
        // |ω| error: the marks' 0.05 with the lens's 2π × 30 px / 1100 px /
        // 3.92 = 0.0437, 0.0664 in all; the axis's 0.01 rad is 0.573°.
        assert_eq!(
            lines.next(),
            Some(
                "2,4,8,6,0.006,10.0,20.0,30.0,0.0,0.0,6.283185307,6.283185307,60.0,5,0.001,\
                 0.066414831,0.572958,1200.0,1100.0,,rigidity,ok,,,"
            )
        );
        assert_eq!(r.csv_row(), text.lines().nth(1).unwrap());
    }

    /// An answer whose normal 99 % interval (2.576 se) keeps within 10 %
    /// but whose heavier tail does not is beyond the tolerance; the quadrature
    /// of an error of known size thins the tail toward the normal's.
    #[test]
    fn a_heavy_tail_widens_the_judged_interval() {
        let e = Estimate {
            omega: DVec3::new(0.0, 0.0, 100.0),
            stickers: 2,
            residual: 1e-3,
            method: Method::Rigid,
            spread: super::Spread {
                omega_rad_s: 3.5,
                axis_rad: 0.001,
                tail: 1.0,
            },
            span_s: (0.0, 0.002),
        };
        let tol = crate::measure::Tolerance {
            omega_rel: 0.10,
            axis_deg: 10.0,
        };
        // 2.576 x 3.5 = 9.0 % within; x 1.193 (5 degrees of freedom) 10.8 %.
        assert!(!e.beyond(e.spread, &tol, 0.002));
        let heavy = super::Spread {
            tail: 1.193,
            ..e.spread
        };
        assert!(e.beyond(heavy, &tol, 0.002));
        // Half of each variance of known size: the tail sqrt((1.423 + 1) / 2).
        let mixed = super::Spread {
            omega_rad_s: 3.5 / 2f64.sqrt(),
            axis_rad: 0.001 / 2f64.sqrt(),
            ..heavy
        }
        .plus(3.5 * 3.5 / 2.0, 1e-6 / 2.0);
        assert!((mixed.omega_rad_s - 3.5).abs() < 1e-12);
        assert!((mixed.tail - 1.1007).abs() < 1e-3, "{}", mixed.tail);
    }
}

//! Sphere detection (Lin & Yang §2.1): circular Hough transform, then peaks,
//! then sub-pixel refinement on the limb.
//!
//! Takes a frame's luminance, gives the circles (centre, radius in pixels)
//! of the spheres in it. Steps, split as scikit-image does:
//! 1. **Accumulator.** Two forms: [`HoughMethod::Paper`], the paper's baseline
//!    that votes every edge point's cone into the full (a, b, r) space
//!    (ties averaged, as the paper says); and [`HoughMethod::Gradient`], which
//!    votes only along each edge point's gradient direction into (a, b). Both
//!    run on a box-downsampled copy (short side ≤ 512 px, ≤ 192 px for the
//!    3D baseline whose memory grows as w·h·r).
//! 2. **Peaks.** Local maxima with suppression around accepted circles.
//! 3. **Refinement.** At full resolution: radial intensity profiles across
//!    the limb, the sub-pixel position of the steepest step on each, an
//!    algebraic (Kåsa) circle fit, then geometric Gauss–Newton with outliers
//!    (stickers at the limb, neighbours) trimmed. This is our addition: the
//!    paper stops at the Hough peak, whose precision is one accumulator cell.
//!
//! After the first frame the caller may [`track`] each sphere instead: refine
//! from its predicted circle, skipping the Hough transform.

use glam::DVec2;

mod crop;
mod detect;
mod edges;
mod fit;
mod hough;
mod limb;
mod onset;
mod outermost;
mod outline;
mod peaks;
mod points;
mod profile;
mod scatter;
mod track;

pub(crate) use crop::{fit_in_crop, limb_points_in_crop};
pub use detect::detect;

pub(crate) use limb::limb_points;
pub use limb::refine;
pub(crate) use points::LimbPoints;
pub use track::track;
pub(crate) use track::{refit_uncovered, track_sized};

/// Which Hough accumulator to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoughMethod {
    /// Full (a, b, r) voting, the paper's baseline (slow, memory-hungry).
    Paper,
    /// Votes along the edge gradient into (a, b) (fast, the default).
    Gradient,
}

/// How one refinement pass finds the limb on each ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Pass {
    /// On a pyramid level (texture averaged away): the steepest step near
    /// where the profile first leaves the background, from outside.
    Coarse,
    /// Full resolution, wide band: the outermost step at least half as
    /// steep as the ray's steepest (background texture is not a limb).
    Wide,
    /// Full resolution, narrow band around a good circle: the half-height
    /// crossing of the outermost step (sub-pixel).
    Precise,
}

/// Options of sphere detection.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereOptions {
    /// Accumulator form. Default [`HoughMethod::Gradient`].
    pub method: HoughMethod,
    /// Radius range, pixels. Default: 8 px to half the image's short side.
    pub radius_px: Option<(f64, f64)>,
    /// Most spheres to report per frame. Default 64.
    pub max_spheres: usize,
    /// Smallest fraction of limb rays that must find an edge consistent with
    /// the circle. Default 0.3 (spheres up to 70 % hidden or cut by the frame).
    pub min_support: f64,
    /// Edge pixels are those whose gradient exceeds this fraction of the
    /// frame's largest gradient. Default 0.15.
    pub edge_fraction: f32,
    /// Smallest step height across the limb, 8-bit units. Default 6.
    pub min_contrast: f32,
    /// Largest RMS scatter of the limb points about the fitted circle,
    /// pixels, when the image noise predicts less (a noisy or low-contrast
    /// limb may scatter up to 2.5 × its predicted scatter, see
    /// [`SphereOptions::rms_limit`]). Default 0.6.
    pub max_rms_px: f64,
    /// Also fit each full-resolution outline as a free ellipse
    /// ([`Circle::axes`]), the lens's evidence: about 10 % of a tracked
    /// frame's time, so only while a measurer estimates its lens. Default
    /// false.
    pub axes: bool,
}

/// How wide a sharp limb's step reads ([`Circle::edge_width`]), pixels:
/// 1.23-1.34 px on our renders without blur (2 × 2 samples a pixel), 1.15-1.43
/// px on another renderer's six shared sequences.
pub const SHARP_EDGE_PX: f64 = 1.25;

/// The least share of its limb rays an outline must be supported on for
/// its step's width to widen the floor of its scatter limit
/// ([`SphereOptions::rms_limit`]): a limb seen over half its circle or
/// more, as a ball not cut by the frame or hidden by another is. Arcs of
/// texture that happen to fit a circle are seen over less (a real Photron
/// recording's textured floor: 0.30-0.45 of their rays, edges 1.4-2.4 px
/// wide, scattering 0.5-1.3 px; the ball above it 0.67-0.74) and keep a
/// sharp limb's floor. PiTrac's blurred golf exposures: 0.47-0.92.
pub const BLUR_SUPPORT: f64 = 0.5;

/// The limb step's width that widens an outline's scatter floor: its
/// `edge_width` where it is supported on at least [`BLUR_SUPPORT`] of its
/// rays, else 0 (a sharp limb's floor).
pub fn blur_width(edge_width: f64, support: f64) -> f64 {
    if support >= BLUR_SUPPORT {
        edge_width
    } else {
        0.0
    }
}

impl SphereOptions {
    /// The largest RMS scatter accepted for a limb whose scatter predicted
    /// from the noise and its contrast is `edge_sigma` px: texture and
    /// sticker edges that happen to fit a circle scatter by a pixel or
    /// more whatever the noise, a real limb by what its noise explains.
    /// The factor 2.5 covers shading and the sampling of the profile
    /// (measured: limb rms 0.9–1.6 × predicted on noisy renders of σ 5–20 DN).
    /// A limb blurred by the lens to `edge_width` px (see
    /// [`Circle::blur_width`]) spreads what lies near it (marks, shading)
    /// over as much more of the rays, so the floor `max_rms_px`, set for a
    /// sharp limb, grows with the width past a sharp one's
    /// ([`SHARP_EDGE_PX`]): on renders blurred by σ 0.7 px a lit bead's limb
    /// scattered 0.72 px, 1.5 × its sharp 0.47 px, and SpinDOE's real
    /// limb, 2.2 px wide, scatters 0.56 px.
    pub fn rms_limit(&self, edge_sigma: f64, edge_width: f64) -> f64 {
        let blur = (edge_width / SHARP_EDGE_PX).max(1.0);
        (self.max_rms_px * blur).max(2.5 * edge_sigma)
    }
}

impl Default for SphereOptions {
    fn default() -> Self {
        SphereOptions {
            method: HoughMethod::Gradient,
            radius_px: None,
            max_spheres: 64,
            min_support: 0.3,
            edge_fraction: 0.15,
            min_contrast: 6.0,
            max_rms_px: 0.6,
            axes: false,
        }
    }
}

/// A detected circle, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre `(u, v)`, pixels.
    pub center: DVec2,
    /// Radius, pixels.
    pub radius: f64,
    /// Fraction of limb rays that found a consistent edge, 0–1.
    pub support: f64,
    /// RMS distance of the inlier edge points from the outline, pixels.
    pub rms: f64,
    /// RMS scatter of the limb points that the image noise and the limb's
    /// contrast predict, pixels (0 for a circle not fitted to an image).
    pub edge_sigma: f64,
    /// How far the outline may sit off the limb as a whole, pixels, for
    /// its centre or radius: the part of the residuals that neighbouring
    /// rays share (a limb misread along an arc moves the fit with it),
    /// with the part they do not share averaged over the inliers (see
    /// `scatter::offset_error`); at most `rms`, 0 where not fitted.
    pub error_px: f64,
    /// How far the radius may be off, pixels: at least `error_px`, and the
    /// spread of the radii fitted to each half of the limb (a side misread
    /// inward pulls the whole fit in, which its residuals hide; see
    /// `scatter::arc_error`); 0 where not fitted.
    pub radius_error_px: f64,
    /// How wide the limb's step is, pixels: the median, over every fourth
    /// ray of the pass that fitted the outline, of the distance between
    /// its 90 % and 10 % levels (a Gaussian blur of σ alone makes it
    /// 2.56 σ; a sharp edge, spread only by the pixel and the sampling,
    /// reads 1.15-1.43 px: [`SHARP_EDGE_PX`]). 0 where not read.
    pub edge_width: f64,
    /// Half the difference of the outline's axes when it was fitted as an
    /// ellipse (a pinhole's image of a sphere off the axis), pixels; 0 for
    /// a circle. `radius` is then the axes' geometric mean.
    pub elongation: f64,
    /// The outline fitted as a free ellipse beside the chosen model, on a
    /// full-resolution pass that saw at least 80 % of the limb: evidence
    /// of the lens (a sphere off the axis of a pinhole images elongated
    /// along the line to the principal point); `None` otherwise.
    pub axes: Option<Axes>,
}

/// An arc of a sphere's limb that a mark covers: the angles about the
/// sphere's centre (radians, image axes) from `from` to `to`, the way of
/// increasing angle. A limb ray there reads the mark's edge, not the
/// limb's (see [`refit_uncovered`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoveredArc {
    /// Where the arc starts, radians.
    pub from: f64,
    /// Where it ends, radians (the arc is at most a half turn).
    pub to: f64,
}

impl CoveredArc {
    /// Whether the ray at `angle` (radians) crosses the arc.
    pub fn covers(&self, angle: f64) -> bool {
        use std::f64::consts::TAU;
        (angle - self.from).rem_euclid(TAU) <= (self.to - self.from).rem_euclid(TAU)
    }
}

/// A free ellipse's semi-axes and the major axis's direction, pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    /// Semi-major axis, pixels.
    pub major: f64,
    /// Semi-minor axis, pixels.
    pub minor: f64,
    /// Unit direction of the major axis (its sign is arbitrary).
    pub major_dir: DVec2,
}

impl Axes {
    /// The ellipse's semi-diameters along the unit direction `dir` and
    /// across it, pixels.
    pub fn along(&self, dir: DVec2) -> (f64, f64) {
        let c = dir.dot(self.major_dir);
        let s2 = (1.0 - c * c).max(0.0);
        let (ia, ib) = (self.major.powi(-2), self.minor.powi(-2));
        (
            (c * c * ia + s2 * ib).powf(-0.5),
            (s2 * ia + c * c * ib).powf(-0.5),
        )
    }
}

impl Circle {
    /// A circle given rather than fitted to an image (a crop's inscribed
    /// circle, a guess): full support, no residual, no ellipse.
    pub fn given(center: DVec2, radius: f64) -> Circle {
        Circle {
            center,
            radius,
            support: 1.0,
            rms: 0.0,
            edge_sigma: 0.0,
            error_px: 0.0,
            radius_error_px: 0.0,
            edge_width: 0.0,
            elongation: 0.0,
            axes: None,
        }
    }

    /// The width of its limb step that widens its scatter floor (see
    /// [`blur_width`]).
    pub fn blur_width(&self) -> f64 {
        blur_width(self.edge_width, self.support)
    }

    /// The half-width of the band a precise limb search needs around this
    /// outline: 4 px (a sub-pixel fit's reach after a good first guess)
    /// plus the ellipse's departure from its mean circle.
    pub fn band(&self) -> f64 {
        4.0 + self.elongation
    }
}

/// A circle refined at full resolution but refused, with the limits it
/// was held to: what a user needs to see why a sphere was not accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refused {
    /// The refined circle.
    pub circle: Circle,
    /// Largest limb RMS accepted for it, pixels
    /// ([`SphereOptions::rms_limit`] of its predicted edge scatter).
    pub rms_limit: f64,
    /// Smallest support accepted.
    pub min_support: f64,
    /// A larger circle it lies inside (then it is a sticker or highlight
    /// on that sphere, not a sphere), centre and radius in pixels.
    pub inside: Option<(DVec2, f64)>,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.circle;
        write!(
            f,
            "best candidate at ({:.1}, {:.1}) r {:.1} px: ",
            c.center.x, c.center.y, c.radius
        )?;
        if let Some((o, r)) = self.inside {
            write!(
                f,
                "inside a larger outline at ({:.1}, {:.1}) r {r:.1} px whose limb scatters too much",
                o.x, o.y
            )
        } else if c.support < self.min_support {
            write!(f, "limb support {:.2} < {:.2}", c.support, self.min_support)
        } else {
            write!(
                f,
                "limb rms {:.2} px > limit {:.2} px",
                c.rms, self.rms_limit
            )
        }
    }
}

/// Why no sphere was found.
#[derive(Debug, Clone, PartialEq)]
pub enum SphereError {
    /// Occurs when no accumulator peak refines into a circle with enough limb
    /// support; carries the best support reached and the threshold.
    NotFound {
        /// Best support of any candidate (0 if there was none).
        best_support: f64,
        /// Required support.
        min_support: f64,
        /// The best-supported candidate refined at full resolution, and the
        /// limits it was held to, if there was one.
        best: Option<Box<Refused>>,
    },
    /// Occurs when the image is too small for the radius range.
    ImageTooSmall {
        /// Width, pixels.
        width: usize,
        /// Height, pixels.
        height: usize,
    },
}

impl std::fmt::Display for SphereError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SphereError::NotFound { best: Some(b), .. } => write!(f, "no sphere found ({b})"),
            SphereError::NotFound {
                best_support,
                min_support,
                best: None,
            } => write!(
                f,
                "no sphere found (best limb support {best_support:.2}, need {min_support:.2})"
            ),
            SphereError::ImageTooSmall { width, height } => {
                write!(f, "image {width}x{height} is too small to hold a sphere")
            }
        }
    }
}

impl std::error::Error for SphereError {}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use crate::measure::image::Plane;

    use super::fit::fit_circle;
    use super::{Circle, HoughMethod, SphereError, SphereOptions, detect, track};

    fn disk(w: usize, h: usize, cu: f64, cv: f64, r: f64) -> Plane {
        // 8 × 8 supersampled coverage of a disk, 30 → 200 contrast.
        let mut data = vec![0.0f32; w * h];
        for v in 0..h {
            for u in 0..w {
                let mut cov = 0.0;
                for sy in 0..8 {
                    for sx in 0..8 {
                        let x = u as f64 - 0.5 + (sx as f64 + 0.5) / 8.0 - cu;
                        let y = v as f64 - 0.5 + (sy as f64 + 0.5) / 8.0 - cv;
                        if x * x + y * y < r * r {
                            cov += 1.0 / 64.0;
                        }
                    }
                }
                data[v * w + u] = 30.0 + 170.0 * cov as f32;
            }
        }
        Plane {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn circle_fit_is_exact_on_points_of_a_circle() {
        let pts: Vec<DVec2> = (0..40)
            .map(|i| {
                let t = i as f64 * 0.1; // an arc of 4 rad only
                DVec2::new(3.0 + 7.0 * t.cos(), -2.0 + 7.0 * t.sin())
            })
            .collect();
        let (c, r) = fit_circle(&pts).unwrap();
        assert!((c - DVec2::new(3.0, -2.0)).length() < 1e-9 && (r - 7.0).abs() < 1e-9);
    }

    #[test]
    fn weighted_circle_fit_leans_on_the_points_it_trusts() {
        // A circle of radius 24 read on its limb over half its turn (steps
        // of 55, as a lit limb) and 3 px inside over the other half (steps
        // of 10, a terminator): weights d² put the radius 0.56 px short and
        // the centre 0.79 px toward the limb read, equal weights 1.5 and 1.9 px.
        let (pts, w): (Vec<DVec2>, Vec<f64>) = (0..100)
            .map(|i| {
                let t = i as f64 / 100.0 * std::f64::consts::TAU;
                let (r, d) = if t < std::f64::consts::PI {
                    (24.0, 55.0)
                } else {
                    (21.0, 10.0)
                };
                (DVec2::new(50.0 + r * t.cos(), 40.0 + r * t.sin()), d * d)
            })
            .unzip();
        let (c, r) = super::fit::fit_circle_weighted(&pts, &w).unwrap();
        assert!((r - 23.44).abs() < 0.01, "weighted radius {r}");
        assert!((c - DVec2::new(50.0, 40.79)).length() < 0.05, "{c}");
        let (c, r) = fit_circle(&pts).unwrap();
        assert!((r - 22.5).abs() < 0.1, "equal weights: radius {r}");
        assert!(
            (c - DVec2::new(50.0, 41.9)).length() < 0.1,
            "equal weights: {c}"
        );
    }

    #[test]
    fn gradient_and_paper_hough_find_an_off_centre_disk() {
        let p = disk(150, 110, 61.3, 47.8, 30.0);
        for method in [HoughMethod::Gradient, HoughMethod::Paper] {
            let opts = SphereOptions {
                method,
                radius_px: Some((10.0, 50.0)),
                ..Default::default()
            };
            let c = detect(&p, &opts).unwrap();
            assert_eq!(c.len(), 1, "{method:?}: {c:?}");
            assert!(
                (c[0].center - DVec2::new(61.3, 47.8)).length() < 0.02,
                "{method:?}: {:?}",
                c[0]
            );
            assert!((c[0].radius - 30.0).abs() < 0.05, "{method:?}: {:?}", c[0]);
        }
    }

    #[test]
    fn a_dot_inside_a_refused_outline_is_not_a_sphere() {
        // A ball whose outline is bumpy (radius 40 ± 1 px, 7 lobes: limb rms
        // 0.7 px, over the 0.6 px limit) with a bright dot of 10 px inside.
        // The dot alone is a clean circle, but it is a mark on the ball.
        let (w, h) = (130usize, 110usize);
        let (cx, cy) = (63.0f64, 54.0f64);
        let data = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f64 - cx, (i / w) as f64 - cy);
                let r = 40.0 + (7.0 * v.atan2(u)).sin();
                let (du, dv) = (u - 12.0, v + 6.0);
                if du * du + dv * dv < 100.0 {
                    250.0
                } else if u * u + v * v < r * r {
                    120.0
                } else {
                    30.0
                }
            })
            .collect();
        let p = Plane {
            width: w,
            height: h,
            data,
        };
        match detect(&p, &SphereOptions::default()) {
            Err(SphereError::NotFound { best: Some(b), .. }) => {
                let (o, r) = b.inside.unwrap_or_else(|| panic!("{b:?}"));
                assert!((o - DVec2::new(cx, cy)).length() < 1.0 && (r - 40.0).abs() < 1.0);
                assert!(b.circle.radius < 25.0, "{b:?}");
                assert!(b.to_string().contains("inside a larger outline"), "{b}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn blank_image_reports_not_found() {
        let p = Plane {
            width: 64,
            height: 48,
            data: vec![17.0; 64 * 48],
        };
        assert!(matches!(
            detect(&p, &SphereOptions::default()),
            Err(SphereError::NotFound { .. })
        ));
    }

    #[test]
    fn tracking_follows_a_moved_disk() {
        let p = disk(120, 100, 52.0, 50.0, 25.0);
        let prev = Circle::given(DVec2::new(49.0, 48.5), 24.0);
        let c = track(&p, &prev, &SphereOptions::default()).unwrap();
        assert!((c.center - DVec2::new(52.0, 50.0)).length() < 0.02);
    }
}

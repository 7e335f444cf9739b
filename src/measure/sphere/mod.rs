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
use nalgebra::{Matrix3, Vector3};

use super::planes::{Luma, Plane, RingPatch};

mod edges;
mod fit;
mod hough;
mod limb;
mod peaks;
mod track;

use edges::*;
use fit::*;
use hough::*;
use limb::*;
use peaks::*;

pub use fit::fit_circle;
pub use limb::{limb_points, refine, refine_from};
pub use track::{track, track_sized};

/// Which Hough accumulator to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoughMethod {
    /// Full (a, b, r) voting, the paper's baseline (slow, memory-hungry).
    Paper,
    /// Votes along the edge gradient into (a, b) (fast, the default).
    Gradient,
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
}

impl SphereOptions {
    /// The largest RMS scatter accepted for a limb whose scatter predicted
    /// from the noise and its contrast is `edge_sigma` px: texture and
    /// sticker edges that happen to fit a circle scatter by a pixel or
    /// more whatever the noise, a real limb by what its noise explains.
    /// The factor 2.5 covers shading and the sampling of the profile
    /// (measured: limb rms 0.9–1.6 × predicted on noisy renders of σ 5–20 DN).
    pub fn rms_limit(&self, edge_sigma: f64) -> f64 {
        self.max_rms_px.max(2.5 * edge_sigma)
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
    /// Half the difference of the outline's axes when it was fitted as an
    /// ellipse (a pinhole's image of a sphere off the axis), pixels; 0 for
    /// a circle. `radius` is then the axes' geometric mean.
    pub elongation: f64,
}

impl Circle {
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
        best: Option<Refused>,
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

/// Whether a circle (`center`, `radius`) is explained by the accepted sphere
/// `f`: its centre lies inside `f` (a sticker or highlight on it, or the
/// same sphere), or it is a small circle straddling `f`'s limb (a sticker
/// cut by the limb, whose fit takes in a piece of the limb). A neighbour
/// touching `f` has its centre a whole radius outside and is kept.
fn covered(f: &Circle, center: DVec2, radius: f64) -> bool {
    let d = (f.center - center).length();
    d < f.radius || (radius < 0.5 * f.radius && d < f.radius + 0.25 * radius)
}

/// The full-resolution luminance as a plane (for the finest octave).
fn full_plane<L: Luma>(luma: &L) -> Plane {
    let (w, h) = luma.dims();
    let mut data = vec![0.0f32; w * h];
    for (v, row) in data.chunks_exact_mut(w).enumerate() {
        luma.luma_row(v, 0, row);
    }
    Plane {
        width: w,
        height: h,
        data,
    }
}

/// Finds every sphere in a frame's luminance.
///
/// Radii are searched an octave at a time on an image pyramid: radii in
/// `[4s, 8s]` px on the level downsampled `s`× (s = 1, 2, 4, …), so every
/// octave costs about the same few votes per edge point, and large spheres
/// are found on small images.
///
/// # Errors
/// [`SphereError::NotFound`] with the best support reached, or
/// [`SphereError::ImageTooSmall`].
///
/// # Examples
/// ```
/// use spinbench::measure::{planes::Plane, sphere::{detect, SphereOptions}};
/// // A bright disk of radius 12 px centred at (20.3, 17.6) on a dark 48 × 40 image.
/// let (w, h) = (48, 40);
/// let data = (0..w * h)
///     .map(|i| {
///         let (u, v) = ((i % w) as f64 - 20.3, (i / w) as f64 - 17.6);
///         if u * u + v * v < 144.0 { 200.0 } else { 20.0 }
///     })
///     .collect();
/// let found = detect(&Plane { width: w, height: h, data }, &SphereOptions::default()).unwrap();
/// assert!((found[0].center.x - 20.3).abs() < 0.3 && (found[0].radius - 12.0).abs() < 0.5);
/// ```
pub fn detect<L: Luma>(luma: &L, opts: &SphereOptions) -> Result<Vec<Circle>, SphereError> {
    let (w, h) = luma.dims();
    let short = w.min(h);
    let (rmin, rmax) = opts.radius_px.unwrap_or((8.0, short as f64 / 2.0));
    let rmin = rmin.max(3.0);
    if short < 8 || rmax < rmin {
        return Err(SphereError::ImageTooSmall {
            width: w,
            height: h,
        });
    }
    let pyramid = pyramid(luma, short, rmin, rmax);
    let candidates = candidates(&pyramid, rmin, rmax, opts);
    let (found, refused, best_support) =
        refine_candidates(luma, &pyramid, candidates, (rmin, rmax), opts);
    let (found, dropped) = drop_marks_inside(found, &refused, opts);
    if found.is_empty() {
        let best = dropped.into_iter().next().or_else(|| {
            refused
                .into_iter()
                .max_by(|a, b| a.circle.support.total_cmp(&b.circle.support))
        });
        return Err(SphereError::NotFound {
            best_support,
            min_support: opts.min_support,
            best,
        });
    }
    Ok(found)
}

/// Detection step 1: the pyramid, (scale, plane) from scale 2 up (scale 1
/// only when radii below 8 px are wanted), as far as the largest radius
/// needs.
fn pyramid<L: Luma>(luma: &L, short: usize, rmin: f64, rmax: f64) -> Vec<(f64, Plane)> {
    let mut pyramid: Vec<(f64, Plane)> = Vec::new();
    if rmin < 8.0 {
        pyramid.push((1.0, full_plane(luma)));
    }
    let mut scale = 2.0f64;
    let mut plane = luma.half();
    loop {
        let done = 16.0 * scale >= rmax || short as f64 / (2.0 * scale) < 16.0;
        let next = (!done).then(|| plane.half());
        pyramid.push((scale, plane));
        match next {
            Some(p) => plane = p,
            None => break,
        }
        scale *= 2.0;
    }
    pyramid
}

/// Detection step 2: circle candidates per level, (level index, u, v, r)
/// in that level's pixels, from the level's edges and accumulator.
fn candidates(
    pyramid: &[(f64, Plane)],
    rmin: f64,
    rmax: f64,
    opts: &SphereOptions,
) -> Vec<(usize, f64, f64, f64)> {
    let mut candidates: Vec<(usize, f64, f64, f64)> = Vec::new();
    for (k, (scale, plane)) in pyramid.iter().enumerate() {
        // Each level searches radii of 4–16 of its pixels: octaves overlap.
        let (lo, hi) = (4.0 * scale, 16.0 * scale);
        if hi <= rmin || lo > rmax {
            continue;
        }
        let (crmin, crmax) = (
            (lo.max(rmin) / scale - 1.0).max(2.0),
            hi.min(rmax) / scale + 1.0,
        );
        let e = edges(plane, opts.edge_fraction);
        match opts.method {
            HoughMethod::Gradient => {
                let (acc, voted) =
                    accumulate_gradient(plane.width, plane.height, &e, crmin as f32, crmax as f32);
                let grid = EdgeGrid::new(&e, plane.width, plane.height, crmax as f32 + 1.0);
                for (a, b, _) in peaks(
                    &acc,
                    &voted,
                    plane.width,
                    plane.height,
                    2 * opts.max_spheres,
                ) {
                    if let Some((r, cover)) =
                        radius_at(&grid, a as f32, b as f32, crmin as f32, crmax as f32)
                    {
                        // Coarse support: the share of the circle with radial edges on it.
                        if cover >= opts.min_support {
                            candidates.push((k, a as f64, b as f64, r as f64));
                        }
                    }
                }
            }
            HoughMethod::Paper => {
                let found = paper_circles(
                    plane.width,
                    plane.height,
                    &e,
                    crmin.floor() as usize,
                    crmax.ceil() as usize,
                    opts.max_spheres,
                );
                candidates.extend(found.into_iter().map(|(a, b, r)| (k, a, b, r)));
            }
        }
    }
    candidates
}

/// Detection step 3: candidates refined, largest first, into accepted
/// circles; with the refused ones and the best support reached.
fn refine_candidates<L: Luma>(
    luma: &L,
    pyramid: &[(f64, Plane)],
    mut candidates: Vec<(usize, f64, f64, f64)>,
    (rmin, rmax): (f64, f64),
    opts: &SphereOptions,
) -> (Vec<Circle>, Vec<Refused>, f64) {
    // Largest candidates first; a candidate whose centre lies inside an
    // accepted sphere is a sticker or highlight on it (spheres do not
    // interpenetrate, and one hidden that far is lost anyway), so it is
    // skipped before paying for its refinement. Refinement runs on the
    // candidate's own level first (cheap, and it rejects most false peaks),
    // then at full resolution.
    let full = |k: usize, x: f64| x * pyramid[k].0 + (pyramid[k].0 - 1.0) / 2.0;
    candidates.sort_by(|x, y| (y.3 * pyramid[y.0].0).total_cmp(&(x.3 * pyramid[x.0].0)));
    let mut found: Vec<Circle> = Vec::new();
    let mut best_support = 0.0f64;
    let mut refused: Vec<Refused> = Vec::new();
    let mut judged: Vec<(DVec2, f64)> = Vec::new();
    for (k, a, b, r) in candidates {
        let (guess, gr) = (DVec2::new(full(k, a), full(k, b)), r * pyramid[k].0);
        // (A failed try does not block a candidate of another level there:
        // each level sees the same sphere at a different blur.)
        if found
            .iter()
            .any(|f| (f.center - guess).length() < f.radius.max(0.5 * gr))
        {
            continue;
        }
        // The Hough peak can be off by a good part of the band when one side
        // of the limb is too dark to give edges: the coarse pass is repeated
        // around its own fit (up to three passes) while that still moves.
        let mut first: Option<Circle> = None;
        for _ in 0..3 {
            let (at, rr) = first.map_or((DVec2::new(a, b), r), |c| (c.center, c.radius));
            let band = (0.35 * rr).max(2.0);
            let Some(next) = refine_once(&pyramid[k].1, at, rr, band, Pass::Coarse, opts) else {
                break;
            };
            if let Some(c) = first
                && (next.center - c.center).length() + (next.radius - c.radius).abs() < 0.25
            {
                break;
            }
            first = Some(next);
        }
        // A coarse circle must already be a clean one (in its level's pixels)
        // and stay near the radius its level searched.
        let Some(mut c) = first
            .filter(|c| c.rms <= 2.0 * opts.rms_limit(c.edge_sigma) && c.radius < 1.5 * r + 2.0)
        else {
            continue;
        };
        // Down the pyramid, one level at a time, to the finest level where
        // the circle spans at most 32 px: each level halves the error of the
        // one above, so its band can stay narrow (a hop of several levels at
        // once lands poorly when the limb has little contrast).
        let mut kk = k;
        while kk > 0 && c.radius * pyramid[kk].0 / pyramid[kk - 1].0 <= 32.0 {
            let ratio = pyramid[kk].0 / pyramid[kk - 1].0;
            let center = c.center * ratio + DVec2::splat((ratio - 1.0) / 2.0);
            match refine_once(
                &pyramid[kk - 1].1,
                center,
                c.radius * ratio,
                (1.5 * ratio).max(4.0),
                Pass::Coarse,
                opts,
            ) {
                Some(next) if next.rms <= 2.0 * opts.rms_limit(next.edge_sigma) => {
                    c = next;
                    kk -= 1;
                }
                // Keep this level's circle; the wider band below covers it.
                _ => break,
            }
        }
        let k = kk;
        let s0 = pyramid[k].0;
        let center = c.center * s0 + DVec2::splat((s0 - 1.0) / 2.0);
        let radius = c.radius * s0;
        // Skip what full resolution has already judged: a circle inside an
        // accepted sphere, or one another level's candidate refined to.
        if found
            .iter()
            .any(|f| f.radius >= 0.7 * radius && covered(f, center, radius))
            || judged.iter().any(|(jc, jr): &(DVec2, f64)| {
                (*jc - center).length() < 0.1 * jr && (jr - radius).abs() < 0.1 * jr
            })
        {
            continue;
        }
        judged.push((center, radius));
        // Then full resolution, with a band covering that level's uncertainty.
        let band = (1.5 * s0 + 0.1 * radius).max(6.0);
        let fin = refine_from(luma, center, radius, band, opts);
        let Some(c) = fin else {
            continue;
        };
        if c.radius < rmin * 0.9 || c.radius > rmax * 1.1 {
            continue;
        }
        best_support = best_support.max(c.support);
        let limit = opts.rms_limit(c.edge_sigma);
        // A real limb is a clean circle; texture and sticker edges that
        // happen to fit one scatter by a pixel or more.
        if c.support >= opts.min_support
            && c.rms <= limit
            && !found.iter().any(|f| covered(f, c.center, c.radius))
        {
            // A larger sphere explains smaller circles accepted before it.
            found.retain(|f| !covered(&c, f.center, f.radius));
            found.push(c);
            if found.len() >= opts.max_spheres {
                break;
            }
        } else if !found.iter().any(|f| covered(f, c.center, c.radius)) {
            let r = Refused {
                circle: c,
                rms_limit: limit,
                min_support: opts.min_support,
                inside: None,
            };
            if refused
                .iter()
                .all(|x: &Refused| (x.circle.center - c.center).length() > 1.0)
            {
                refused.push(r);
            }
        }
    }
    (found, refused, best_support)
}

/// Detection step 4: accepted circles that are marks on a larger sphere
/// dropped (returned beside the kept ones, as refusals that say so).
fn drop_marks_inside(
    mut found: Vec<Circle>,
    refused: &[Refused],
    opts: &SphereOptions,
) -> (Vec<Circle>, Vec<Refused>) {
    // Never a sticker for a sphere: a small circle inside a larger outline
    // that is well supported and nearly clean (within twice its limit: a
    // limb half lost in the background, say) is a mark on that sphere.
    let near_miss: Vec<Circle> = refused
        .iter()
        .filter(|x| x.circle.support >= opts.min_support && x.circle.rms <= 2.0 * x.rms_limit)
        .map(|x| x.circle)
        .collect();
    let mut dropped: Vec<Refused> = Vec::new();
    found.retain(|f| {
        let outer = near_miss
            .iter()
            .find(|m| m.radius > 1.5 * f.radius && (m.center - f.center).length() < m.radius);
        if let Some(m) = outer {
            dropped.push(Refused {
                circle: *f,
                rms_limit: opts.rms_limit(f.edge_sigma),
                min_support: opts.min_support,
                inside: Some((m.center, m.radius)),
            });
        }
        outer.is_none()
    });
    (found, dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let prev = Circle {
            center: DVec2::new(49.0, 48.5),
            radius: 24.0,
            support: 1.0,
            rms: 0.0,
            edge_sigma: 0.0,
            elongation: 0.0,
        };
        let c = track(&p, &prev, &SphereOptions::default()).unwrap();
        assert!((c.center - DVec2::new(52.0, 50.0)).length() < 0.02);
    }
}

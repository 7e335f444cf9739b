//! The lens from the recording itself: a pinhole camera's focal length in
//! pixels, estimated from how rigidly the marks move (our addition; the
//! paper assumes the orthographic lift of §2.2 throughout).
//!
//! Takes, per frame, a sphere's outline and the image positions of its
//! whole marks (their surface centres, with track ids); gives the focal
//! length whose lift makes the marks move most like points fixed on one
//! rigid sphere, with a 95 % interval, or says the frames do not pin it.
//!
//! Why it matters: a camera at distance D from a ball of radius R sees less
//! than a hemisphere and magnifies the disc's middle relative to its limb;
//! the orthographic lift then reads window speeds about R/D high (a real
//! table-tennis recording at D ≈ 14 R: 7 %), and off the optical axis it
//! also tilts the view direction. What pins the lens: under the wrong lift
//! the angles between marks change as they cross the disc, which no
//! rotation explains. Over a turn that misfit is pixels, against centroids
//! good to a tenth of one.
//!
//! How, for a candidate `u = 1/f` (`u = 0` is the orthographic lift):
//! 1. every mark is lifted through the pinhole about the principal point
//!    (the outline's tangent cone gives the sphere's direction and
//!    distance);
//! 2. the frames' orientations and the marks' body directions are fitted
//!    by alternating Kabsch rotations and averages (a bundle adjustment on
//!    the sphere; frames with fewer than 2 marks known from earlier frames
//!    start a new segment);
//! 3. the misfit is measured where the noise is: each fitted mark projected
//!    back into the image, in pixels.
//!
//! The misfit is searched on a grid of `u` and refined by a parabola. Its
//! interval comes from a jackknife over blocks of frames, not from the
//! curvature alone: a mark's centroid errors are correlated along its
//! track, so counting every sighting as independent would claim too much.

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use crate::geom::Pinhole;
use crate::stats::Z_975;

use super::lift::{Lifter, SphereLift};
use super::sphere::Circle;

mod outline;
mod rigidity;

pub use outline::estimate_from_outline;
pub use rigidity::estimate_focal;

/// One frame of one sphere, as the lens estimate sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct LensFrame {
    /// The outline (centre, equal-area radius, elongation), pixels.
    pub circle: Circle,
    /// The whole marks: (track id, surface centre's image position in pixels).
    pub marks: Vec<(usize, DVec2)>,
}

/// What the frames said about the lens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensVerdict {
    /// The frames pin a finite focal length: the lift uses it.
    Pinned,
    /// The frames agree with a telecentric lens (or a camera so far away
    /// that the orthographic lift is within the interval's error).
    Telecentric,
    /// The frames cannot tell: too few marks, frames or turn.
    Unpinned,
}

impl LensVerdict {
    /// The word used in tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            LensVerdict::Pinned => "pinned",
            LensVerdict::Telecentric => "telecentric",
            LensVerdict::Unpinned => "unpinned",
        }
    }
}

/// What pinned the focal length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensEvidence {
    /// The marks' rigidity over the frames (this module).
    Rigidity,
    /// The outlines' stretch along the line to the principal point
    /// ([`estimate_from_outline`]).
    Outline,
    /// The marks' rigidity and the outlines' stretch, combined.
    RigidityAndOutline,
    /// The ball's turns (its image repeating, [`recurrence`](super::recurrence)):
    /// the focal length whose windows read the turns' |ω|.
    Recurrence,
}

impl LensEvidence {
    /// The word used in tables and messages.
    pub fn name(self) -> &'static str {
        match self {
            LensEvidence::Rigidity => "rigidity",
            LensEvidence::Outline => "outline",
            LensEvidence::RigidityAndOutline => "rigidity+outline",
            LensEvidence::Recurrence => "recurrence",
        }
    }
}

/// A focal-length estimate with its interval and evidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocalEstimate {
    /// The verdict.
    pub verdict: LensVerdict,
    /// What the verdict rests on.
    pub evidence: LensEvidence,
    /// The best focal length, pixels (infinite for the orthographic lift).
    pub focal_px: f64,
    /// 95 % interval of the focal length, pixels: `(short, long)`; `long`
    /// is infinite when a telecentric lens is within it.
    pub interval_px: (f64, f64),
    /// Frames that gave evidence (2 or more marks linked).
    pub frames: usize,
    /// Mark sightings used.
    pub sightings: usize,
    /// Tracks used (each seen in 3 or more frames).
    pub tracks: usize,
    /// RMS reprojection misfit at the best focal length, pixels.
    pub rms_px: f64,
    /// The same for the orthographic lift, pixels.
    pub rms_orthographic_px: f64,
    /// How far |ω| from the orthographic lift may be off for a lens at the
    /// interval's short end (about R/D = r/f for the largest sphere, as a
    /// fraction): 0 when nothing could be said.
    pub orthographic_error: f64,
    /// What the marks' rigidity alone said.
    pub rigidity: Reading,
    /// What the outlines alone said ([`estimate_from_outline`]).
    pub outline: Reading,
}

/// What one kind of evidence said about the focal length by itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Its verdict.
    pub verdict: LensVerdict,
    /// Its focal length, pixels (infinite when not pinned).
    pub focal_px: f64,
    /// Its 95 % interval, pixels: `(short, long)`.
    pub interval_px: (f64, f64),
    /// Frames it used.
    pub frames: usize,
}

impl Reading {
    /// Nothing said.
    pub fn unpinned() -> Reading {
        Reading {
            verdict: LensVerdict::Unpinned,
            focal_px: f64::INFINITY,
            interval_px: (0.0, f64::INFINITY),
            frames: 0,
        }
    }
}

impl FocalEstimate {
    /// Nothing pinned yet: no frames, an infinite focal length, an
    /// orthographic error bound of 0 (the caller sets its own).
    pub fn unpinned() -> FocalEstimate {
        FocalEstimate {
            verdict: LensVerdict::Unpinned,
            evidence: LensEvidence::Rigidity,
            focal_px: f64::INFINITY,
            interval_px: (0.0, f64::INFINITY),
            frames: 0,
            sightings: 0,
            tracks: 0,
            rms_px: f64::NAN,
            rms_orthographic_px: f64::NAN,
            orthographic_error: 0.0,
            rigidity: Reading::unpinned(),
            outline: Reading::unpinned(),
        }
    }

    /// The lifter to measure with: the pinned pinhole, else orthographic.
    pub fn lifter(&self, principal: DVec2) -> Lifter {
        match self.verdict {
            LensVerdict::Pinned => {
                Lifter::Pinhole(Pinhole::from_focal_px(self.focal_px, principal))
            }
            _ => Lifter::Orthographic,
        }
    }
}

/// Options of the lens estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensOptions {
    /// The largest `r / f` considered (a sphere of image radius r seen
    /// through focal length f is about f / r radii away): 0.4, a camera 2.5
    /// radii from the ball.
    pub max_radius_over_focal: f64,
    /// Grid steps between 0 and that bound. Default 24.
    pub steps: usize,
    /// Blocks of frames for the jackknife. Default 6.
    pub blocks: usize,
}

impl Default for LensOptions {
    fn default() -> Self {
        LensOptions {
            max_radius_over_focal: 0.4,
            steps: 24,
            blocks: 6,
        }
    }
}

/// The lift of one frame for a candidate `u = 1/f` about `principal`: the
/// orthographic lift at `u = 0`, else the pinhole's, the sphere placed on
/// the tangent cone whose image has the outline's centre and equal-area
/// radius (see [`cone_of_outline`]).
pub fn lift_at(circle: &Circle, u: f64, principal: DVec2) -> SphereLift {
    let ortho = Lifter::Orthographic.for_circle(circle);
    if u <= 0.0 {
        return ortho;
    }
    let camera = Pinhole::from_focal_px(1.0 / u, principal);
    match cone_of_outline(&camera, circle.center, circle.radius) {
        Some((axis, half)) => SphereLift::Pinhole {
            camera,
            center: axis / half.sin(),
        },
        None => ortho,
    }
}

/// The tangent cone (unit axis from the camera centre, half-angle in
/// radians) of a sphere whose image through `camera` is an ellipse centred
/// at `center` with equal-area radius `g` pixels. With the axis at angle α
/// from the optical axis and half-angle β, the ellipse's radial extremes lie
/// at `f tan(α ± β)` from the principal point, so its centre is at
/// `f (tan(α+β) + tan(α−β)) / 2`, its semi-major axis `a = f (tan(α+β) −
/// tan(α−β)) / 2` and its semi-minor `b = f sin β / sqrt(cos²α − sin²β)`;
/// Newton's method solves centre and `sqrt(a b) = g` for α and β. A circle
/// fitted to the outline has the ellipse's centre and, to (a−b)²/8ab, its
/// equal-area radius, so this needs no ellipse fit.
pub fn cone_of_outline(camera: &Pinhole, center: DVec2, g: f64) -> Option<(DVec3, f64)> {
    let f = camera.focal_px();
    let off = center - camera.principal;
    let rho = off.length();
    let dir = off.try_normalize().unwrap_or(DVec2::X);
    let model = |al: f64, be: f64| -> Option<(f64, f64)> {
        let (tp, tm) = ((al + be).tan(), (al - be).tan());
        let q = al.cos().powi(2) - be.sin().powi(2);
        if !(q > 0.0 && al + be < std::f64::consts::FRAC_PI_2) {
            return None;
        }
        let a = 0.5 * f * (tp - tm);
        let b = f * be.sin() / q.sqrt();
        Some((0.5 * f * (tp + tm) - rho, (a * b).sqrt() - g))
    };
    let mut al = (rho / f).atan();
    let mut be = (g / f).atan() * al.cos();
    for _ in 0..12 {
        let (r1, r2) = model(al, be)?;
        let h = 1e-7;
        let (a1, a2) = model(al + h, be)?;
        let (b1, b2) = model(al, be + h)?;
        let j = [
            [(a1 - r1) / h, (b1 - r1) / h],
            [(a2 - r2) / h, (b2 - r2) / h],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !(det.abs() > 1e-12) {
            return None;
        }
        let da = (r1 * j[1][1] - r2 * j[0][1]) / det;
        let db = (j[0][0] * r2 - j[1][0] * r1) / det;
        al = (al - da).max(0.0);
        be -= db;
        if !(be > 0.0) {
            return None;
        }
        if da.abs() + db.abs() < 1e-13 {
            break;
        }
    }
    let axis = DVec3::new(dir.x * al.sin(), -dir.y * al.sin(), -al.cos());
    Some((axis, be))
}

/// The marks' rigidity and the outlines' stretch together, for spheres
/// whose largest image radius is `r_max` pixels: each alone where the
/// other said nothing; else their inverse-variance mean in `u = 1/f`, its
/// interval theirs combined where they overlap, and where they do not
/// (something stretches the outlines or bends the marks that the pinhole
/// does not), both their intervals spanned.
pub fn with_outline(rigidity: FocalEstimate, outline: Reading, r_max: f64) -> FocalEstimate {
    let mut e = FocalEstimate {
        outline,
        ..rigidity
    };
    if outline.verdict == LensVerdict::Unpinned {
        return e;
    }
    // (u, u interval) of a reading.
    let in_u = |r: &Reading| {
        let (short, long) = r.interval_px;
        (r.focal_px.recip(), (long.recip(), short.recip()))
    };
    let (uo, io) = in_u(&outline);
    let (u, (lo, hi)) = if rigidity.verdict == LensVerdict::Unpinned {
        e.evidence = LensEvidence::Outline;
        (uo, io)
    } else {
        e.evidence = LensEvidence::RigidityAndOutline;
        let (ur, ir) = in_u(&rigidity.rigidity);
        let var = |i: (f64, f64)| ((i.1 - i.0) / 3.92).powi(2).max(1e-30);
        let (wr, wo) = (var(ir).recip(), var(io).recip());
        let u = (wr * ur + wo * uo) / (wr + wo);
        let sigma = (wr + wo).recip().sqrt();
        if ir.0 <= io.1 && io.0 <= ir.1 {
            (u, (u - Z_975 * sigma, u + Z_975 * sigma))
        } else {
            (u, (ir.0.min(io.0), ir.1.max(io.1)))
        }
    };
    e.verdict = if lo > 0.0 {
        LensVerdict::Pinned
    } else {
        LensVerdict::Telecentric
    };
    e.focal_px = if e.verdict == LensVerdict::Pinned {
        u.recip()
    } else {
        f64::INFINITY
    };
    e.interval_px = (
        hi.recip(),
        if lo > 0.0 { lo.recip() } else { f64::INFINITY },
    );
    e.orthographic_error = r_max * hi.max(0.0);
    e
}

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use crate::geom::Pinhole;
    use crate::measure::sphere::Circle;

    use super::{
        FocalEstimate, LensEvidence, LensFrame, LensOptions, LensVerdict, Reading, estimate_focal,
        estimate_from_outline, with_outline,
    };

    /// Marks on a unit sphere turning about `axis`, seen through a pinhole
    /// of focal `f` px from `dist` radii, the sphere `offset` px off the
    /// principal point; image radius about `r_px`.
    fn frames(f: f64, dist: f64, offset: DVec2, noise: f64, n: usize) -> Vec<LensFrame> {
        let principal = DVec2::new(639.5, 511.5);
        let camera = Pinhole::from_focal_px(f, principal);
        // Sphere centre in camera frame (sphere radii), its centre's ray
        // through principal + offset.
        let ray = camera.ray(principal + offset);
        let center = ray * dist;
        let axis = DVec3::new(0.3, 0.9, 0.2).normalize();
        let marks: Vec<DVec3> = (0..16)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 16.0;
                let phi = i as f64 * 2.399963;
                let s = (1.0 - z * z).sqrt();
                DVec3::new(s * phi.cos(), s * phi.sin(), z)
            })
            .collect();
        let mut rng = 12345u64;
        let mut gauss = move || {
            // Box–Muller from a small LCG (deterministic).
            let mut uni = || {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (uni(), uni());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        (0..n)
            .map(|k| {
                let q = glam::DQuat::from_axis_angle(axis, 0.15 * k as f64);
                let mut visible = Vec::new();
                for (t, m) in marks.iter().enumerate() {
                    let d = q * *m;
                    // Whole and within 70 degrees of the view direction.
                    if d.dot(-ray) > 20f64.to_radians().sin() + 1.0 / dist
                        && let Some(p) = camera.project(center + d)
                    {
                        visible.push((t, p + DVec2::new(gauss(), gauss()) * noise));
                    }
                }
                // The outline: the exact cone's image, as its centre and radius.
                let half = (1.0 / dist).asin();
                let e1 = ray.any_orthonormal_vector();
                let e2 = ray.cross(e1);
                let limb: Vec<DVec2> = (0..1440)
                    .filter_map(|i| {
                        let a = i as f64 / 1440.0 * std::f64::consts::TAU;
                        let r = ray * half.cos() + (e1 * a.cos() + e2 * a.sin()) * half.sin();
                        camera.project(r)
                    })
                    .collect();
                // The ellipse: its major axis on the radial line.
                let radial = offset.try_normalize().unwrap_or(DVec2::X);
                let along = |p: &DVec2| (*p - principal).dot(radial);
                let s0 = limb.iter().map(along).fold(f64::INFINITY, f64::min);
                let s1 = limb.iter().map(along).fold(f64::NEG_INFINITY, f64::max);
                let c = principal + radial * 0.5 * (s0 + s1);
                let a = 0.5 * (s1 - s0);
                let b = limb
                    .iter()
                    .map(|p| (*p - c).perp_dot(radial).abs())
                    .fold(0.0, f64::max);
                LensFrame {
                    circle: Circle {
                        center: c,
                        radius: (a * b).sqrt(),
                        support: 1.0,
                        rms: 0.0,
                        edge_sigma: 0.0,
                        error_px: 0.0,
                        radius_error_px: 0.0,
                        edge_width: 0.0,
                        elongation: 0.5 * (a - b),
                        // The free ellipse, its axes read to 0.05 px.
                        axes: Some(crate::measure::sphere::Axes {
                            major: a + 0.05 * gauss(),
                            minor: b + 0.05 * gauss(),
                            major_dir: radial,
                        }),
                    },
                    marks: visible,
                }
            })
            .collect()
    }

    #[test]
    fn a_close_camera_is_pinned_near_its_focal_length() {
        // D = 14 radii, f = 1200 px (r about 86 px), 270 px off centre,
        // centroids good to 0.15 px: the recording the issue measured.
        let f = 1200.0;
        let fr = frames(f, 14.0, DVec2::new(230.0, 140.0), 0.15, 120);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_eq!(e.verdict, LensVerdict::Pinned, "{e:?}");
        assert!((e.focal_px / f - 1.0).abs() < 0.05, "{e:?}");
        assert!(e.interval_px.0 < f && f < e.interval_px.1, "{e:?}");
        assert!(
            e.rms_px < 0.5 && e.rms_orthographic_px > 3.0 * e.rms_px,
            "{e:?}"
        );
    }

    #[test]
    fn a_distant_camera_is_not_called_close() {
        // D = 400 radii: as good as telecentric.
        let fr = frames(40000.0, 400.0, DVec2::new(100.0, -80.0), 0.15, 120);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_ne!(e.verdict, LensVerdict::Pinned, "{e:?}");
        assert!(e.orthographic_error < 0.02, "{e:?}");
    }

    #[test]
    fn the_outlines_stretch_pins_a_close_camera_and_not_a_distant_one() {
        let principal = DVec2::new(639.5, 511.5);
        let opts = LensOptions::default();
        for (f, dist, off) in [
            (1200.0, 14.0, 270.0),
            (600.0, 8.0, 150.0),
            (2000.0, 30.0, 300.0),
        ] {
            let fr = frames(f, dist, DVec2::new(0.8, 0.6) * off, 0.15, 120);
            let r = estimate_from_outline(&[fr], principal, &opts);
            assert_eq!(r.verdict, LensVerdict::Pinned, "{f}: {r:?}");
            assert!((r.focal_px / f - 1.0).abs() < 0.03, "{f}: {r:?}");
            assert!(r.interval_px.0 < f && f < r.interval_px.1, "{f}: {r:?}");
        }
        // 400 radii: the stretch is 1e-6, far below what a limb shows.
        let fr = frames(40000.0, 400.0, DVec2::new(100.0, -80.0), 0.15, 120);
        let r = estimate_from_outline(&[fr], principal, &opts);
        assert_ne!(r.verdict, LensVerdict::Pinned, "{r:?}");
        // A ball on the axis has no stretch to read.
        let fr = frames(1200.0, 14.0, DVec2::new(0.5, 0.3), 0.15, 120);
        let r = estimate_from_outline(&[fr], principal, &opts);
        assert_ne!(r.verdict, LensVerdict::Pinned, "{r:?}");
    }

    #[test]
    fn rigidity_and_outline_that_disagree_span_both() {
        let fr = frames(1200.0, 14.0, DVec2::new(230.0, 140.0), 0.15, 120);
        let principal = DVec2::new(639.5, 511.5);
        let rigidity = estimate_focal(&[fr], principal, &LensOptions::default());
        let near = Reading {
            verdict: LensVerdict::Pinned,
            focal_px: 1190.0,
            interval_px: (1150.0, 1240.0),
            frames: 100,
        };
        let both = with_outline(rigidity, near, 86.0);
        assert_eq!(both.evidence, LensEvidence::RigidityAndOutline);
        let (lo, hi) = both.interval_px;
        assert!(lo > rigidity.interval_px.0.min(1150.0) - 1.0, "{both:?}");
        assert!(
            hi - lo < rigidity.interval_px.1 - rigidity.interval_px.0,
            "{both:?}"
        );
        let far = Reading {
            focal_px: 2000.0,
            interval_px: (1900.0, 2100.0),
            ..near
        };
        let both = with_outline(rigidity, far, 86.0);
        assert!(
            both.interval_px.0 <= rigidity.interval_px.0 && both.interval_px.1 >= 2100.0 - 1e-6,
            "{both:?}"
        );
        // The outline alone where the marks said nothing.
        let none = FocalEstimate {
            verdict: LensVerdict::Unpinned,
            ..rigidity
        };
        let alone = with_outline(none, near, 86.0);
        assert_eq!(alone.evidence, LensEvidence::Outline);
        assert!((alone.focal_px - 1190.0).abs() < 1e-6, "{alone:?}");
    }

    #[test]
    fn a_few_frames_do_not_pin_the_lens() {
        let fr = frames(1200.0, 14.0, DVec2::new(230.0, 140.0), 0.3, 6);
        let e = estimate_focal(&[fr], DVec2::new(639.5, 511.5), &LensOptions::default());
        assert_eq!(e.verdict, LensVerdict::Unpinned, "{e:?}");
    }
}

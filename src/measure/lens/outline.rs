//! The outline as lens evidence: through a pinhole, a sphere off the
//! optical axis images as an ellipse stretched along the radial line; the
//! stretch against the distance from the principal point gives `1/f`.

// `!(x > 0.0)` is meant: it is true for NaN too, which is refused with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;

use crate::geom::Pinhole;
use crate::stats::Z_975;

use super::{LensFrame, LensOptions, LensVerdict, Reading, cone_of_outline};

/// Fewest frames with a free ellipse for an outline estimate.
const MIN_OUTLINES: usize = 8;

/// The least error of an outline's axes' difference, pixels (see
/// `sphere_outline`).
const STRETCH_FLOOR_PX: f64 = 0.05;

/// The ratio of the radial to the tangential semi-axis of the image of a
/// sphere whose outline has centre `center` and equal-area radius `g`,
/// through a pinhole `u = 1/f` about `principal` (1 for the orthographic
/// lift): `a / b` of [`cone_of_outline`]'s ellipse.
fn stretch_at(center: DVec2, g: f64, u: f64, principal: DVec2) -> Option<f64> {
    if u <= 0.0 {
        return Some(1.0);
    }
    let camera = Pinhole::from_focal_px(1.0 / u, principal);
    let (axis, be) = cone_of_outline(&camera, center, g)?;
    let al = (-axis.z).clamp(-1.0, 1.0).acos();
    let q = al.cos().powi(2) - be.sin().powi(2);
    (q > 0.0).then(|| 0.5 * ((al + be).tan() - (al - be).tan()) * q.sqrt() / be.sin())
}

/// One frame's outline as the outline estimate sees it.
#[derive(Debug, Clone, Copy)]
struct Stretch {
    /// Position in its sphere's frames, 0–1 (for the jackknife's blocks).
    at: f64,
    /// Distance of the centre from the principal point, pixels.
    rho: f64,
    /// Radial over tangential semi-axis.
    k: f64,
    /// The elongation across the radial line, as a fraction: the free
    /// ellipse's `(a − b)/b · sin 2d`, with `d` its major axis's angle
    /// from the radial line (no lens makes it).
    skew: f64,
    /// Equal-area radius, pixels.
    g: f64,
    /// Centre, pixels.
    center: DVec2,
}

/// Estimates the focal length in pixels from the outlines alone (our
/// addition): a sphere at angle α off the optical axis images as an
/// ellipse stretched along the line to the principal point by about
/// `1/cos α = sqrt(1 + ρ²/f²)` at `ρ` pixels off it, so each frame's free
/// ellipse ([`crate::measure::sphere::Circle::axes`]) gives `u² = 1/f² ≈ (k² − 1)/ρ²` from its
/// radial over tangential semi-axis `k`. Per sphere, frames are weighted
/// by `ρ⁴` (the inverse variance of `u²` for a stretch read equally well
/// in each), the exact cone model corrects the small-ball approximation,
/// and the standard error is the wider of a jackknife over 6 blocks of
/// frames (one frame's limb errors repeat in the next) and the stretch
/// across the radial line, which no lens makes: what else elongates
/// these outlines, taken to elongate them along the line as much. Spheres
/// combine by inverse variance.
///
/// Needs no marks and no turn, and no limb model: a limb read uniformly
/// in or out leaves the ratio. What it cannot see apart from a lens: a
/// light that shades the limb more along the radial line than across it
/// (the half-height crossing then sits further in there), and a lens's
/// radial distortion (which scales the radial axis); both stretch the
/// ellipse as a lens does, by tenths of a pixel.
pub fn estimate_from_outline(
    spheres: &[Vec<LensFrame>],
    principal: DVec2,
    opts: &LensOptions,
) -> Reading {
    let (mut sum, mut weight, mut frames) = (0.0, 0.0, 0usize);
    let mut r_max = 0.0f64;
    for s in spheres {
        let n = s.len().max(1) as f64;
        let obs: Vec<Stretch> = (s.iter().enumerate())
            .filter_map(|(i, f)| {
                let ax = f.circle.axes?;
                let off = f.circle.center - principal;
                let dir = off.try_normalize()?;
                let (radial, tangential) = ax.along(dir);
                let d = ax.major_dir.perp_dot(dir).asin();
                let o = Stretch {
                    at: i as f64 / n,
                    rho: off.length(),
                    k: radial / tangential,
                    skew: (ax.major / ax.minor - 1.0) * (2.0 * d).sin(),
                    g: (ax.major * ax.minor).sqrt(),
                    center: f.circle.center,
                };
                o.k.is_finite().then_some(o)
            })
            .collect();
        if obs.len() < MIN_OUTLINES {
            continue;
        }
        let g = obs.iter().map(|o| o.g).fold(0.0f64, f64::max);
        let u_max = opts.max_radius_over_focal / g;
        let Some((q, se)) = sphere_outline(&obs, principal, u_max, opts.blocks) else {
            continue;
        };
        r_max = r_max.max(g);
        sum += q / (se * se);
        weight += 1.0 / (se * se);
        frames += obs.len();
    }
    if !(weight > 0.0) {
        return Reading::unpinned();
    }
    let (q, se) = (sum / weight, weight.sqrt().recip());
    let (lo, hi) = (q - Z_975 * se, q + Z_975 * se);
    let u_max = opts.max_radius_over_focal / r_max;
    if hi > u_max * u_max {
        return Reading {
            frames,
            ..Reading::unpinned()
        };
    }
    Reading {
        verdict: if lo > 0.0 {
            LensVerdict::Pinned
        } else {
            LensVerdict::Telecentric
        },
        focal_px: if q > 0.0 {
            q.sqrt().recip()
        } else {
            f64::INFINITY
        },
        interval_px: (
            hi.sqrt().recip(),
            if lo > 0.0 {
                lo.sqrt().recip()
            } else {
                f64::INFINITY
            },
        ),
        frames,
    }
}

/// One sphere's `u²` from its outlines and its standard error (see
/// [`estimate_from_outline`]); `None` when the jackknife has too few blocks.
fn sphere_outline(
    obs: &[Stretch],
    principal: DVec2,
    u_max: f64,
    blocks: usize,
) -> Option<(f64, f64)> {
    let weighted = |keep: &dyn Fn(&Stretch) -> bool, value: &dyn Fn(&Stretch) -> Option<f64>| {
        let (mut sw, mut s) = (0.0, 0.0);
        for o in obs.iter().filter(|o| keep(o)) {
            if let Some(v) = value(o) {
                let w = o.rho.powi(4);
                sw += w;
                s += w * v;
            }
        }
        (sw > 0.0).then(|| s / sw)
    };
    let observed = |o: &Stretch| Some((o.k * o.k - 1.0) / (o.rho * o.rho));
    // The small-ball u², then the exact model's correction (a few per cent
    // of u² at 7 radii) by fixed point.
    let solve = |keep: &dyn Fn(&Stretch) -> bool| -> Option<f64> {
        let q = weighted(keep, &observed)?;
        if !(q > 0.0) {
            return Some(q);
        }
        let mut u = q.sqrt().min(u_max);
        for _ in 0..6 {
            let model = |o: &Stretch| {
                let k = stretch_at(o.center, o.g, u, principal)?;
                Some((k * k - 1.0) / (o.rho * o.rho))
            };
            let m = weighted(keep, &model)?;
            if !(m > 0.0) {
                break;
            }
            u = (u * (q / m).sqrt()).min(u_max);
        }
        Some(u * u)
    };
    let q = solve(&|_| true)?;
    let k = blocks.max(2);
    let leave: Vec<f64> = (0..k)
        .filter_map(|b| solve(&|o: &Stretch| (o.at * k as f64) as usize != b))
        .collect();
    if leave.len() < 2 {
        return None;
    }
    let n = leave.len() as f64;
    let mean = leave.iter().sum::<f64>() / n;
    let jack = ((n - 1.0) / n * leave.iter().map(|v| (v - mean).powi(2)).sum::<f64>()).sqrt();
    // The skew's weighted mean as a stretch error, in u² (d u² = 2 dk / ρ²).
    let skew = weighted(&|_| true, &|o: &Stretch| Some(o.skew))?.abs();
    let rho2 = weighted(&|_| true, &|o: &Stretch| Some(o.rho * o.rho))?;
    // (And a floor: the axes' difference read to 0.05 px, the stretch
    // error of our own sub-pixel limb fits on rendered close-ups, 0.02-
    // 0.03 px at 30 radii, doubled.)
    let g = weighted(&|_| true, &|o: &Stretch| Some(o.g))?;
    let dk = skew.max(STRETCH_FLOOR_PX / g);
    let se = jack.max(2.0 * dk / rho2);
    (se > 0.0 && se.is_finite()).then_some((q, se))
}

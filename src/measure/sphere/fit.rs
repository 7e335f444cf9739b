//! Least-squares outlines through limb points: circle (Kåsa, then
//! geometric Gauss–Newton), circle of known radius, ellipse (conic with
//! A + C = 1).

use glam::DVec2;
use nalgebra::{Matrix3, Vector3};

use crate::stats::middle;

/// The circle through three points, if they are not collinear.
pub(super) fn circle_through(a: DVec2, b: DVec2, c: DVec2) -> Option<(DVec2, f64)> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * ab.perp_dot(ac);
    if d.abs() < 1e-9 {
        return None;
    }
    let (l1, l2) = (ab.length_squared(), ac.length_squared());
    let o = DVec2::new(ac.y * l1 - ab.y * l2, ab.x * l2 - ac.x * l1) / d;
    Some((a + o, o.length()))
}

/// The points' mean and RMS distance from it, by which fits centre and
/// scale their data; `None` if the points coincide.
fn centre_and_scale(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    let mean = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let scale = (pts
        .iter()
        .map(|p| (*p - mean).length_squared())
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    (scale > 1e-12).then_some((mean, scale))
}

/// Least-squares circle through points: algebraic (Kåsa) fit on centred,
/// scaled data, then geometric Gauss–Newton on Σ(|p − c| − r)².
#[cfg(test)]
pub(crate) fn fit_circle(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    fit_circle_weighted(pts, &vec![1.0; pts.len()])
}

/// [`fit_circle`] minimising Σ wᵢ(|pᵢ − c| − r)² (weights `w`, one per
/// point, positive).
pub(crate) fn fit_circle_weighted(pts: &[DVec2], w: &[f64]) -> Option<(DVec2, f64)> {
    if pts.len() < 3 || w.len() != pts.len() {
        return None;
    }
    let (mean, scale) = centre_and_scale(pts)?;
    // Kåsa: x² + y² + D x + E y + F = 0 on centred, scaled coordinates;
    // the normal equations from six sums (a 3 × 3 system).
    let (mut sxx, mut sxy, mut syy, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut sxz, mut syz, mut sz) = (0.0, 0.0, 0.0);
    let mut n = 0.0;
    for (p, &wi) in pts.iter().zip(w) {
        let q = (*p - mean) / scale;
        let z = -(q.x * q.x + q.y * q.y);
        (sxx, sxy, syy, sx, sy) = (
            sxx + wi * q.x * q.x,
            sxy + wi * q.x * q.y,
            syy + wi * q.y * q.y,
            sx + wi * q.x,
            sy + wi * q.y,
        );
        (sxz, syz, sz) = (sxz + wi * q.x * z, syz + wi * q.y * z, sz + wi * z);
        n += wi;
    }
    let m = Matrix3::new(sxx, sxy, sx, sxy, syy, sy, sx, sy, n);
    let sol = m.lu().solve(&Vector3::new(sxz, syz, sz))?;
    let c0 = DVec2::new(-sol[0] / 2.0, -sol[1] / 2.0);
    let r0sq = c0.length_squared() - sol[2];
    if r0sq.is_nan() || r0sq <= 0.0 {
        return None;
    }
    gauss_newton(pts, w, (c0 * scale + mean, r0sq.sqrt() * scale))
}

/// [`fit_circle_weighted`] started from `from` where given (a refit of
/// most of the same points: the trimming rounds), without the algebraic
/// start; from that start if its refinement fails.
pub(super) fn fit_circle_from(
    pts: &[DVec2],
    w: &[f64],
    from: Option<&(DVec2, f64)>,
) -> Option<(DVec2, f64)> {
    match from {
        Some(&start) if pts.len() >= 3 && w.len() == pts.len() => {
            gauss_newton(pts, w, start).or_else(|| fit_circle_weighted(pts, w))
        }
        _ => fit_circle_weighted(pts, w),
    }
}

/// Geometric refinement of a circle from `start`: Gauss–Newton on the
/// residuals |p − c| − r, whose Jacobian rows are (−cos, −sin, −1) of each
/// point's direction (normal equations JᵀWJ δ = −JᵀW r), until a step
/// moves the circle by less than [`CONVERGED_PX`].
fn gauss_newton(pts: &[DVec2], w: &[f64], start: (DVec2, f64)) -> Option<(DVec2, f64)> {
    let (mut c, mut r) = start;
    let n: f64 = w.iter().sum();
    for _ in 0..10 {
        let (mut aa, mut ab, mut bb, mut a1, mut b1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut ra, mut rb, mut r1) = (0.0, 0.0, 0.0);
        for (p, &wi) in pts.iter().zip(w) {
            let d = *p - c;
            let len = d.length().max(1e-12);
            let res = len - r;
            let (ja, jb) = (-d.x / len, -d.y / len);
            let (wa, wb) = (wi * ja, wi * jb);
            (aa, ab, bb, a1, b1) = (aa + wa * ja, ab + wa * jb, bb + wb * jb, a1 + wa, b1 + wb);
            (ra, rb, r1) = (ra + wa * res, rb + wb * res, r1 + wi * res);
        }
        // (J has a −1 column: its sums enter with that sign.)
        let jtj = Matrix3::new(aa, ab, -a1, ab, bb, -b1, -a1, -b1, n);
        let delta = jtj.lu().solve(&Vector3::new(-ra, -rb, r1))?;
        c += DVec2::new(delta[0], delta[1]);
        r += delta[2];
        if delta.norm() < CONVERGED_PX {
            break;
        }
    }
    (r > 0.0 && c.is_finite() && r.is_finite()).then_some((c, r))
}

/// A Gauss–Newton step that moves the circle by less than this, px, ends
/// the refinement: each step is 27 to 10 000 times shorter than the one
/// before (measured on the tracked bench's fits; 48-point arcs of a coarse
/// pass shrink least), so the circle is then within 4e-7 px of the
/// converged one, far below the limb's own scatter (0.01 px at best).
const CONVERGED_PX: f64 = 1e-5;

/// An ellipse in pixels: centre, semi-axes `a ≥ b`, and the conic it came
/// from (on centred, scaled coordinates) for distances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ellipse {
    pub(super) center: DVec2,
    pub(super) a: f64,
    pub(super) b: f64,
    /// `A x² + B xy + C y² + D x + E y + F` on `q = (p − mean) / scale`.
    pub(super) conic: [f64; 6],
    pub(super) mean: DVec2,
    pub(super) scale: f64,
}

impl Ellipse {
    /// The semi-axes and the major axis's direction.
    pub(super) fn axes(&self) -> super::Axes {
        let [a, b, c, ..] = self.conic;
        // The major axis is the eigenvector of [[A, B/2], [B/2, C]] with
        // the smaller eigenvalue, at angle θ/2 + 90° with tan θ = B/(A−C).
        let t = 0.5 * b.atan2(a - c) + std::f64::consts::FRAC_PI_2;
        super::Axes {
            major: self.a,
            minor: self.b,
            major_dir: DVec2::from_angle(t),
        }
    }

    /// Signed distance of `p` from the outline, pixels, to first order
    /// (Sampson: the conic's value over its gradient's length).
    pub(super) fn distance(&self, p: DVec2) -> f64 {
        let [a, b, c, d, e, f] = self.conic;
        let q = (p - self.mean) / self.scale;
        let val = a * q.x * q.x + b * q.x * q.y + c * q.y * q.y + d * q.x + e * q.y + f;
        let g = DVec2::new(2.0 * a * q.x + b * q.y + d, b * q.x + 2.0 * c * q.y + e);
        val / g.length().max(1e-12) * self.scale
    }
}

/// Least-squares ellipse through points: the conic
/// `A x² + B xy + C y² + D x + E y + F = 0` with `A + C = 1` (a
/// normalisation that does not depend on the orientation, and excludes
/// lines), on centred, scaled data, reweighted twice by the inverse squared
/// gradient so that the algebraic error approaches the geometric one, and
/// by `w` (one weight per point, see [`fit_circle_weighted`]).
/// `None` if the conic is not a real ellipse.
pub(super) fn fit_ellipse(pts: &[DVec2], w: &[f64]) -> Option<Ellipse> {
    use nalgebra::{SMatrix, SVector};
    if pts.len() < 6 || w.len() != pts.len() {
        return None;
    }
    let (mean, scale) = centre_and_scale(pts)?;
    let qs: Vec<DVec2> = pts.iter().map(|p| (*p - mean) / scale).collect();
    let mut conic = [0.5, 0.0, 0.5, 0.0, 0.0, -0.5];
    for _ in 0..3 {
        let [a, b, c, d, e, _] = conic;
        let mut m = SMatrix::<f64, 5, 5>::zeros();
        let mut rhs = SVector::<f64, 5>::zeros();
        for (q, wi) in qs.iter().zip(w) {
            let g = DVec2::new(2.0 * a * q.x + b * q.y + d, b * q.x + 2.0 * c * q.y + e);
            let w = wi / g.length_squared().max(1e-6);
            let row = SVector::<f64, 5>::new(q.x * q.x - q.y * q.y, q.x * q.y, q.x, q.y, 1.0);
            m += row * row.transpose() * w;
            rhs += row * (-q.y * q.y * w);
        }
        let x = m.lu().solve(&rhs)?;
        conic = [x[0], x[1], 1.0 - x[0], x[2], x[3], x[4]];
    }
    let [a, b, c, d, e, f] = conic;
    let det = 4.0 * a * c - b * b;
    if det <= 1e-12 {
        return None;
    }
    let q0 = DVec2::new((b * e - 2.0 * c * d) / det, (b * d - 2.0 * a * e) / det);
    let f0 = a * q0.x * q0.x + b * q0.x * q0.y + c * q0.y * q0.y + d * q0.x + e * q0.y + f;
    // Eigenvalues of [[A, B/2], [B/2, C]]: the semi-axes are √(−F₀/λ).
    let (tr, root) = (a + c, ((a - c).powi(2) + b * b).sqrt());
    let (l1, l2) = (0.5 * (tr - root), 0.5 * (tr + root));
    if l1 <= 0.0 || -f0 / l1 <= 0.0 {
        return None;
    }
    let (big, small) = ((-f0 / l1).sqrt() * scale, (-f0 / l2).sqrt() * scale);
    let center = q0 * scale + mean;
    (center.is_finite() && big.is_finite() && small > 0.0).then_some(Ellipse {
        center,
        a: big,
        b: small,
        conic,
        mean,
        scale,
    })
}

/// The centre of the circle of radius `r` through points, by Gauss–Newton
/// on Σ wᵢ(|pᵢ − c| − r)² from `start` (weights `w`, see
/// [`fit_circle_weighted`]), points farther than three robust σ (at least
/// 0.5 px) dropped after the first solve.
pub(super) fn fit_center_at_radius(
    pts: &[DVec2],
    w: &[f64],
    r: f64,
    start: DVec2,
) -> Option<DVec2> {
    if w.len() != pts.len() {
        return None;
    }
    let mut c = start;
    let mut keep: Vec<bool> = vec![true; pts.len()];
    for round in 0..3 {
        for _ in 0..8 {
            let (mut aa, mut ab, mut bb, mut ra, mut rb) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for ((p, wi), _) in pts.iter().zip(w).zip(&keep).filter(|(_, k)| **k) {
                let d = *p - c;
                let len = d.length().max(1e-12);
                let res = len - r;
                let (ja, jb) = (-d.x / len, -d.y / len);
                let (wa, wb) = (wi * ja, wi * jb);
                (aa, ab, bb) = (aa + wa * ja, ab + wa * jb, bb + wb * jb);
                (ra, rb) = (ra + wa * res, rb + wb * res);
            }
            let det = aa * bb - ab * ab;
            if det.abs() < 1e-12 {
                return None;
            }
            let delta = DVec2::new(-(bb * ra - ab * rb) / det, -(aa * rb - ab * ra) / det);
            c += delta;
            if delta.length() < 1e-6 {
                break;
            }
        }
        if round == 2 {
            break;
        }
        let mut abs: Vec<f64> = pts
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| ((*p - c).length() - r).abs())
            .collect();
        if abs.len() < 6 {
            return None;
        }
        let mad = middle(&mut abs).unwrap_or(0.0);
        let cut = (3.0 * 1.4826 * mad).max(0.5);
        keep = pts
            .iter()
            .map(|p| ((*p - c).length() - r).abs() <= cut)
            .collect();
    }
    c.is_finite().then_some(c)
}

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

use super::planes::Plane;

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
    /// pixels. Default 0.6.
    pub max_rms_px: f64,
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
    /// RMS distance of the inlier edge points from the circle, pixels.
    pub rms: f64,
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
            SphereError::NotFound {
                best_support,
                min_support,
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

/// One edge pixel: position and unit gradient (coarse-image pixels).
#[derive(Debug, Clone, Copy)]
struct Edge {
    u: f32,
    v: f32,
    gu: f32,
    gv: f32,
}

/// Sobel edges above `fraction` of the largest gradient magnitude.
fn edges(p: &Plane, fraction: f32) -> Vec<Edge> {
    let (w, h) = (p.width, p.height);
    if w < 3 || h < 3 {
        return Vec::new();
    }
    let mut mags = vec![0.0f32; w * h];
    let mut grads = vec![(0.0f32, 0.0f32); w * h];
    let mut max = 0.0f32;
    for v in 1..h - 1 {
        let (a, b, c) = (&p.data[(v - 1) * w..v * w], &p.data[v * w..(v + 1) * w], &p.data[(v + 1) * w..(v + 2) * w]);
        for u in 1..w - 1 {
            let gu = (a[u + 1] + 2.0 * b[u + 1] + c[u + 1]) - (a[u - 1] + 2.0 * b[u - 1] + c[u - 1]);
            let gv = (c[u - 1] + 2.0 * c[u] + c[u + 1]) - (a[u - 1] + 2.0 * a[u] + a[u + 1]);
            let m = gu * gu + gv * gv;
            mags[v * w + u] = m;
            grads[v * w + u] = (gu, gv);
            max = max.max(m);
        }
    }
    if max <= 0.0 {
        return Vec::new();
    }
    let thr = max * fraction * fraction;
    let mut out = Vec::new();
    for (i, &m) in mags.iter().enumerate() {
        if m > thr {
            let (gu, gv) = grads[i];
            let n = m.sqrt();
            out.push(Edge {
                u: (i % w) as f32,
                v: (i / w) as f32,
                gu: gu / n,
                gv: gv / n,
            });
        }
    }
    out
}

/// Gradient-direction accumulator over centres (a, b), coarse pixels.
fn accumulate_gradient(w: usize, h: usize, edges: &[Edge], rmin: f32, rmax: f32) -> Vec<f32> {
    let mut acc = vec![0.0f32; w * h];
    for e in edges {
        for sign in [-1.0f32, 1.0] {
            let mut r = rmin;
            while r <= rmax {
                let a = e.u + sign * r * e.gu;
                let b = e.v + sign * r * e.gv;
                if a < 0.0 || b < 0.0 || a > (w - 1) as f32 || b > (h - 1) as f32 {
                    break;
                }
                // Unweighted: a large circle has more edge points and wins.
                acc[(b + 0.5) as usize * w + (a + 0.5) as usize] += 1.0;
                r += 1.0;
            }
        }
    }
    acc
}

/// The paper's accumulator: every edge point votes its cone into (a, b, r);
/// returns the cells of highest count (ties averaged) one circle at a time.
fn paper_circles(w: usize, h: usize, edges: &[Edge], rmin: usize, rmax: usize, max: usize) -> Vec<(f64, f64, f64)> {
    let nr = rmax - rmin + 1;
    let mut acc = vec![0u16; w * h * nr];
    for e in edges {
        for (ri, r) in (rmin..=rmax).enumerate() {
            let steps = (std::f32::consts::TAU * r as f32).ceil() as usize;
            let mut last = usize::MAX;
            for s in 0..steps {
                let t = s as f32 / steps as f32 * std::f32::consts::TAU;
                let a = (e.u + r as f32 * t.cos()).round();
                let b = (e.v + r as f32 * t.sin()).round();
                if a < 0.0 || b < 0.0 || a >= w as f32 || b >= h as f32 {
                    continue;
                }
                let cell = (ri * h + b as usize) * w + a as usize;
                if cell != last {
                    acc[cell] = acc[cell].saturating_add(1);
                    last = cell;
                }
            }
        }
    }
    let mut out = Vec::new();
    for _ in 0..max {
        let best = acc.iter().copied().max().unwrap_or(0);
        if best < 8 {
            break;
        }
        // Cells tied at the maximum count are averaged (Lin & Yang §2.1).
        let (mut sa, mut sb, mut sr, mut n) = (0.0, 0.0, 0.0, 0.0);
        for (i, &c) in acc.iter().enumerate() {
            if c == best {
                sa += (i % w) as f64;
                sb += ((i / w) % h) as f64;
                sr += (rmin + i / (w * h)) as f64;
                n += 1.0;
            }
        }
        let (a, b, r) = (sa / n, sb / n, sr / n);
        out.push((a, b, r));
        // Clear this circle's neighbourhood before looking for the next.
        let reach = (0.6 * r).max(2.0);
        for ri in 0..nr {
            for bb in ((b - reach).max(0.0) as usize)..=((b + reach) as usize).min(h - 1) {
                for aa in ((a - reach).max(0.0) as usize)..=((a + reach) as usize).min(w - 1) {
                    acc[(ri * h + bb) * w + aa] = 0;
                }
            }
        }
    }
    out
}

/// Local maxima of a 3 × 3-smoothed accumulator, strongest first.
fn peaks(acc: &[f32], w: usize, h: usize, limit: usize) -> Vec<(usize, usize, f32)> {
    let mut sm = vec![0.0f32; w * h];
    for v in 1..h.saturating_sub(1) {
        for u in 1..w - 1 {
            let mut s = 0.0;
            for dv in 0..3 {
                let row = &acc[(v + dv - 1) * w..];
                s += row[u - 1] + row[u] + row[u + 1];
            }
            sm[v * w + u] = s;
        }
    }
    let max = sm.iter().copied().fold(0.0f32, f32::max);
    let mut out = Vec::new();
    for v in 2..h.saturating_sub(2) {
        for u in 2..w - 2 {
            let x = sm[v * w + u];
            if x < 0.2 * max || x <= 0.0 {
                continue;
            }
            let mut is_max = true;
            'n: for dv in -2i64..=2 {
                for du in -2i64..=2 {
                    if (du, dv) != (0, 0) {
                        let y = sm[(v as i64 + dv) as usize * w + (u as i64 + du) as usize];
                        if y > x || (y == x && (dv, du) < (0, 0)) {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
            }
            if is_max {
                out.push((u, v, x));
            }
        }
    }
    out.sort_by(|a, b| b.2.total_cmp(&a.2));
    out.truncate(limit);
    out
}

/// Radius (coarse pixels) best supported by edges around centre `(a, b)`:
/// the distance histogram bin with most edges per unit circumference.
fn radius_at(edges: &[Edge], a: f32, b: f32, rmin: f32, rmax: f32) -> Option<f32> {
    let n = (rmax - rmin).ceil() as usize + 2;
    let mut hist = vec![0.0f32; n];
    for e in edges {
        let (du, dv) = (e.u - a, e.v - b);
        let d = (du * du + dv * dv).sqrt();
        if d < rmin - 0.5 || d > rmax + 0.5 || d <= 0.0 {
            continue;
        }
        // Only edges whose gradient is radial support a circle here.
        if ((du * e.gu + dv * e.gv) / d).abs() < 0.8 {
            continue;
        }
        let i = ((d - rmin) + 0.5).floor().max(0.0) as usize;
        if i < n {
            hist[i] += 1.0 / d;
        }
    }
    let (best, &score) = hist
        .iter()
        .enumerate()
        .max_by(|x, y| (x.1 + 0.0).total_cmp(y.1))?;
    (score > 0.0).then_some(rmin + best as f32)
}

/// Refines a circle at full resolution from its approximate centre and
/// radius; `None` if too few limb rays find an edge.
pub fn refine(luma: &Plane, center: DVec2, radius: f64, opts: &SphereOptions) -> Option<Circle> {
    let mut c = Circle {
        center,
        radius,
        support: 0.0,
        rms: f64::INFINITY,
    };
    // Two passes: a wide search band, then a narrow one around the first fit.
    for half_band in [(0.25 * radius).clamp(3.0, 8.0), 2.5] {
        c = refine_once(luma, c.center, c.radius, half_band, opts)?;
    }
    Some(c)
}

fn refine_once(luma: &Plane, center: DVec2, radius: f64, band: f64, opts: &SphereOptions) -> Option<Circle> {
    let rays = ((std::f64::consts::TAU * radius / 1.5) as usize).clamp(48, 1440);
    let step = 0.25;
    let n = (2.0 * band / step) as usize + 1;
    let mut pts = Vec::with_capacity(rays);
    let mut prof = vec![0.0f32; n];
    for k in 0..rays {
        let t = k as f64 / rays as f64 * std::f64::consts::TAU;
        let dir = DVec2::new(t.cos(), t.sin());
        let mut ok = true;
        for (i, p) in prof.iter_mut().enumerate() {
            let rho = radius - band + i as f64 * step;
            let q = center + dir * rho;
            match luma.bilinear(q.x, q.y) {
                Some(x) => *p = x,
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if !ok {
            continue;
        }
        // Step across 1 px (4 samples) to average noise; the steepest is the limb.
        let mut best = (0usize, 0.0f32);
        for i in 2..n - 2 {
            let d = (prof[i + 2] - prof[i - 2]).abs();
            if d > best.1 {
                best = (i, d);
            }
        }
        let (i, d) = best;
        if d < opts.min_contrast || i < 3 || i + 3 >= n {
            continue;
        }
        // Parabolic peak of |step| for the sub-sample position.
        let dm = (prof[i + 1] - prof[i - 3]).abs() as f64;
        let dp = (prof[i + 3] - prof[i - 1]).abs() as f64;
        let denom = dm - 2.0 * d as f64 + dp;
        let off = if denom.abs() > 1e-9 { (0.5 * (dm - dp) / denom).clamp(-0.5, 0.5) } else { 0.0 };
        let rho = radius - band + (i as f64 + off) * step;
        pts.push(center + dir * rho);
    }
    let min_pts = (opts.min_support * rays as f64).max(6.0) as usize;
    if pts.len() < min_pts {
        return None;
    }
    let mut fit = fit_circle(&pts)?;
    // Trim outliers (stickers at the limb, neighbours, highlights) and refit.
    for _ in 0..2 {
        let res: Vec<f64> = pts.iter().map(|p| (*p - fit.0).length() - fit.1).collect();
        let mut abs: Vec<f64> = res.iter().map(|r| r.abs()).collect();
        abs.sort_by(f64::total_cmp);
        let mad = abs[abs.len() / 2];
        let cut = (3.0 * 1.4826 * mad).max(0.5);
        let keep: Vec<DVec2> = pts.iter().zip(&res).filter(|(_, r)| r.abs() <= cut).map(|(p, _)| *p).collect();
        if keep.len() < min_pts {
            return None;
        }
        pts = keep;
        fit = fit_circle(&pts)?;
    }
    let rms = (pts.iter().map(|p| ((*p - fit.0).length() - fit.1).powi(2)).sum::<f64>() / pts.len() as f64).sqrt();
    Some(Circle {
        center: fit.0,
        radius: fit.1,
        support: pts.len() as f64 / rays as f64,
        rms,
    })
}

/// Least-squares circle through points: algebraic (Kåsa) fit on centred,
/// scaled data, then geometric Gauss–Newton on Σ(|p − c| − r)².
pub fn fit_circle(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let mean = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let scale = (pts.iter().map(|p| (*p - mean).length_squared()).sum::<f64>() / pts.len() as f64).sqrt();
    if scale <= 1e-12 {
        return None;
    }
    // Kåsa: x² + y² + D x + E y + F = 0 on centred, scaled coordinates.
    let mut m = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for p in pts {
        let q = (*p - mean) / scale;
        let row = Vector3::new(q.x, q.y, 1.0);
        let z = -(q.x * q.x + q.y * q.y);
        m += row * row.transpose();
        rhs += row * z;
    }
    let sol = m.lu().solve(&rhs)?;
    let c0 = DVec2::new(-sol[0] / 2.0, -sol[1] / 2.0);
    let r0sq = c0.length_squared() - sol[2];
    if !(r0sq > 0.0) {
        return None;
    }
    let mut c = c0 * scale + mean;
    let mut r = r0sq.sqrt() * scale;
    // Geometric refinement.
    for _ in 0..10 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for p in pts {
            let d = *p - c;
            let len = d.length().max(1e-12);
            let res = len - r;
            let j = Vector3::new(-d.x / len, -d.y / len, -1.0);
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let delta = jtj.lu().solve(&(-jtr))?;
        c += DVec2::new(delta[0], delta[1]);
        r += delta[2];
        if delta.norm() < 1e-9 {
            break;
        }
    }
    (r > 0.0 && c.is_finite() && r.is_finite()).then_some((c, r))
}

/// Finds every sphere in a frame's luminance.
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
pub fn detect(luma: &Plane, opts: &SphereOptions) -> Result<Vec<Circle>, SphereError> {
    let (w, h) = (luma.width, luma.height);
    let short = w.min(h);
    let (rmin, rmax) = opts.radius_px.unwrap_or((8.0, short as f64 / 2.0));
    let rmin = rmin.max(2.0);
    if short < 8 || rmax < rmin {
        return Err(SphereError::ImageTooSmall { width: w, height: h });
    }
    // Coarse level: halve until the short side fits the accumulator budget.
    let budget = if opts.method == HoughMethod::Paper { 192 } else { 512 };
    let mut coarse = luma.clone();
    let mut scale = 1.0f64;
    while coarse.width.min(coarse.height) > budget && rmin / (2.0 * scale) >= 3.0 {
        coarse = coarse.half();
        scale *= 2.0;
    }
    // Coarse pixel i ↔ full pixel scale·i + (scale − 1)/2.
    let to_full = |x: f64| x * scale + (scale - 1.0) / 2.0;
    let (cw, ch) = (coarse.width, coarse.height);
    let e = edges(&coarse, opts.edge_fraction);
    let (crmin, crmax) = ((rmin / scale) as f32, (rmax / scale) as f32);
    let mut candidates: Vec<(f64, f64, f64)> = Vec::new();
    match opts.method {
        HoughMethod::Gradient => {
            let acc = accumulate_gradient(cw, ch, &e, crmin, crmax);
            for (a, b, _) in peaks(&acc, cw, ch, 4 * opts.max_spheres) {
                if let Some(r) = radius_at(&e, a as f32, b as f32, crmin, crmax) {
                    candidates.push((a as f64, b as f64, r as f64));
                }
            }
        }
        HoughMethod::Paper => {
            candidates = paper_circles(cw, ch, &e, crmin.floor().max(2.0) as usize, crmax.ceil() as usize, opts.max_spheres);
        }
    }
    // Refine every candidate, then accept largest first: a circle lying inside
    // an accepted one is a sticker or a highlight on it, not a sphere.
    let mut refined: Vec<Circle> = Vec::new();
    let mut best_support = 0.0f64;
    for (a, b, r) in candidates {
        let (cu, cv, cr) = (to_full(a), to_full(b), r * scale);
        if refined.iter().any(|f| (f.center - DVec2::new(cu, cv)).length() < 0.25 * f.radius.min(cr)) {
            continue; // a second peak of a circle already refined
        }
        if let Some(c) = refine(luma, DVec2::new(cu, cv), cr, opts) {
            if c.radius >= rmin * 0.9 && c.radius <= rmax * 1.1 {
                best_support = best_support.max(c.support);
                // A real limb is a clean circle; texture and sticker edges that
                // happen to fit one scatter by a pixel or more.
                if c.support >= opts.min_support && c.rms <= opts.max_rms_px {
                    refined.push(c);
                }
            }
        }
    }
    refined.sort_by(|x, y| y.radius.total_cmp(&x.radius));
    let mut found: Vec<Circle> = Vec::new();
    for c in refined {
        let inside = found.iter().any(|f| (f.center - c.center).length() + c.radius <= 1.1 * f.radius + 2.0);
        let duplicate = found.iter().any(|f| (f.center - c.center).length() < 0.5 * f.radius.min(c.radius));
        if !inside && !duplicate {
            found.push(c);
        }
        if found.len() >= opts.max_spheres {
            break;
        }
    }
    if found.is_empty() {
        return Err(SphereError::NotFound {
            best_support,
            min_support: opts.min_support,
        });
    }
    Ok(found)
}

/// Re-finds a sphere near its predicted circle without a Hough transform;
/// `None` if the refined circle lacks support or jumped in size.
pub fn track(luma: &Plane, predicted: &Circle, opts: &SphereOptions) -> Option<Circle> {
    let c = refine(luma, predicted.center, predicted.radius, opts)?;
    let ok = c.support >= opts.min_support
        && (c.radius - predicted.radius).abs() < 0.15 * predicted.radius + 1.0
        && (c.center - predicted.center).length() < 0.5 * predicted.radius;
    ok.then_some(c)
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
        Plane { width: w, height: h, data }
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
            let opts = SphereOptions { method, radius_px: Some((10.0, 50.0)), ..Default::default() };
            let c = detect(&p, &opts).unwrap();
            assert_eq!(c.len(), 1, "{method:?}: {c:?}");
            assert!((c[0].center - DVec2::new(61.3, 47.8)).length() < 0.02, "{method:?}: {:?}", c[0]);
            assert!((c[0].radius - 30.0).abs() < 0.05, "{method:?}: {:?}", c[0]);
        }
    }

    #[test]
    fn blank_image_reports_not_found() {
        let p = Plane { width: 64, height: 48, data: vec![17.0; 64 * 48] };
        assert!(matches!(detect(&p, &SphereOptions::default()), Err(SphereError::NotFound { .. })));
    }

    #[test]
    fn tracking_follows_a_moved_disk() {
        let p = disk(120, 100, 52.0, 50.0, 25.0);
        let prev = Circle { center: DVec2::new(49.0, 48.5), radius: 24.0, support: 1.0, rms: 0.0 };
        let c = track(&p, &prev, &SphereOptions::default()).unwrap();
        assert!((c.center - DVec2::new(52.0, 50.0)).length() < 0.02);
    }
}

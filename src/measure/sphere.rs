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

/// One edge pixel: position and unit gradient (coarse-image pixels).
#[derive(Debug, Clone, Copy)]
struct Edge {
    u: f32,
    v: f32,
    gu: f32,
    gv: f32,
}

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

/// Sobel gradient `(gu, gv)` at interior pixel `(u, v)`.
#[inline]
fn sobel(p: &Plane, u: usize, v: usize) -> (f32, f32) {
    let w = p.width;
    let (a, b, c) = (
        &p.data[(v - 1) * w..],
        &p.data[v * w..],
        &p.data[(v + 1) * w..],
    );
    let gu = (a[u + 1] + 2.0 * b[u + 1] + c[u + 1]) - (a[u - 1] + 2.0 * b[u - 1] + c[u - 1]);
    let gv = (c[u - 1] + 2.0 * c[u] + c[u + 1]) - (a[u - 1] + 2.0 * a[u] + a[u + 1]);
    (gu, gv)
}

/// Largest of `x` (0 if empty), in eight lanes so that it vectorises.
fn max_of(x: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder().iter().copied().fold(0.0f32, f32::max);
    for c in chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l = if v > *l { v } else { *l };
        }
    }
    lanes.iter().copied().fold(rest, f32::max)
}

/// Sobel edges above `fraction` of the largest gradient magnitude.
fn edges(p: &Plane, fraction: f32) -> Vec<Edge> {
    let (w, h) = (p.width, p.height);
    if w < 3 || h < 3 {
        return Vec::new();
    }
    // Pass 1: squared magnitudes, separably, row by row (vectorised):
    // gu = d/du of the vertical [1 2 1] smoothing, gv = [1 2 1] of d/dv.
    let mut mags = Vec::with_capacity(w * h);
    mags.resize(w, 0.0f32);
    let mut row_max = vec![0.0f32; h];
    let (mut sm, mut dv) = (vec![0.0f32; w], vec![0.0f32; w]);
    for (v, row_max) in row_max.iter_mut().enumerate().take(h - 1).skip(1) {
        let (a, b, c) = (
            &p.data[(v - 1) * w..v * w],
            &p.data[v * w..(v + 1) * w],
            &p.data[(v + 1) * w..(v + 2) * w],
        );
        for (((s, d), (&x, &y)), &z) in sm.iter_mut().zip(dv.iter_mut()).zip(a.iter().zip(b)).zip(c)
        {
            *s = x + 2.0 * y + z;
            *d = z - x;
        }
        let start = mags.len();
        mags.push(0.0);
        // (Shifted slices rather than `windows`, so that this vectorises.)
        let n = w - 2;
        let (s0, s2) = (&sm[..n], &sm[2..]);
        let (d0, d1, d2) = (&dv[..n], &dv[1..n + 1], &dv[2..]);
        mags.extend(s0.iter().zip(s2).zip(d0.iter().zip(d1).zip(d2)).map(
            |((a, c), ((x, y), z))| {
                let gu = c - a;
                let gv = x + 2.0 * y + z;
                gu * gu + gv * gv
            },
        ));
        mags.push(0.0);
        *row_max = max_of(&mags[start..]);
    }
    mags.resize(w * h, 0.0);
    let max = max_of(&row_max);
    if max <= 0.0 {
        return Vec::new();
    }
    // Pass 2: gradients of the (few) edge pixels, skipping rows and runs of
    // 16 pixels that hold none.
    let thr = max * fraction * fraction;
    let mut out = Vec::new();
    for v in (1..h - 1).filter(|&v| row_max[v] > thr) {
        let row = &mags[v * w..(v + 1) * w];
        for (ci, chunk) in row.chunks(16).enumerate() {
            if max_of(chunk) <= thr {
                continue;
            }
            for (j, &m) in chunk.iter().enumerate() {
                if m > thr {
                    let u = ci * 16 + j;
                    let (gu, gv) = sobel(p, u, v);
                    let n = m.sqrt();
                    out.push(Edge {
                        u: u as f32,
                        v: v as f32,
                        gu: gu / n,
                        gv: gv / n,
                    });
                }
            }
        }
    }
    out
}

/// Gradient-direction accumulator over centres (a, b), coarse pixels: each
/// edge votes once per pixel of radius in `[rmin, rmax]`, on both sides
/// (the sphere may be brighter or darker than what surrounds it). Returns
/// the accumulator and which of its rows hold any vote.
fn accumulate_gradient(
    w: usize,
    h: usize,
    edges: &[Edge],
    rmin: f32,
    rmax: f32,
) -> (Vec<u16>, Vec<bool>) {
    // Counts as u16 (half the memory of f32, so the random writes stay in
    // cache; a cell saturates at 65535 votes, far above any real peak).
    let mut acc = vec![0u16; w * h];
    // Rows each vote segment spans, as a difference array.
    let mut spans = vec![0i32; h + 1];
    let (wl, hl) = ((w - 1) as f32, (h - 1) as f32);
    // Radii steps that keep `x0 + t · d` inside `[0, limit]`, t ≥ 0.
    let reach = |x0: f32, d: f32, limit: f32| {
        if d > 1e-6 {
            (limit - x0) / d
        } else if d < -1e-6 {
            -x0 / d
        } else {
            f32::INFINITY
        }
    };
    // Positions in 16.16 fixed point (+ ½ for rounding): one integer add
    // per vote and no float conversion; rounding to the nearest cell as before.
    const ONE: f32 = 65536.0;
    for e in edges {
        for sign in [-1.0f32, 1.0] {
            let (du, dv) = (sign * e.gu, sign * e.gv);
            let (a0, b0) = (e.u + rmin * du, e.v + rmin * dv);
            if a0 < 0.0 || b0 < 0.0 || a0 > wl || b0 > hl {
                continue;
            }
            let room = reach(a0, du, wl).min(reach(b0, dv, hl));
            let steps = ((rmax - rmin).min(room).floor() as usize) + 1;
            let (mut a, mut b) = (((a0 + 0.5) * ONE) as i32, ((b0 + 0.5) * ONE) as i32);
            let (da, db) = ((du * ONE) as i32, (dv * ONE) as i32);
            let last = (b + (steps as i32 - 1) * db) >> 16;
            let (j0, j1) = (
                (b >> 16).min(last).max(0) as usize,
                (b >> 16).max(last).max(0) as usize,
            );
            spans[j0.min(h)] += 1;
            spans[(j1 + 1).min(h)] -= 1;
            for _ in 0..steps {
                // Unweighted: a large circle has more edge points and wins.
                let (i, j) = ((a >> 16) as usize, (b >> 16) as usize);
                if let Some(x) = acc.get_mut(j * w + i.min(w - 1)) {
                    *x = x.saturating_add(1);
                }
                a += da;
                b += db;
            }
        }
    }
    let mut open = 0;
    let voted = spans[..h]
        .iter()
        .map(|&d| {
            open += d;
            open > 0
        })
        .collect();
    (acc, voted)
}

/// The paper's accumulator: every edge point votes its cone into (a, b, r);
/// returns the cells of highest count (ties averaged) one circle at a time.
fn paper_circles(
    w: usize,
    h: usize,
    edges: &[Edge],
    rmin: usize,
    rmax: usize,
    max: usize,
) -> Vec<(f64, f64, f64)> {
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

/// Local maxima of a 3 × 3-smoothed accumulator, strongest first; rows
/// not `voted` (nor next to one that is) are known to be zero.
fn peaks(
    acc: &[u16],
    voted: &[bool],
    w: usize,
    h: usize,
    limit: usize,
) -> Vec<(usize, usize, f32)> {
    if w < 5 || h < 5 {
        return Vec::new();
    }
    // Separable 3 × 3 box sum: vertical triples, then horizontal, over the
    // rows next to a vote only (the rest are zero) plus the two either side
    // that the 5 × 5 maximum test reads; rows are appended in order so the
    // plane is written once, never zero-filled.
    let near = |v: usize| voted[v - 1] || voted[v] || voted[v + 1];
    let (Some(lo), Some(hi)) = (
        (1..h - 1).find(|&v| near(v)),
        (1..h - 1).rfind(|&v| near(v)),
    ) else {
        return Vec::new();
    };
    let (base, end) = (lo.saturating_sub(2), (hi + 3).min(h));
    let at = |v: usize| (v - base) * w;
    let mut sm = Vec::with_capacity((end - base) * w);
    sm.resize((lo - base) * w, 0.0f32);
    let mut row_max = vec![0.0f32; h];
    let mut col = vec![0.0f32; w];
    for v in lo..=hi {
        if !near(v) {
            sm.resize(sm.len() + w, 0.0);
            continue;
        }
        let (a, b, c) = (
            &acc[(v - 1) * w..v * w],
            &acc[v * w..(v + 1) * w],
            &acc[(v + 1) * w..(v + 2) * w],
        );
        for (((s, &x), &y), &z) in col.iter_mut().zip(a).zip(b).zip(c) {
            *s = (x as u32 + y as u32 + z as u32) as f32;
        }
        let start = sm.len();
        sm.push(0.0);
        let n = w - 2;
        sm.extend(
            col[..n]
                .iter()
                .zip(&col[1..n + 1])
                .zip(&col[2..])
                .map(|((a, b), c)| a + b + c),
        );
        sm.push(0.0);
        row_max[v] = max_of(&sm[start..]);
    }
    sm.resize((end - base) * w, 0.0);
    let thr = 0.2 * max_of(&row_max);
    let mut out = Vec::new();
    // Maxima over their 5 × 5 neighbourhood, clipped at the border: a
    // sphere centred near the frame edge (half out of view) still has its
    // peak there. Ties go to the first in raster order.
    for v in (1..h - 1).filter(|&v| row_max[v] >= thr && row_max[v] > 0.0) {
        let row = &sm[at(v)..at(v) + w];
        let rows = v.saturating_sub(2).max(base)..(v + 3).min(end);
        for (ci, chunk) in row.chunks(16).enumerate() {
            if max_of(chunk) < thr {
                continue;
            }
            for (j, &x) in chunk.iter().enumerate() {
                let u = ci * 16 + j;
                if x < thr || x <= 0.0 {
                    continue;
                }
                let cols = u.saturating_sub(2)..(u + 3).min(w);
                let is_max = rows.clone().all(|vv| {
                    let r = &sm[at(vv)..at(vv) + w];
                    cols.clone().all(|uu| {
                        let y = r[uu];
                        (vv, uu) == (v, u) || y < x || (y == x && (vv, uu) > (v, u))
                    })
                });
                if is_max {
                    out.push((u, v, x));
                }
            }
        }
    }
    out.sort_by(|a, b| b.2.total_cmp(&a.2));
    out.truncate(limit);
    out
}

/// Edges binned into square cells, so that the edges near a point are
/// found without scanning them all (one candidate centre looks only at the
/// few cells within its largest radius).
struct EdgeGrid {
    cell: f32,
    cols: usize,
    rows: usize,
    /// `edges[start[c]..start[c + 1]]` lie in cell `c`, row-major.
    start: Vec<usize>,
    edges: Vec<Edge>,
}

impl EdgeGrid {
    fn new(edges: &[Edge], w: usize, h: usize, cell: f32) -> EdgeGrid {
        let cell = cell.max(1.0);
        let cols = (w as f32 / cell).ceil().max(1.0) as usize;
        let rows = (h as f32 / cell).ceil().max(1.0) as usize;
        let index = |e: &Edge| {
            let (i, j) = ((e.u / cell) as usize, (e.v / cell) as usize);
            j.min(rows - 1) * cols + i.min(cols - 1)
        };
        // Counting sort by cell.
        let mut start = vec![0usize; cols * rows + 1];
        for e in edges {
            start[index(e) + 1] += 1;
        }
        for c in 0..cols * rows {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut sorted = edges.to_vec();
        for e in edges {
            let c = index(e);
            sorted[next[c]] = *e;
            next[c] += 1;
        }
        EdgeGrid {
            cell,
            cols,
            rows,
            start,
            edges: sorted,
        }
    }

    /// Every edge in the cells meeting the square of half-side `reach`
    /// around `(a, b)` (a superset of those within `reach`).
    fn near(&self, a: f32, b: f32, reach: f32) -> impl Iterator<Item = &Edge> {
        let span = |x: f32, n: usize| {
            let lo = ((x - reach) / self.cell).floor().max(0.0) as usize;
            let hi = (((x + reach) / self.cell).floor().max(0.0) as usize).min(n - 1);
            lo..=hi
        };
        let (cols, rows) = (span(a, self.cols), span(b, self.rows));
        rows.flat_map(move |j| {
            let (c0, c1) = (j * self.cols + cols.start(), j * self.cols + cols.end());
            &self.edges[self.start[c0]..self.start[c1 + 1]]
        })
    }
}

/// Radius (coarse pixels) best supported by edges around centre `(a, b)`:
/// the distance histogram bin (3 px wide) with most edges whose gradient
/// points along the radius. Returns the radius and the fraction of angular
/// sectors around the centre holding at least one of those edges (a real
/// limb covers many sectors; an arc of a neighbouring circle only a few).
fn radius_at(grid: &EdgeGrid, a: f32, b: f32, rmin: f32, rmax: f32) -> Option<(f32, f64)> {
    let n = (rmax - rmin).ceil() as usize + 2;
    let mut hist = vec![0usize; n];
    let (lo2, hi2) = ((rmin - 0.5).max(0.0).powi(2), (rmax + 0.5).powi(2));
    // Edges within the searched radii whose gradient is radial (only those
    // support a circle here): offset from the centre and distance.
    let radial: Vec<(f32, f32, f32)> = grid
        .near(a, b, rmax + 0.5)
        .filter_map(|e| {
            let (du, dv) = (e.u - a, e.v - b);
            let d2 = du * du + dv * dv;
            if d2 < lo2 || d2 > hi2 || d2 <= 0.0 {
                return None;
            }
            let along = du * e.gu + dv * e.gv;
            (along * along >= 0.64 * d2).then(|| (du, dv, d2.sqrt()))
        })
        .collect();
    for &(_, _, d) in &radial {
        let i = ((d - rmin) + 0.5).floor().max(0.0) as usize;
        if i < n {
            hist[i] += 1;
        }
    }
    let score = |i: usize| {
        hist[i] + if i > 0 { hist[i - 1] } else { 0 } + hist.get(i + 1).copied().unwrap_or(0)
    };
    let best = (0..n).max_by_key(|&i| (score(i), i))?;
    if score(best) == 0 {
        return None;
    }
    let r = rmin + best as f32;
    // One sector per ~2 px of circumference, 12 to 64 of them.
    let sectors = ((std::f32::consts::PI * r) as u32).clamp(12, 64);
    let mut hit = 0u64;
    for &(du, dv, d) in &radial {
        if (d - r).abs() <= 1.5 {
            let t = dv.atan2(du) / std::f32::consts::TAU + 0.5;
            hit |= 1 << ((t * sectors as f32) as u32).min(sectors - 1);
        }
    }
    Some((r, hit.count_ones() as f64 / sectors as f64))
}

/// Refines a circle at full resolution from its approximate centre and
/// radius; `None` if too few limb rays find an edge.
pub fn refine<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    opts: &SphereOptions,
) -> Option<Circle> {
    refine_from(luma, center, radius, (0.25 * radius).clamp(3.0, 8.0), opts)
}

/// [`refine`] with the first pass searching `±band` px around the guess
/// (use a wide band when the guess comes from a coarse level).
pub fn refine_from<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    opts: &SphereOptions,
) -> Option<Circle> {
    let mut c = Circle {
        center,
        radius,
        support: 0.0,
        rms: f64::INFINITY,
        edge_sigma: 0.0,
    };
    // Two passes: a wide search band, then a narrower one around the first
    // fit; the narrow one is repeated around its own fit while that still
    // moves and scatters (a guess off by more than the band, e.g. one whose
    // dark limb had no Hough edges, converges over two or three).
    c = refine_once(luma, c.center, c.radius, band, Pass::Wide, opts)?;
    let mut precise = None;
    for _ in 0..4 {
        let Some(next) = refine_once(luma, c.center, c.radius, 4.0, Pass::Precise, opts) else {
            break;
        };
        precise = Some(next);
        let moved = (next.center - c.center).length() + (next.radius - c.radius).abs();
        c = next;
        if moved < 0.1 {
            break;
        }
    }
    // (A wide pass alone is not a result.)
    precise?;
    Some(c)
}

/// How one refinement pass finds the limb on each ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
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

fn refine_once<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    pass: Pass,
    opts: &SphereOptions,
) -> Option<Circle> {
    limb_pass(luma, center, radius, band, pass, opts).map(|(c, _)| c)
}

/// The limb points (inliers of the fit, pixels) found by a precise pass
/// around `circle`: for fitting a perspective model to the limb itself.
pub fn limb_points<L: Luma>(luma: &L, circle: &Circle, opts: &SphereOptions) -> Option<Vec<DVec2>> {
    limb_pass(luma, circle.center, circle.radius, 4.0, Pass::Precise, opts).map(|(_, p)| p)
}

/// One refinement pass: the fitted circle and its inlier limb points.
fn limb_pass<L: Luma>(
    luma: &L,
    center: DVec2,
    radius: f64,
    band: f64,
    pass: Pass,
    opts: &SphereOptions,
) -> Option<(Circle, Vec<DVec2>)> {
    let precise = pass == Pass::Precise;
    // One ray per 1.5 px of limb; coarse passes only need a rough circle.
    let max_rays = if precise { 1440 } else { 160 };
    let rays = ((std::f64::consts::TAU * radius / 1.5) as usize).clamp(48, max_rays);
    let patch = RingPatch::new(luma, (center.x, center.y), radius - band, radius + band);
    let ring = radius + 0.8 * band;
    let thr = opts
        .min_contrast
        .max(4.0 * noise_sigma(&patch, center, ring, 1));
    // What "leaving the background" means: beyond 4 σ of the background's
    // own variation, which on a textured wall (grain of a few pixels) is
    // its texture, seen in differences 3 px apart, not the pixel noise.
    // (Full-resolution passes only: a pyramid level has averaged the
    // texture away.)
    let leave = if pass != Pass::Coarse {
        thr.max(4.0 * noise_sigma(&patch, center, ring, 3))
    } else {
        thr
    };
    // Quarter-pixel samples (coarser for very wide bands, at most 255 per ray).
    let step = (2.0 * band / 254.0).max(0.25);
    let n = (2.0 * band / step) as usize + 1;
    let mut pts = Vec::with_capacity(rays);
    let mut contrast = Vec::with_capacity(rays);
    let mut prof = vec![0.0f32; n];
    // Ray directions by repeated rotation (no trigonometry per ray).
    let turn = DVec2::from_angle(std::f64::consts::TAU / rays as f64);
    let mut dir = DVec2::X;
    for k in 0..rays {
        if k > 0 {
            dir = turn.rotate(dir);
        }
        let start = center + dir * (radius - band);
        if !patch.profile((start.x, start.y), (dir.x, dir.y), step, &mut prof) {
            continue;
        }
        // Steepness across 1 px (4 samples).
        let step_at = |i: usize| (prof[i + 2] - prof[i - 2]).abs();
        let bg = prof[n - 6..].iter().sum::<f32>() / 6.0;
        let i = if pass != Pass::Wide {
            // The limb is the outermost place where the profile leaves the
            // background level: shading (a terminator, a highlight) can make
            // a steeper step further inside, never outside. The background
            // level is the mean of the ray's outer 1.5 px; leaving it means
            // the 1 px running mean differs from it by more than 4 σ of the
            // image noise. Then the steepest step within ±1.5 px of there.
            let Some(cross) = (1..n - 6).rev().find(|&i| {
                let m = (prof[i - 1] + prof[i] + prof[i + 1] + prof[i + 2]) * 0.25;
                (m - bg).abs() > leave
            }) else {
                continue;
            };
            let (lo, hi) = (cross.saturating_sub(6).max(3), (cross + 6).min(n - 4));
            if lo > hi {
                continue;
            }
            (lo..=hi)
                .max_by(|&x, &y| step_at(x).total_cmp(&step_at(y)))
                .unwrap_or(lo)
        } else {
            // A wide band reaches into the background, whose texture (a
            // grainy wall) leaves its level by more than the noise: take
            // the outermost local maximum of the step that is at least half
            // the ray's steepest (a sticker edge inside, steeper than a dim
            // limb, becomes an outlier for the trimming below).
            if n < 8 {
                continue;
            }
            let dmax = (3..n - 3).map(step_at).fold(0.0f32, f32::max);
            let floor = (0.5 * dmax).max(leave);
            match (4..n - 4).rev().find(|&i| {
                let d = step_at(i);
                d >= floor && d >= step_at(i - 1) && d >= step_at(i + 1)
            }) {
                Some(i) => i,
                None => continue,
            }
        };
        let d = step_at(i);
        if d < opts.min_contrast {
            continue;
        }
        // Sub-sample position: where the profile crosses half-way between the
        // background and the level just inside the step (0.75–1.5 px in). This
        // is less pulled inward than the steepest point by the Lambert
        // brightening just inside a lit limb.
        let rho = if !precise {
            // Parabolic peak of |step| (coarse passes: robust to a poor guess).
            let dm = (prof[i + 1] - prof[i - 3]).abs() as f64;
            let dp = (prof[i + 3] - prof[i - 1]).abs() as f64;
            let denom = dm - 2.0 * d as f64 + dp;
            let off = if denom.abs() > 1e-9 {
                (0.5 * (dm - dp) / denom).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            radius - band + (i as f64 + off) * step
        } else if i >= 6 {
            let inside = (prof[i - 6] + prof[i - 5] + prof[i - 4] + prof[i - 3]) / 4.0;
            let level = 0.5 * (inside + bg);
            let sign = if inside > bg { 1.0 } else { -1.0 };
            // First sample past the crossing, walking outward from inside the step.
            let j =
                (i.saturating_sub(4)..(i + 5).min(n)).find(|&j| sign * (prof[j] - level) <= 0.0);
            match j {
                Some(j) if j > 0 => {
                    let (a, b) = (prof[j - 1] - level, prof[j] - level);
                    let t = if (a - b).abs() > 1e-6 {
                        (a / (a - b)) as f64
                    } else {
                        0.5
                    };
                    radius - band + ((j - 1) as f64 + t.clamp(0.0, 1.0)) * step
                }
                _ => continue,
            }
        } else {
            continue;
        };
        pts.push(center + dir * rho);
        contrast.push(d);
    }
    let min_pts = (opts.min_support * rays as f64).max(6.0) as usize;
    if pts.len() < min_pts {
        return None;
    }
    let sigma = thr / 4.0;
    fit_outline(&pts, &contrast, sigma, rays, min_pts, opts, precise)
}

/// The outline through a ray's limb points: a circle, trimmed of outliers
/// (stickers at the limb, neighbours, highlights, rays where the limb has
/// no contrast against a textured wall) until the inlier set stops
/// changing; then, for a precise pass whose circle scatters more than the
/// noise explains, an ellipse (a sphere off the axis of a wide-angle lens
/// images as one), kept when it explains the points and is near round.
fn fit_outline(
    pts: &[DVec2],
    contrast: &[f32],
    sigma: f32,
    rays: usize,
    min_pts: usize,
    opts: &SphereOptions,
    precise: bool,
) -> Option<(Circle, Vec<DVec2>)> {
    let residual = |fit: &(DVec2, f64), p: DVec2| (p - fit.0).length() - fit.1;
    // A clean, well supported plain fit needs no consensus start (the
    // common case, and the cheap one); otherwise start from the consensus.
    let plain = trimmed(pts, None, min_pts, fit_circle, residual);
    let clean = plain.as_ref().is_some_and(|(f, k)| {
        let n = k.iter().filter(|&&x| x).count();
        n as f64 >= 0.8 * rays as f64
            && rms_of(pts, k, |p| residual(f, p)) <= opts.rms_limit(edge_sigma(k, contrast, sigma))
    });
    let (fit, keep) = match plain {
        Some(p) if clean || !precise => p,
        _ => trimmed(pts, consensus_circle(pts), min_pts, fit_circle, residual)?,
    };
    let predicted = edge_sigma(&keep, contrast, sigma);
    let mut circle = Circle {
        center: fit.0,
        radius: fit.1,
        support: keep.iter().filter(|&&k| k).count() as f64 / rays as f64,
        rms: rms_of(pts, &keep, |p| residual(&fit, p)),
        edge_sigma: predicted,
    };
    if precise && circle.rms > opts.rms_limit(predicted) {
        if let Some((e, ekeep)) = trimmed(pts, None, min_pts, fit_ellipse, Ellipse::distance) {
            let erms = rms_of(pts, &ekeep, |p| e.distance(p));
            let support = ekeep.iter().filter(|&&k| k).count() as f64 / rays as f64;
            // Near round: a sphere 45° off the axis of a pinhole lens
            // images with axes in ratio 1/cos 45° ≈ 1.41; past 1.5 the
            // "ellipse" is something else (two touching beads, a shadow).
            if erms < circle.rms && e.a <= 1.5 * e.b && support >= 0.9 * circle.support {
                circle = Circle {
                    center: e.center,
                    radius: (e.a * e.b).sqrt(),
                    support,
                    rms: erms,
                    edge_sigma: edge_sigma(&ekeep, contrast, sigma),
                };
                let inliers = pts.iter().zip(&ekeep).filter(|(_, k)| **k).map(|(p, _)| *p);
                return Some((circle, inliers.collect()));
            }
        }
    }
    let inliers = pts.iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| *p);
    Some((circle, inliers.collect()))
}

/// The points within 1 px of the circle through three of them that most
/// points agree with (64 triples spread around the ray order, so each spans
/// the visible arc): a start that strong edges inside the limb (bright
/// stickers on a dark limb, a neighbour) cannot drag, as they drag a least
/// squares fit of all points when half the limb has no contrast. `None` if
/// no triple gathers a third of the points.
fn consensus_circle(pts: &[DVec2]) -> Option<Vec<bool>> {
    let n = pts.len();
    if n < 9 {
        return None;
    }
    let (mut best, mut best_count) = (None, n / 3);
    for k in 0..64usize {
        let a = (k * 7919) % n;
        let b = (a + n / 3 + k % 5) % n;
        let c = (a + 2 * n / 3 - k % 7) % n;
        let Some((center, r)) = circle_through(pts[a], pts[b], pts[c]) else {
            continue;
        };
        // Within 1 px of the circle, without a square root.
        let (lo, hi) = ((r - 1.0).max(0.0).powi(2), (r + 1.0).powi(2));
        let count = pts
            .iter()
            .filter(|p| (lo..=hi).contains(&(**p - center).length_squared()))
            .count();
        if count > best_count {
            best_count = count;
            best = Some((center, r));
        }
    }
    let (center, r) = best?;
    Some(
        pts.iter()
            .map(|p| ((*p - center).length() - r).abs() <= 1.0)
            .collect(),
    )
}

/// The circle through three points, if they are not collinear.
fn circle_through(a: DVec2, b: DVec2, c: DVec2) -> Option<(DVec2, f64)> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * ab.perp_dot(ac);
    if d.abs() < 1e-9 {
        return None;
    }
    let (l1, l2) = (ab.length_squared(), ac.length_squared());
    let o = DVec2::new(ac.y * l1 - ab.y * l2, ab.x * l2 - ac.x * l1) / d;
    Some((a + o, o.length()))
}

/// Robust fit: fit the points of `start` (all if `None`), then repeatedly
/// drop those farther than three robust σ (1.4826 × the median absolute
/// residual, at least 0.5 px) and refit, until the inlier set stops
/// changing (at most 6 rounds). Returns the model and which points are
/// inliers.
fn trimmed<M>(
    pts: &[DVec2],
    start: Option<Vec<bool>>,
    min_pts: usize,
    fit: impl Fn(&[DVec2]) -> Option<M>,
    residual: impl Fn(&M, DVec2) -> f64,
) -> Option<(M, Vec<bool>)> {
    let mut keep = start.unwrap_or_else(|| vec![true; pts.len()]);
    let first: Vec<DVec2> = pts
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let mut model = fit(&first)?;
    for _ in 0..6 {
        let res: Vec<f64> = pts.iter().map(|p| residual(&model, *p)).collect();
        let mut abs: Vec<f64> = res
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(r, _)| r.abs())
            .collect();
        let mid = abs.len() / 2;
        let mad = *abs.select_nth_unstable_by(mid, f64::total_cmp).1;
        let cut = (3.0 * 1.4826 * mad).max(0.5);
        let next: Vec<bool> = res.iter().map(|r| r.abs() <= cut).collect();
        let n = next.iter().filter(|&&k| k).count();
        if n < min_pts {
            return None;
        }
        if next == keep {
            break;
        }
        keep = next;
        let inliers: Vec<DVec2> = pts
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        model = fit(&inliers)?;
    }
    Some((model, keep))
}

/// RMS of `residual` over the inliers.
fn rms_of(pts: &[DVec2], keep: &[bool], residual: impl Fn(DVec2) -> f64) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (p, _) in pts.iter().zip(keep).filter(|(_, k)| **k) {
        s += residual(*p).powi(2);
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

/// The limb points' scatter that the image noise alone predicts, pixels:
/// a crossing of a step of height `d` (per pixel) under noise σ lands
/// within about σ / d of the edge, and the two levels it is taken between
/// are each means of 4 noisy samples, which adds half as much again; RMS
/// over the inlier rays.
fn edge_sigma(keep: &[bool], contrast: &[f32], sigma: f32) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for (_, &d) in keep.iter().zip(contrast).filter(|(k, _)| **k) {
        s += (1.5 * sigma as f64 / d.max(1e-3) as f64).powi(2);
        n += 1;
    }
    (s / n.max(1) as f64).sqrt()
}

/// Robust σ of the image noise on a ring of radius `r` around `center`:
/// 1.4826 · median |I(u+`lag`, v) − I(u, v)| / √2 over up to 256 pixels
/// (lag 1: the pixel noise; a larger lag also sees texture of that scale).
fn noise_sigma(patch: &RingPatch, center: DVec2, r: f64, lag: usize) -> f32 {
    let turn = DVec2::from_angle(std::f64::consts::TAU / 256.0);
    let mut dir = DVec2::X;
    let mut d: Vec<f32> = Vec::with_capacity(256);
    for _ in 0..256 {
        let q = center + r * dir;
        dir = turn.rotate(dir);
        if q.x >= 0.0 && q.y >= 0.0 {
            let (u, v) = (q.x as usize, q.y as usize);
            if let (Some(a), Some(b)) = (patch.luma(u, v), patch.luma(u + lag, v)) {
                d.push((b - a).abs());
            }
        }
    }
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f32::total_cmp);
    1.4826 * *m / std::f32::consts::SQRT_2
}

/// Least-squares circle through points: algebraic (Kåsa) fit on centred,
/// scaled data, then geometric Gauss–Newton on Σ(|p − c| − r)².
pub fn fit_circle(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let mean = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let scale = (pts
        .iter()
        .map(|p| (*p - mean).length_squared())
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    if scale <= 1e-12 {
        return None;
    }
    // Kåsa: x² + y² + D x + E y + F = 0 on centred, scaled coordinates;
    // the normal equations from six sums (a 3 × 3 system).
    let (mut sxx, mut sxy, mut syy, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut sxz, mut syz, mut sz) = (0.0, 0.0, 0.0);
    for p in pts {
        let q = (*p - mean) / scale;
        let z = -(q.x * q.x + q.y * q.y);
        (sxx, sxy, syy, sx, sy) = (
            sxx + q.x * q.x,
            sxy + q.x * q.y,
            syy + q.y * q.y,
            sx + q.x,
            sy + q.y,
        );
        (sxz, syz, sz) = (sxz + q.x * z, syz + q.y * z, sz + z);
    }
    let n = pts.len() as f64;
    let m = Matrix3::new(sxx, sxy, sx, sxy, syy, sy, sx, sy, n);
    let sol = m.lu().solve(&Vector3::new(sxz, syz, sz))?;
    let c0 = DVec2::new(-sol[0] / 2.0, -sol[1] / 2.0);
    let r0sq = c0.length_squared() - sol[2];
    if r0sq.is_nan() || r0sq <= 0.0 {
        return None;
    }
    let mut c = c0 * scale + mean;
    let mut r = r0sq.sqrt() * scale;
    // Geometric refinement: Gauss–Newton on the residuals |p − c| − r, whose
    // Jacobian rows are (−cos, −sin, −1) of each point's direction.
    for _ in 0..10 {
        let (mut aa, mut ab, mut bb, mut a1, mut b1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut ra, mut rb, mut r1) = (0.0, 0.0, 0.0);
        for p in pts {
            let d = *p - c;
            let len = d.length().max(1e-12);
            let res = len - r;
            let (ja, jb) = (-d.x / len, -d.y / len);
            (aa, ab, bb, a1, b1) = (aa + ja * ja, ab + ja * jb, bb + jb * jb, a1 + ja, b1 + jb);
            (ra, rb, r1) = (ra + ja * res, rb + jb * res, r1 + res);
        }
        // (J has a −1 column: its sums enter with that sign.)
        let jtj = Matrix3::new(aa, ab, -a1, ab, bb, -b1, -a1, -b1, n);
        let delta = jtj.lu().solve(&Vector3::new(-ra, -rb, r1))?;
        c += DVec2::new(delta[0], delta[1]);
        r += delta[2];
        if delta.norm() < 1e-9 {
            break;
        }
    }
    (r > 0.0 && c.is_finite() && r.is_finite()).then_some((c, r))
}

/// An ellipse in pixels: centre, semi-axes `a ≥ b`, and the conic it came
/// from (on centred, scaled coordinates) for distances.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ellipse {
    center: DVec2,
    a: f64,
    b: f64,
    /// `A x² + B xy + C y² + D x + E y + F` on `q = (p − mean) / scale`.
    conic: [f64; 6],
    mean: DVec2,
    scale: f64,
}

impl Ellipse {
    /// Signed distance of `p` from the outline, pixels, to first order
    /// (Sampson: the conic's value over its gradient's length).
    fn distance(&self, p: DVec2) -> f64 {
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
/// gradient so that the algebraic error approaches the geometric one.
/// `None` if the conic is not a real ellipse.
fn fit_ellipse(pts: &[DVec2]) -> Option<Ellipse> {
    use nalgebra::{SMatrix, SVector};
    if pts.len() < 6 {
        return None;
    }
    let mean = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let scale = (pts
        .iter()
        .map(|p| (*p - mean).length_squared())
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    if scale <= 1e-12 {
        return None;
    }
    let qs: Vec<DVec2> = pts.iter().map(|p| (*p - mean) / scale).collect();
    let mut conic = [0.5, 0.0, 0.5, 0.0, 0.0, -0.5];
    for _ in 0..3 {
        let [a, b, c, d, e, _] = conic;
        let mut m = SMatrix::<f64, 5, 5>::zeros();
        let mut rhs = SVector::<f64, 5>::zeros();
        for q in &qs {
            let g = DVec2::new(2.0 * a * q.x + b * q.y + d, b * q.x + 2.0 * c * q.y + e);
            let w = 1.0 / g.length_squared().max(1e-6);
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
    // The pyramid: (scale, plane); scale 1 only when radii below 8 px are wanted.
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
    // Candidates per level: (level index, u, v, r) in that level's pixels.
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

/// Re-finds a sphere near its predicted circle without a Hough transform;
/// `None` if the refined circle lacks support or jumped in size.
pub fn track<L: Luma>(luma: &L, predicted: &Circle, opts: &SphereOptions) -> Option<Circle> {
    // A good prediction needs only narrow precise passes, each around the
    // last fit while it still moves (a prediction off by a few pixels
    // converges in two or three); otherwise the full two-band refinement.
    let mut quick: Option<Circle> = None;
    for _ in 0..4 {
        let from = quick.unwrap_or(*predicted);
        let Some(c) = refine_once(luma, from.center, from.radius, 4.0, Pass::Precise, opts) else {
            quick = None;
            break;
        };
        let moved = (c.center - from.center).length() + (c.radius - from.radius).abs();
        quick = Some(c);
        if moved < 0.5 {
            break;
        }
    }
    let quick = quick.filter(|c| {
        (c.center - predicted.center).length() < 0.25 * predicted.radius
            && c.rms <= opts.rms_limit(c.edge_sigma)
    });
    let c = match quick {
        Some(c) => c,
        None => refine(luma, predicted.center, predicted.radius, opts)?,
    };
    let ok = c.support >= opts.min_support
        && (c.radius - predicted.radius).abs() < 0.15 * predicted.radius + 1.0
        && (c.center - predicted.center).length() < 0.5 * predicted.radius;
    ok.then_some(c)
}

/// [`track`], then, when only part of the limb is seen (support below
/// 0.9: a limb too dark against the background on one side, a neighbour,
/// the frame edge), the centre refitted with the radius held at
/// `radius_px`, the sphere's radius from earlier frames. On a partial arc
/// the centre and radius of a free fit trade off (measured on a half-seen
/// bead: the centre jittered by 0.5 px from frame to frame with the radius
/// by 0.6 px, in step); the sphere's size does not change between frames.
/// Returns the refined circle (radius `radius_px`, or the free fit when
/// the limb is well seen) and the free fit's radius.
pub fn track_sized<L: Luma>(
    luma: &L,
    predicted: &Circle,
    radius_px: Option<f64>,
    opts: &SphereOptions,
) -> Option<(Circle, f64)> {
    let c = track(luma, predicted, opts)?;
    let free = c.radius;
    let Some(r) = radius_px.filter(|r| (r - free).abs() < 0.1 * free + 1.0) else {
        return Some((c, free));
    };
    if c.support >= 0.9 {
        return Some((c, free));
    }
    let Some(pts) = limb_points(luma, &c, opts) else {
        return Some((c, free));
    };
    match fit_center_at_radius(&pts, r, c.center) {
        Some(center) => Some((
            Circle {
                center,
                radius: r,
                ..c
            },
            free,
        )),
        None => Some((c, free)),
    }
}

/// The centre of the circle of radius `r` through points, by Gauss–Newton
/// on Σ(|p − c| − r)² from `start`, points farther than three robust σ
/// (at least 0.5 px) dropped after the first solve.
fn fit_center_at_radius(pts: &[DVec2], r: f64, start: DVec2) -> Option<DVec2> {
    let mut c = start;
    let mut keep: Vec<bool> = vec![true; pts.len()];
    for round in 0..3 {
        for _ in 0..8 {
            let (mut aa, mut ab, mut bb, mut ra, mut rb) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for (p, _) in pts.iter().zip(&keep).filter(|(_, k)| **k) {
                let d = *p - c;
                let len = d.length().max(1e-12);
                let res = len - r;
                let (ja, jb) = (-d.x / len, -d.y / len);
                (aa, ab, bb) = (aa + ja * ja, ab + ja * jb, bb + jb * jb);
                (ra, rb) = (ra + ja * res, rb + jb * res);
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
        let mid = abs.len() / 2;
        let mad = *abs.select_nth_unstable_by(mid, f64::total_cmp).1;
        let cut = (3.0 * 1.4826 * mad).max(0.5);
        keep = pts
            .iter()
            .map(|p| ((*p - c).length() - r).abs() <= cut)
            .collect();
    }
    c.is_finite().then_some(c)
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
        };
        let c = track(&p, &prev, &SphereOptions::default()).unwrap();
        assert!((c.center - DVec2::new(52.0, 50.0)).length() < 0.02);
    }
}

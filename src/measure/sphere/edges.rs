//! Sobel edges of a luminance plane above a fraction of its largest
//! gradient: the input of both accumulators.

use crate::measure::image::Plane;

/// One edge pixel: position and unit gradient (coarse-image pixels).
#[derive(Debug, Clone, Copy)]
pub(super) struct Edge {
    pub(super) u: f32,
    pub(super) v: f32,
    pub(super) gu: f32,
    pub(super) gv: f32,
}

/// Sobel gradient `(gu, gv)` at interior pixel `(u, v)`.
#[inline]
pub(super) fn sobel(p: &Plane, u: usize, v: usize) -> (f32, f32) {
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
pub(super) fn max_of(x: &[f32]) -> f32 {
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
pub(super) fn edges(p: &Plane, fraction: f32) -> Vec<Edge> {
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

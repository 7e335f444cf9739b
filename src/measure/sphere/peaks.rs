//! Accumulator peaks, and the radius best supported by radial edges around
//! a peak (with the share of the circle those edges cover).

use super::edges::{Edge, max_of};

/// Local maxima of a 3 × 3-smoothed accumulator, strongest first; rows
/// not `voted` (nor next to one that is) are known to be zero.
pub(super) fn peaks(
    acc: &[u16],
    voted: &[bool],
    w: usize,
    h: usize,
    limit: usize,
) -> Vec<(usize, usize, f32)> {
    if w < 5 || h < 5 {
        return Vec::new();
    }
    let Some(Smoothed {
        sm,
        base,
        end,
        row_max,
    }) = box_sum(acc, voted, w, h)
    else {
        return Vec::new();
    };
    let at = |v: usize| (v - base) * w;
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

/// The accumulator's 3 × 3 box sums over the rows `base..end` (the rest
/// are zero), with each row's largest.
struct Smoothed {
    sm: Vec<f32>,
    base: usize,
    end: usize,
    row_max: Vec<f32>,
}

/// Separable 3 × 3 box sum: vertical triples, then horizontal, over the
/// rows next to a vote only (the rest are zero) plus the two either side
/// that the 5 × 5 maximum test reads; rows are appended in order so the
/// plane is written once, never zero-filled. `None` without votes.
fn box_sum(acc: &[u16], voted: &[bool], w: usize, h: usize) -> Option<Smoothed> {
    let near = |v: usize| voted[v - 1] || voted[v] || voted[v + 1];
    let (Some(lo), Some(hi)) = (
        (1..h - 1).find(|&v| near(v)),
        (1..h - 1).rfind(|&v| near(v)),
    ) else {
        return None;
    };
    let (base, end) = (lo.saturating_sub(2), (hi + 3).min(h));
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
    Some(Smoothed {
        sm,
        base,
        end,
        row_max,
    })
}

/// Edges binned into square cells, so that the edges near a point are
/// found without scanning them all (one candidate centre looks only at the
/// few cells within its largest radius).
pub(super) struct EdgeGrid {
    pub(super) cell: f32,
    pub(super) cols: usize,
    pub(super) rows: usize,
    /// `edges[start[c]..start[c + 1]]` lie in cell `c`, row-major.
    pub(super) start: Vec<usize>,
    pub(super) edges: Vec<Edge>,
}

impl EdgeGrid {
    pub(super) fn new(edges: &[Edge], w: usize, h: usize, cell: f32) -> EdgeGrid {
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
    pub(super) fn near(&self, a: f32, b: f32, reach: f32) -> impl Iterator<Item = &Edge> {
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
pub(super) fn radius_at(
    grid: &EdgeGrid,
    a: f32,
    b: f32,
    rmin: f32,
    rmax: f32,
) -> Option<(f32, f64)> {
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

//! The circular Hough accumulators (Lin & Yang §2.1): the paper's full
//! (a, b, r) votes with ties averaged, and votes along each edge's gradient
//! into (a, b).

use super::edges::Edge;

/// Gradient-direction accumulator over centres (a, b), coarse pixels: each
/// edge votes once per pixel of radius in `[rmin, rmax]`, on both sides
/// (the sphere may be brighter or darker than what surrounds it). Returns
/// the accumulator and which of its rows hold any vote.
pub(super) fn accumulate_gradient(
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
pub(super) fn paper_circles(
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

//! Connected labels of a mask, as runs (union-find over row runs, 8-connected).

/// A horizontal run of set mask pixels: row `v`, columns `u0..u1` (mask
/// coordinates), and the blob it belongs to (labels from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub v: usize,
    /// First column.
    pub u0: usize,
    /// One past the last column.
    pub u1: usize,
    /// Blob label, 1 to the label count.
    pub label: u32,
}

/// Connected components (8-connectivity) of a mask, on runs: each row's
/// runs of set pixels are joined by union–find to the runs of the row above
/// that touch them (diagonals included). Returns the runs, row by row, and
/// the label count. Work grows with the runs, not the pixels, so the mostly
/// empty square around a sphere costs one scan.
pub(crate) fn label_runs(mask: &[bool], w: usize, h: usize) -> (Vec<Run>, u32) {
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<u32> = vec![0];
    let mut above = 0..0;
    for (v, row) in mask.chunks_exact(w.max(1)).take(h).enumerate() {
        let first = runs.len();
        let (mut u, mut p) = (0, above.start);
        while let Some(a) = row[u..].iter().position(|&b| b).map(|o| u + o) {
            let e = row[a..].iter().position(|&b| !b).map_or(w, |o| a + o);
            u = e;
            // Runs above touching [a, e) with diagonals: u1 ≥ a and u0 ≤ e.
            while p < above.end && runs[p].u1 < a {
                p += 1;
            }
            let mut label = 0;
            let mut q = p;
            while q < above.end && runs[q].u0 <= e {
                let l = runs[q].label;
                if label == 0 {
                    label = l;
                } else {
                    let (x, y) = (find(&mut parent, label), find(&mut parent, l));
                    if x != y {
                        parent[x.max(y) as usize] = x.min(y);
                    }
                }
                q += 1;
            }
            if label == 0 {
                label = parent.len() as u32;
                parent.push(label);
            }
            runs.push(Run {
                v,
                u0: a,
                u1: e,
                label,
            });
            if e >= w {
                break;
            }
        }
        above = first..runs.len();
    }
    // Flatten to consecutive labels.
    let mut remap = vec![0u32; parent.len()];
    let mut next = 0u32;
    for l in 1..parent.len() as u32 {
        let root = find(&mut parent, l);
        if remap[root as usize] == 0 {
            next += 1;
            remap[root as usize] = next;
        }
        remap[l as usize] = remap[root as usize];
    }
    for r in runs.iter_mut() {
        r.label = remap[r.label as usize];
    }
    (runs, next)
}

#[cfg(test)]
mod tests {
    use super::label_runs;

    #[test]
    fn labels_split_blobs_and_join_diagonals() {
        #[rustfmt::skip]
        let m = [
            true,  false, false, true,
            false, true,  false, true,
            false, false, false, false,
            true,  true,  false, false,
        ];
        let (runs, n) = label_runs(&m, 4, 4);
        assert_eq!(n, 3);
        let at = |u: usize, v: usize| {
            runs.iter()
                .find(|r| r.v == v && (r.u0..r.u1).contains(&u))
                .map(|r| r.label)
        };
        assert_eq!(at(0, 0), at(1, 1)); // diagonal neighbours join
        assert_ne!(at(0, 0), at(3, 0));
        assert_eq!(at(0, 3), at(1, 3));
        assert_eq!(at(2, 0), None);
    }

    #[test]
    fn run_labels_match_a_flood_fill_on_random_masks() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for case in 0..200 {
            let (w, h) = (rng.gen_range(1..40), rng.gen_range(1..40));
            let density = rng.gen_range(0.05..0.7);
            let m: Vec<bool> = (0..w * h).map(|_| rng.gen_bool(density)).collect();
            let (runs, n) = label_runs(&m, w, h);
            let mut lab = vec![0u32; w * h];
            for r in &runs {
                assert!(r.u0 < r.u1 && r.u1 <= w && r.label >= 1 && r.label <= n);
                for u in r.u0..r.u1 {
                    assert!(m[r.v * w + u] && lab[r.v * w + u] == 0, "case {case}");
                    lab[r.v * w + u] = r.label;
                }
            }
            // Reference: breadth-first flood fill, 8-connected.
            let mut seen = vec![false; w * h];
            let mut blobs = 0;
            for s in 0..w * h {
                if !m[s] || seen[s] {
                    continue;
                }
                blobs += 1;
                let mut queue = vec![s];
                seen[s] = true;
                while let Some(i) = queue.pop() {
                    assert!(lab[i] == lab[s], "case {case}: pixel {i} split from {s}");
                    let (u, v) = ((i % w) as i64, (i / w) as i64);
                    for (du, dv) in [
                        (-1, -1),
                        (0, -1),
                        (1, -1),
                        (-1, 0),
                        (1, 0),
                        (-1, 1),
                        (0, 1),
                        (1, 1),
                    ] {
                        let (x, y) = (u + du, v + dv);
                        if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                            let j = y as usize * w + x as usize;
                            if m[j] && !seen[j] {
                                seen[j] = true;
                                queue.push(j);
                            }
                        }
                    }
                }
            }
            assert_eq!(n, blobs, "case {case}: {w}x{h}");
            assert_eq!(
                lab.iter().filter(|&&l| l > 0).count(),
                m.iter().filter(|&&b| b).count()
            );
        }
    }
}

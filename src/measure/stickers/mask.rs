//! The pixel tests (the paper's index rule, the chroma rule, the learned
//! surface) and the mask over one sphere's disk.

use glam::DVec2;

use crate::measure::image::{Image, Luma, Raw};
use crate::measure::lift::SphereLift;
use crate::measure::sphere::Circle;
use crate::measure::stickers::kind::{StickerKind, SurfaceModel};

use super::{ColorRule, StickerOptions};

/// Whether a pixel's colour passes the rule for `target`.
#[inline]
pub fn is_sticker(rgb: [f32; 3], target: [f32; 3], rule: &ColorRule) -> bool {
    match *rule {
        // (Needs a learned surface: see [`SurfaceModel::classify`].)
        ColorRule::Surface => false,
        ColorRule::Index { c } => {
            let k = dominant(target);
            let (o1, o2) = ((k + 1) % 3, (k + 2) % 3);
            rgb[k] > rgb[o1] + c && rgb[k] > rgb[o2] + c
        }
        ColorRule::Chroma { tolerance, min_sum } => {
            let s = rgb[0] + rgb[1] + rgb[2];
            let t = target[0] + target[1] + target[2];
            if s < min_sum || t <= 0.0 {
                return false;
            }
            let d: f32 = (0..3).map(|i| (rgb[i] / s - target[i] / t).powi(2)).sum();
            d < tolerance * tolerance
        }
    }
}

/// [`is_sticker`] for one target with its constants worked out once, and
/// no division per pixel (the chromaticity distance is compared after
/// multiplying through by the pixel's channel sum squared).
enum Test {
    Index {
        k: usize,
        c: f32,
    },
    Chroma {
        t: [f32; 3],
        tol2: f32,
        min_sum: f32,
    },
    Never,
}

impl Test {
    fn new(target: [f32; 3], rule: &ColorRule) -> Test {
        match *rule {
            ColorRule::Surface => Test::Never,
            ColorRule::Index { c } => Test::Index {
                k: dominant(target),
                c,
            },
            ColorRule::Chroma { tolerance, min_sum } => {
                let sum = target[0] + target[1] + target[2];
                if sum > 0.0 {
                    Test::Chroma {
                        t: target.map(|x| x / sum),
                        tol2: tolerance * tolerance,
                        min_sum,
                    }
                } else {
                    Test::Never
                }
            }
        }
    }

    /// [`is_sticker`] over a run of raw RGB samples (`k` converts them to
    /// 8-bit units), OR-ed into `out`. The rule is matched once, not per
    /// pixel, and its thresholds are moved into raw units (the chromaticity
    /// is scale-free), so the loops are branch-free.
    fn mark<T: Copy + Into<f32>>(&self, raw: &[T], k: f32, out: &mut [bool]) {
        let px = raw.chunks_exact(3);
        match *self {
            Test::Index { k: ch, c } => {
                let (o1, o2, c) = ((ch + 1) % 3, (ch + 2) % 3, c / k);
                for (o, p) in out.iter_mut().zip(px) {
                    let (a, b, d) = (p[ch].into(), p[o1].into(), p[o2].into());
                    *o |= (a > b + c) & (a > d + c);
                }
            }
            Test::Chroma { t, tol2, min_sum } => {
                let min_sum = min_sum / k;
                for (o, p) in out.iter_mut().zip(px) {
                    let (r, g, b): (f32, f32, f32) = (p[0].into(), p[1].into(), p[2].into());
                    let s = r + g + b;
                    let (d0, d1, d2) = (r - t[0] * s, g - t[1] * s, b - t[2] * s);
                    *o |= (s >= min_sum) & (d0 * d0 + d1 * d1 + d2 * d2 < tol2 * s * s);
                }
            }
            Test::Never => {}
        }
    }
}

fn dominant(c: [f32; 3]) -> usize {
    if c[0] >= c[1] && c[0] >= c[2] {
        0
    } else if c[1] >= c[2] {
        1
    } else {
        2
    }
}

/// The colours of the fixed-colour rules (index, chroma).
fn colors(opts: &StickerOptions) -> Vec<[f32; 3]> {
    opts.kinds
        .iter()
        .filter_map(|m| match m {
            StickerKind::Color(c) => Some(*c),
            _ => None,
        })
        .collect()
}

/// The disk's rows inside the bounding square `[u0, u1] × [v0, v1]`: for
/// each row `v`, the span `ua..=ub` of pixels whose centre lies inside.
fn disk_rows(
    circle: &Circle,
    (u0, u1, v0, v1): (i64, i64, i64, i64),
) -> impl Iterator<Item = (usize, i64, i64)> + '_ {
    let r2 = circle.radius * circle.radius;
    let inside = move |u: i64, dv: f64| {
        let du = u as f64 - circle.center.x;
        du * du + dv * dv < r2
    };
    (v0..=v1).filter_map(move |v| {
        let dv = v as f64 - circle.center.y;
        // A first guess from the circle, then trimmed or widened by the
        // exact test at its ends.
        let half = (r2 - dv * dv).max(0.0).sqrt();
        let mut ua = ((circle.center.x - half).round() as i64).clamp(u0, u1);
        let mut ub = ((circle.center.x + half).round() as i64).clamp(u0, u1);
        while ua > u0 && inside(ua - 1, dv) {
            ua -= 1;
        }
        while ua <= ub && !inside(ua, dv) {
            ua += 1;
        }
        while ub < u1 && inside(ub + 1, dv) {
            ub += 1;
        }
        while ub >= ua && !inside(ub, dv) {
            ub -= 1;
        }
        (ua <= ub).then_some(((v - v0) as usize, ua, ub))
    })
}

/// Sticker mask over the sphere's bounding square: `(u0, v0, w, h, mask)`
/// with `mask` holding 0 for no sticker, 1 + the pixel's class for a
/// sticker pixel, `kind::BLIND` for one too dark to judge. The
/// [`ColorRule::Surface`] rule reads `model` (and `lift` for the shading);
/// without a model it marks nothing.
pub fn mask(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
    model: Option<&SurfaceModel>,
    opts: &StickerOptions,
) -> (usize, usize, usize, usize, Vec<u8>) {
    let (w, h) = image.dims();
    let (w, h) = (w as i64, h as i64);
    let r = circle.radius;
    let u0 = ((circle.center.x - r).floor() as i64).clamp(0, w - 1);
    let u1 = ((circle.center.x + r).ceil() as i64).clamp(0, w - 1);
    let v0 = ((circle.center.y - r).floor() as i64).clamp(0, h - 1);
    let v1 = ((circle.center.y + r).ceil() as i64).clamp(0, h - 1);
    let (bw, bh) = ((u1 - u0 + 1) as usize, (v1 - v0 + 1) as usize);
    let mut m = vec![0u8; bw * bh];
    let k = image.scale();
    if opts.rule == ColorRule::Surface {
        let Some(model) = model else {
            return (u0 as usize, v0 as usize, bw, bh, m);
        };
        let test = model.classifier();
        for (j, ua, ub) in disk_rows(circle, (u0, u1, v0, v1)) {
            let v = v0 as usize + j;
            let row = &mut m[j * bw..(j + 1) * bw];
            let span = &mut row[(ua - u0) as usize..=(ub - u0) as usize];
            let normal = |i: usize| lift.direction(DVec2::new((ua as usize + i) as f64, v as f64));
            match image.row_rgb(v, ua as usize, ub as usize + 1) {
                Raw::Eight(d) => test.mark_row(d, k, span, normal),
                Raw::Sixteen(d) => test.mark_row(d, k, span, normal),
            }
        }
        settle_whitish(&mut m, bw, bh);
        return (u0 as usize, v0 as usize, bw, bh, m);
    }
    let tests: Vec<Test> = colors(opts)
        .iter()
        .map(|t| Test::new(*t, &opts.rule))
        .collect();
    let mut hit = vec![false; bw];
    for (j, ua, ub) in disk_rows(circle, (u0, u1, v0, v1)) {
        let v = v0 as usize + j;
        let row = &mut m[j * bw..(j + 1) * bw];
        let span = &mut row[(ua - u0) as usize..=(ub - u0) as usize];
        let px = image.row_rgb(v, ua as usize, ub as usize + 1);
        for (c, t) in tests.iter().enumerate() {
            let hit = &mut hit[..span.len()];
            hit.fill(false);
            match px {
                Raw::Eight(d) => t.mark(d, k, hit),
                Raw::Sixteen(d) => t.mark(d, k, hit),
            }
            for (s, &h) in span.iter_mut().zip(hit.iter()) {
                if h && *s == 0 {
                    *s = c as u8 + 1;
                }
            }
        }
    }
    (u0 as usize, v0 as usize, bw, bh, m)
}

/// Whitish pixels (see [`kind::WHITISH`]) whose four neighbours are all
/// whitish or blind are a highlight's core and become blind; the rest (the
/// one- or two-pixel blend ring around a sticker) are surface.
fn settle_whitish(m: &mut [u8], w: usize, h: usize) {
    use crate::measure::stickers::kind::{BLIND, WHITISH};
    if !m.contains(&WHITISH) {
        return;
    }
    let dark = |x: u8| x == WHITISH || x == BLIND;
    let core: Vec<usize> = (0..m.len())
        .filter(|&i| {
            let (u, v) = (i % w, i / w);
            m[i] == WHITISH
                && u > 0
                && v > 0
                && u + 1 < w
                && v + 1 < h
                && dark(m[i - 1])
                && dark(m[i + 1])
                && dark(m[i - w])
                && dark(m[i + w])
        })
        .collect();
    for x in m.iter_mut() {
        if *x == WHITISH {
            *x = 0;
        }
    }
    for i in core {
        m[i] = BLIND;
    }
}

#[cfg(test)]
mod tests {
    use crate::measure::stickers::ColorRule;

    use super::{Test, is_sticker};

    #[test]
    fn paper_index_condition_for_red_and_green() {
        let red = [200.0, 40.0, 50.0];
        let rule = ColorRule::Index { c: 40.0 };
        assert!(is_sticker([180.0, 60.0, 70.0], red, &rule));
        assert!(!is_sticker([253.0, 250.0, 251.0], red, &rule)); // white (paper's example)
        assert!(!is_sticker([27.0, 20.0, 23.0], red, &rule)); // black
        assert!(is_sticker([20.0, 120.0, 30.0], [0.0, 255.0, 0.0], &rule));
    }

    #[test]
    fn chroma_rule_keeps_dark_sticker_pixels_and_rejects_highlights() {
        let target = [30.0, 160.0, 40.0];
        let rule = ColorRule::Chroma {
            tolerance: 0.12,
            min_sum: 30.0,
        };
        assert!(is_sticker([6.0, 32.0, 8.0], target, &rule)); // same hue at 20 % brightness
        assert!(!is_sticker([240.0, 250.0, 240.0], target, &rule)); // near-white highlight
        let index = ColorRule::Index { c: 40.0 };
        assert!(!is_sticker([6.0, 32.0, 8.0], target, &index)); // the paper's rule loses it
    }

    #[test]
    fn precomputed_test_agrees_with_the_rule() {
        // A grid of pixel colours against both rules and three targets, as
        // 8- and 16-bit samples; the division-free form in raw units may
        // differ only within float rounding of the boundary, which this grid
        // (integer steps of 7) does not touch.
        let rules = [
            ColorRule::Index { c: 40.0 },
            ColorRule::Chroma {
                tolerance: 0.12,
                min_sum: 30.0,
            },
        ];
        let targets = [[200.0, 40.0, 50.0], [30.0, 160.0, 40.0], [0.0, 0.0, 0.0]];
        let grid: Vec<u16> = (0..256u16)
            .step_by(7)
            .flat_map(|r| {
                (0..256u16)
                    .step_by(7)
                    .flat_map(move |g| (0..256u16).step_by(7).flat_map(move |b| [r, g, b]))
            })
            .collect();
        let mut hits = 0;
        for rule in &rules {
            for t in targets {
                let test = Test::new(t, rule);
                for (k, scale) in [(1.0f32, 1u16), (255.0 / 65535.0, 257)] {
                    let raw: Vec<u16> = grid.iter().map(|&x| x * scale).collect();
                    let mut out = vec![false; raw.len() / 3];
                    if scale == 1 {
                        let narrow: Vec<u8> = raw.iter().map(|&x| x as u8).collect();
                        test.mark(&narrow, k, &mut out);
                    } else {
                        test.mark(&raw, k, &mut out);
                    }
                    for (o, p) in out.iter().zip(grid.chunks_exact(3)) {
                        let px = [p[0], p[1], p[2]].map(|x| x as f32);
                        let want = is_sticker(px, t, rule);
                        assert_eq!(*o, want, "{rule:?} {t:?} {p:?} x {scale}");
                        hits += want as usize;
                    }
                }
            }
        }
        assert!(hits > 2000, "{hits}");
    }
}

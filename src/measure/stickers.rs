//! Sticker segmentation (Lin & Yang §2.1): colour mask, then connected
//! labels, then blob statistics.
//!
//! Takes a frame's colour planes and one detected sphere, gives the stickers
//! on it. The mask scans the sphere's bounding square, as the paper does, and
//! keeps pixels inside the disk that pass a colour condition:
//! - [`ColorRule::Index`], the paper's index condition: for a red target,
//!   `R > G + C and R > B + C`; likewise for green or blue (the target's
//!   dominant channel must exceed both others by C);
//! - [`ColorRule::Chroma`], our addition: the pixel's chromaticity
//!   `(r, g, b)/(r + g + b)` lies within a distance of the target's, and the
//!   pixel is not too dark. Chromaticity does not change with shading, so it
//!   keeps sticker pixels in the dark limb the index condition loses, and a
//!   white highlight (grey chromaticity) is never taken for a sticker.
//!
//! Each sticker gets two centres: the paper's 2D pixel mean, and a
//! sphere-surface centre (every pixel lifted onto the sphere and averaged
//! there, weighted by `1/z'` for the surface area a pixel covers), which
//! removes the 2D mean's bias toward the disk centre near the limb.

use glam::{DVec2, DVec3};

use super::lift::{Lifter, SphereLift};
use super::markers::{self, Marker, SurfaceModel};
use super::planes::{Image, Luma, Raw};
use super::sphere::Circle;

/// The condition for sticker pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorRule {
    /// Departure from the sphere's own surface, learned from the data (see
    /// [`markers`]): works for any marker colour, dark and bright marks and
    /// grey frames. The default.
    Surface,
    /// The paper's index condition with threshold C (8-bit units).
    Index {
        /// Threshold C.
        c: f32,
    },
    /// Chromaticity within `tolerance` of the target's, and `R + G + B`
    /// above `min_sum` (8-bit units).
    Chroma {
        /// Largest Euclidean chromaticity distance.
        tolerance: f32,
        /// Smallest channel sum.
        min_sum: f32,
    },
}

/// Options of sticker segmentation.
#[derive(Debug, Clone, PartialEq)]
pub struct StickerOptions {
    /// What the marks look like; a pixel of any of them is a sticker pixel.
    /// Default `[Marker::Auto]`. The paper's index rule and the chroma rule
    /// use the colours only.
    pub markers: Vec<Marker>,
    /// Pixel condition. Default [`ColorRule::Surface`].
    pub rule: ColorRule,
    /// Blobs smaller than this many pixels are dropped as specks. Default 6.
    pub min_area_px: usize,
    /// A blob with a pixel farther than `radius − limb_margin_px` from the
    /// centre is flagged as cut by the limb. Default 1.5.
    pub limb_margin_px: f64,
    /// A blob whose surface centre is farther than this from the view
    /// direction is flagged too, degrees. Default 72. Near the limb the
    /// shading is dark enough that a sticker's last pixels fail the colour
    /// rule before the limb is reached, so the pixel test alone misses
    /// stickers that are partly hidden.
    pub max_view_angle_deg: f64,
}

impl Default for StickerOptions {
    fn default() -> Self {
        StickerOptions {
            markers: vec![Marker::Auto],
            rule: ColorRule::Surface,
            min_area_px: 6,
            limb_margin_px: 1.5,
            max_view_angle_deg: 72.0,
        }
    }
}

/// One segmented sticker.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Number of pixels.
    pub area_px: usize,
    /// The paper's centre: the mean pixel position `(Σx/N, Σy/N)`, pixels.
    pub mean_px: DVec2,
    /// Sphere-surface centre: unit vector from the sphere centre, camera frame.
    pub surface_dir: DVec3,
    /// The paper's centre lifted onto the sphere: unit vector, camera frame.
    pub mean_dir: DVec3,
    /// Whether the blob's outline is cut: it reaches the limb, faces the
    /// camera too obliquely, or touches the edge of the frame (a sphere
    /// partly out of view: the visible part of a sticker there moves its
    /// centroid as the sticker turns into view).
    pub at_limb: bool,
    /// Surface area covered on the sphere, in units of the sphere radius²
    /// (Σ 1/z' over the pixels, divided by R²).
    pub surface_area: f64,
    /// Whether the blob looks like two or more touching stickers merged
    /// (surface area over 1.7 × the median of the frame's whole blobs of
    /// its class).
    pub merged: bool,
    /// The marker class it belongs to (index into the learned classes, or
    /// into the colours for the index and chroma rules).
    pub class: u8,
    /// Mean luminance inside over the mean of the surface just beside it
    /// (`None` when nothing beside it is surface).
    pub local_ratio: Option<f64>,
}

impl Blob {
    /// Whether a dark (bright) blob is darker (brighter) than the surface
    /// right beside it past the class's own ratio threshold. The pixel test
    /// compares with the fitted shading, a smooth function of the normal
    /// that cannot follow every real shading (Lambert's clamp at the
    /// terminator: measured, a dim crescent there read as 4 dark blobs
    /// per frame); a mark has an edge, and its contrast with its own
    /// surroundings is the mark's contrast, while a shading misfit's is
    /// near 1.
    fn local_contrast_passes(&self, dark: bool, threshold: f32) -> bool {
        match self.local_ratio {
            None => true,
            Some(r) if dark => r < threshold as f64,
            Some(r) => r > threshold as f64,
        }
    }

    /// Whether the blob's centre can be trusted in a fit.
    pub fn usable(&self) -> bool {
        !self.at_limb && !self.merged
    }
}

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
    opts.markers
        .iter()
        .filter_map(|m| match m {
            Marker::Color(c) => Some(*c),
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
/// sticker pixel, [`markers::BLIND`] for one too dark to judge. The
/// [`ColorRule::Surface`] rule reads `model` (and `lift` for the shading);
/// without a model it marks nothing.
pub fn mask(
    planes: &Image,
    circle: &Circle,
    lift: &SphereLift,
    model: Option<&SurfaceModel>,
    opts: &StickerOptions,
) -> (usize, usize, usize, usize, Vec<u8>) {
    let (w, h) = planes.dims();
    let (w, h) = (w as i64, h as i64);
    let r = circle.radius;
    let u0 = ((circle.center.x - r).floor() as i64).clamp(0, w - 1);
    let u1 = ((circle.center.x + r).ceil() as i64).clamp(0, w - 1);
    let v0 = ((circle.center.y - r).floor() as i64).clamp(0, h - 1);
    let v1 = ((circle.center.y + r).ceil() as i64).clamp(0, h - 1);
    let (bw, bh) = ((u1 - u0 + 1) as usize, (v1 - v0 + 1) as usize);
    let mut m = vec![0u8; bw * bh];
    let k = planes.scale();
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
            match planes.row_rgb(v, ua as usize, ub as usize + 1) {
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
        let px = planes.row_rgb(v, ua as usize, ub as usize + 1);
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

/// Whitish pixels (see [`markers::WHITISH`]) whose four neighbours are all
/// whitish or blind are a highlight's core and become blind; the rest (the
/// one- or two-pixel blend ring around a sticker) are surface.
fn settle_whitish(m: &mut [u8], w: usize, h: usize) {
    use markers::{BLIND, WHITISH};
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
pub fn label_runs(mask: &[bool], w: usize, h: usize) -> (Vec<Run>, u32) {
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

/// Segments the stickers on one sphere, lifting with `lifter` about its
/// circle (the surface model, for the default rule, is learned from this
/// frame).
pub fn stickers(
    planes: &Image,
    circle: &Circle,
    lifter: &Lifter,
    opts: &StickerOptions,
) -> Vec<Blob> {
    let lift = lifter.for_circle(circle);
    let model = learn(planes, circle, &lift, opts);
    stickers_lifted(planes, circle, &lift, model.as_ref(), opts)
}

/// The surface model of one sphere for `opts`' markers, learned from this
/// frame (`None` for the fixed-colour rules, or a disk too small to learn
/// from).
pub fn learn(
    planes: &Image,
    circle: &Circle,
    lift: &SphereLift,
    opts: &StickerOptions,
) -> Option<SurfaceModel> {
    if opts.rule != ColorRule::Surface {
        return None;
    }
    let mut model = markers::learn(planes, circle, lift, &opts.markers, opts.min_area_px)?;
    // A mark is a compact blob: a class none of whose pixels form a blob
    // in the learning frame, whole or of 4 × the minimum area (a sticker
    // turning out of view at the limb), is scattered noise (the noisy hue
    // of near-black pixels, say), not a kind of mark.
    if !model.classes.is_empty() {
        let blobs = stickers_lifted(planes, circle, lift, Some(&model), opts);
        let keep: Vec<bool> = (0..model.classes.len())
            .map(|k| {
                blobs.iter().any(|b| {
                    b.class as usize == k && (!b.at_limb || b.area_px >= 4 * opts.min_area_px)
                })
            })
            .collect();
        model.retain_classes(&keep);
    }
    Some(model)
}

/// [`stickers`] with the lift prepared for this sphere (a pinhole lift from
/// a cone fitted to the limb, say) and its surface model learned before.
pub fn stickers_lifted(
    planes: &Image,
    circle: &Circle,
    lift: &SphereLift,
    model: Option<&SurfaceModel>,
    opts: &StickerOptions,
) -> Vec<Blob> {
    let (u0, v0, w, h, classes) = mask(planes, circle, lift, model, opts);
    let nclass = classes
        .iter()
        .copied()
        .filter(|&c| c < markers::WHITISH)
        .max()
        .unwrap_or(0);
    let blind: Vec<bool> = classes.iter().map(|&x| x == markers::BLIND).collect();
    let mut blobs = Vec::new();
    for c in 1..=nclass {
        let m: Vec<bool> = classes.iter().map(|&x| x == c).collect();
        let level = model
            .and_then(|md| md.classes.get(c as usize - 1))
            .and_then(|k| match k.kind {
                markers::ClassKind::Dark { threshold } => Some((true, threshold)),
                markers::ClassKind::Bright { threshold } => Some((false, threshold)),
                markers::ClassKind::Color { .. } => None,
            });
        let mut b = class_blobs(planes, circle, lift, (u0, v0, w, h), (&m, &blind), opts);
        if let Some((dark, threshold)) = level {
            b.retain(|x| x.local_contrast_passes(dark, threshold));
        }
        for x in b.iter_mut() {
            x.class = c - 1;
        }
        blobs.extend(b);
    }
    blobs
}

/// The blobs of one class's mask; a blob touching a `blind` pixel (too
/// dark to judge: the marker may go on there unseen) counts as cut.
fn class_blobs(
    planes: &Image,
    circle: &Circle,
    lift: &SphereLift,
    (u0, v0, w, h): (usize, usize, usize, usize),
    (m, blind): (&[bool], &[bool]),
    opts: &StickerOptions,
) -> Vec<Blob> {
    let (runs, n) = label_runs(m, w, h);
    let (img_w, img_h) = planes.dims();
    struct Acc {
        n: usize,
        su: f64,
        sv: f64,
        dir: DVec3,
        area: f64,
        limb: bool,
        lum_in: f64,
        lum_ring: f64,
        n_ring: usize,
    }
    let mut acc: Vec<Acc> = (0..n)
        .map(|_| Acc {
            n: 0,
            su: 0.0,
            sv: 0.0,
            dir: DVec3::ZERO,
            area: 0.0,
            limb: false,
            lum_in: 0.0,
            lum_ring: 0.0,
            n_ring: 0,
        })
        .collect();
    let limb_r = circle.radius - opts.limb_margin_px;
    for run in &runs {
        let a = &mut acc[run.label as usize - 1];
        let v = (v0 + run.v) as f64;
        for i in run.u0..run.u1 {
            let u = (u0 + i) as f64;
            a.n += 1;
            a.su += u;
            a.sv += v;
            let d = lift.direction(DVec2::new(u, v));
            // Each pixel covers surface area ∝ 1/z' (foreshortening); cap it at the limb.
            let weight = 1.0 / d.z.max(0.1);
            a.dir += d * weight;
            a.area += weight;
            a.lum_in += planes.luma(u0 + i, v0 + run.v) as f64;
        }
        // The surface just beside the run (2-3 px past each end, outside
        // the blend ring of the mark's edge), where it is not the mask.
        let row = run.v * w;
        for i in [
            run.u0.wrapping_sub(3),
            run.u0.wrapping_sub(2),
            run.u1 + 1,
            run.u1 + 2,
        ] {
            if i < w && !m[row + i] && !blind[row + i] {
                a.lum_ring += planes.luma(u0 + i, v0 + run.v) as f64;
                a.n_ring += 1;
            }
        }
        // A run's farthest pixels from the centre are its ends.
        let far = |i: usize| (DVec2::new((u0 + i) as f64, v) - circle.center).length();
        let (fu, fv) = (u0 + run.u0, v0 + run.v);
        let frame_edge = fu == 0 || u0 + run.u1 >= img_w || fv == 0 || fv + 1 >= img_h;
        // Blind pixels within 2 px of the run (a highlight's core sits past
        // the blend ring at the sticker's edge).
        let (c0, c1) = (run.u0.saturating_sub(2), (run.u1 + 2).min(w));
        let unseen = (run.v.saturating_sub(2)..(run.v + 3).min(h))
            .any(|j| blind[j * w + c0..j * w + c1].iter().any(|&b| b));
        if frame_edge || unseen || far(run.u0).max(far(run.u1 - 1)) > limb_r {
            a.limb = true;
        }
    }
    let r2 = circle.radius * circle.radius;
    let view = lift.direction(circle.center);
    let cos_max_view = opts.max_view_angle_deg.to_radians().cos();
    let mut blobs: Vec<Blob> = acc
        .into_iter()
        .filter(|a| a.n >= opts.min_area_px)
        .map(|a| {
            let mean = DVec2::new(a.su / a.n as f64, a.sv / a.n as f64);
            let surface_dir = a.dir.normalize_or_zero();
            let mean_dir = lift.direction(mean);
            let too_far = surface_dir.dot(view) < cos_max_view;
            Blob {
                area_px: a.n,
                mean_px: mean,
                surface_dir,
                mean_dir,
                at_limb: a.limb || too_far,
                surface_area: a.area / r2,
                merged: false,
                class: 0,
                local_ratio: (a.n_ring > 0 && a.lum_ring > 0.0)
                    .then(|| (a.lum_in / a.n as f64) / (a.lum_ring / a.n_ring as f64)),
            }
        })
        .collect();
    // Touching stickers merge into one blob whose centre is neither's.
    let mut whole: Vec<f64> = blobs
        .iter()
        .filter(|b| !b.at_limb)
        .map(|b| b.surface_area)
        .collect();
    if whole.len() >= 3 {
        whole.sort_by(f64::total_cmp);
        let median = whole[whole.len() / 2];
        for b in blobs.iter_mut() {
            b.merged = b.surface_area > 1.7 * median;
        }
    }
    blobs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stickers_cut_by_the_frame_edge_are_flagged() {
        // A grey sphere of radius 30 centred at (10, 25), two thirds out of
        // a 60 x 50 frame, with green 6 x 6 squares: one touching the left
        // edge, one wholly in view.
        let (w, h) = (60u32, 50u32);
        let mut data = vec![0u8; (w * h * 3) as usize];
        for v in 0..h {
            for u in 0..w {
                let (du, dv) = (u as f64 - 10.0, v as f64 - 25.0);
                let i = ((v * w + u) * 3) as usize;
                let green = (10..16).contains(&v) && (u < 6 || (18..24).contains(&u));
                if du * du + dv * dv < 900.0 {
                    data[i..i + 3].copy_from_slice(if green {
                        &[30, 160, 40]
                    } else {
                        &[150, 150, 150]
                    });
                }
            }
        }
        let f = crate::frame::Frame {
            index: 0,
            time_s: 0.0,
            width: w,
            height: h,
            data: crate::frame::Samples::Eight(data),
        };
        let c = Circle {
            center: DVec2::new(10.0, 25.0),
            radius: 30.0,
            support: 1.0,
            rms: 0.0,
            edge_sigma: 0.0,
        };
        let mut blobs = stickers(
            &Image::new(&f),
            &c,
            &Lifter::Orthographic,
            &StickerOptions::default(),
        );
        blobs.sort_by(|a, b| a.mean_px.x.total_cmp(&b.mean_px.x));
        assert_eq!(blobs.len(), 2, "{blobs:?}");
        assert!(blobs[0].at_limb && !blobs[0].usable(), "{:?}", blobs[0]);
        assert!(!blobs[1].at_limb && blobs[1].usable(), "{:?}", blobs[1]);
    }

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

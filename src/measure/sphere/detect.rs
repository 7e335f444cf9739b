//! Full detection: the image pyramid, circle candidates per level from its
//! edges and accumulator, each refined down the pyramid to full resolution
//! and judged (see the module above for the steps).

use glam::DVec2;

use crate::measure::image::{Luma, Plane};

use super::edges::edges;
use super::hough::{accumulate_gradient, paper_circles};
use super::limb::{refine_from, refine_once};
use super::peaks::{EdgeGrid, peaks, radius_at};
use super::{Circle, HoughMethod, Pass, Refused, SphereError, SphereOptions};

/// Whether a circle (`center`, `radius`) is explained by the accepted sphere
/// `f`: its centre lies inside `f` (a sticker or highlight on it, or the
/// same sphere), or it is a small circle straddling `f`'s limb (a sticker
/// cut by the limb, whose fit takes in a piece of the limb). A neighbour
/// touching `f` has its centre a whole radius outside and is kept.
fn covered(f: &Circle, center: DVec2, radius: f64) -> bool {
    let d = (f.center - center).length();
    d < f.radius || (radius < 0.5 * f.radius && d < f.radius + 0.25 * radius)
}

/// Whether sphere `f` explains circle `c`: `c` is covered by it (above), or
/// `c` is no larger and its limb support is no more than the share of its
/// outline lying on or inside `f` (within 2 px of its limb), plus 0.1: an
/// outline in the background beside a sphere that only its limb and the
/// stickers there support (found by a fuzzed layout: a circle of r 20 px
/// tangent to a bead of r 72 px, 30 % of it inside, support at the 0.3
/// minimum). A touching neighbour has almost none of its outline inside
/// the other, and more than its support share outside.
fn explains(f: &Circle, c: &Circle) -> bool {
    if covered(f, c.center, c.radius) {
        return true;
    }
    if c.radius > f.radius || (f.center - c.center).length() > f.radius + c.radius + 2.0 {
        return false;
    }
    const SAMPLES: usize = 72;
    let inside = (0..SAMPLES)
        .filter(|&k| {
            let p = c.center
                + DVec2::from_angle(std::f64::consts::TAU * k as f64 / SAMPLES as f64) * c.radius;
            (p - f.center).length() < f.radius + 2.0
        })
        .count();
    c.support <= inside as f64 / SAMPLES as f64 + 0.1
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
/// use spinbench::measure::{image::Plane, sphere::{detect, SphereOptions}};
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
    let pyramid = pyramid(luma, short, rmin, rmax);
    let candidates = candidates(&pyramid, rmin, rmax, opts);
    let (found, refused, best_support) =
        refine_candidates(luma, &pyramid, candidates, (rmin, rmax), opts);
    let (found, dropped) = drop_marks_inside(found, &refused, opts);
    if found.is_empty() {
        let best = dropped.into_iter().next().or_else(|| {
            refused
                .into_iter()
                .max_by(|a, b| a.circle.support.total_cmp(&b.circle.support))
        });
        return Err(SphereError::NotFound {
            best_support,
            min_support: opts.min_support,
            best: best.map(Box::new),
        });
    }
    Ok(found)
}

/// Detection step 1: the pyramid, (scale, plane) from scale 2 up (scale 1
/// only when radii below 8 px are wanted), as far as the largest radius
/// needs.
fn pyramid<L: Luma>(luma: &L, short: usize, rmin: f64, rmax: f64) -> Vec<(f64, Plane)> {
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
    pyramid
}

/// Detection step 2: circle candidates per level, (level index, u, v, r)
/// in that level's pixels, from the level's edges and accumulator.
fn candidates(
    pyramid: &[(f64, Plane)],
    rmin: f64,
    rmax: f64,
    opts: &SphereOptions,
) -> Vec<(usize, f64, f64, f64)> {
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
    candidates
}

/// Detection step 3: candidates refined, largest first, into accepted
/// circles; with the refused ones and the best support reached.
fn refine_candidates<L: Luma>(
    luma: &L,
    pyramid: &[(f64, Plane)],
    mut candidates: Vec<(usize, f64, f64, f64)>,
    (rmin, rmax): (f64, f64),
    opts: &SphereOptions,
) -> (Vec<Circle>, Vec<Refused>, f64) {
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
        let Some(c) = coarse(&pyramid[k].1, (a, b, r), opts) else {
            continue;
        };
        let (k, c) = descend(pyramid, k, c, opts);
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
        let Some(c) = refine_from(luma, center, radius, band, opts) else {
            continue;
        };
        if c.radius < rmin * 0.9 || c.radius > rmax * 1.1 {
            continue;
        }
        best_support = best_support.max(c.support);
        if judge(c, &mut found, &mut refused, opts) && found.len() >= opts.max_spheres {
            break;
        }
    }
    (found, refused, best_support)
}

/// The coarse pass on the candidate's own level. The Hough peak can be off
/// by a good part of the band when one side of the limb is too dark to give
/// edges: the pass is repeated around its own fit (up to three passes)
/// while that still moves. The circle must come out clean (in its level's
/// pixels) and near the radius its level searched.
fn coarse(plane: &Plane, (a, b, r): (f64, f64, f64), opts: &SphereOptions) -> Option<Circle> {
    let mut first: Option<Circle> = None;
    for _ in 0..3 {
        let (at, rr) = first.map_or((DVec2::new(a, b), r), |c| (c.center, c.radius));
        let band = (0.35 * rr).max(2.0);
        let Some(next) = refine_once(plane, at, rr, band, Pass::Coarse, opts) else {
            break;
        };
        if let Some(c) = first
            && (next.center - c.center).length() + (next.radius - c.radius).abs() < 0.25
        {
            break;
        }
        first = Some(next);
    }
    first.filter(|c| {
        c.rms <= 2.0 * opts.rms_limit(c.edge_sigma, c.blur_width()) && c.radius < 1.5 * r + 2.0
    })
}

/// Down the pyramid from level `k`, one level at a time, to the finest
/// level where the circle spans at most 32 px: each level halves the error
/// of the one above, so its band can stay narrow (a hop of several levels
/// at once lands poorly when the limb has little contrast). Returns the
/// level reached and the circle in its pixels.
fn descend(pyramid: &[(f64, Plane)], k: usize, c: Circle, opts: &SphereOptions) -> (usize, Circle) {
    let (mut kk, mut c) = (k, c);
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
            Some(next) if next.rms <= 2.0 * opts.rms_limit(next.edge_sigma, next.blur_width()) => {
                c = next;
                kk -= 1;
            }
            // Keep this level's circle; the wider band below covers it.
            _ => break,
        }
    }
    (kk, c)
}

/// Accepts a full-resolution circle into `found` (a real limb is a clean
/// circle; texture and sticker edges that happen to fit one scatter by a
/// pixel or more), or notes it in `refused` unless an accepted sphere
/// explains it. Returns whether it was accepted.
fn judge(
    c: Circle,
    found: &mut Vec<Circle>,
    refused: &mut Vec<Refused>,
    opts: &SphereOptions,
) -> bool {
    let limit = opts.rms_limit(c.edge_sigma, c.blur_width());
    if found.iter().any(|f| explains(f, &c)) {
        return false;
    }
    if c.support >= opts.min_support && c.rms <= limit {
        // A larger sphere explains smaller circles accepted before it.
        found.retain(|f| !explains(&c, f));
        found.push(c);
        return true;
    }
    if refused
        .iter()
        .all(|x| (x.circle.center - c.center).length() > 1.0)
    {
        refused.push(Refused {
            circle: c,
            rms_limit: limit,
            min_support: opts.min_support,
            inside: None,
        });
    }
    false
}

/// Detection step 4: accepted circles that are marks on a larger sphere
/// dropped (returned beside the kept ones, as refusals that say so).
fn drop_marks_inside(
    mut found: Vec<Circle>,
    refused: &[Refused],
    opts: &SphereOptions,
) -> (Vec<Circle>, Vec<Refused>) {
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
                rms_limit: opts.rms_limit(f.edge_sigma, f.blur_width()),
                min_support: opts.min_support,
                inside: Some((m.center, m.radius)),
            });
        }
        outer.is_none()
    });
    (found, dropped)
}

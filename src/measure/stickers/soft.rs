//! A blob's centre on the sphere with its edge pixels counted by how much
//! of them the mark covers (our addition: the paper averages the pixels
//! its index condition keeps, each whole or not at all).
//!
//! A pixel the mark's edge crosses holds a blend of the mark's colour and
//! the surface's, in proportion to the area each covers. Counted whole or
//! not at all, the edge pixels move the centre in steps as the mark turns:
//! on beads of r 20 px with marks 6 px across, that quantisation, not the
//! sensor's noise, limited the axis (the small-bead map's best rig read as
//! well without noise). Here each pixel on either side of the mask's edge
//! is weighted by its share of the mark's colour: its RGB projected onto
//! the line from the surface's colour just outside the blob to the mark's
//! colour just inside it (each a plane fitted across the blob: see
//! [`Colour`]), clamped to 0..1; the pixels inside weigh 1.

use std::cell::RefCell;

use glam::{DVec2, DVec3};

use crate::measure::image::Image;
use crate::measure::lift::SphereLift;
use crate::measure::sphere::Circle;

use super::labels::Run;

/// The pixels about one blob's edge, mask coordinates: its pixels with a
/// neighbour outside (`edge`), those inside next to them (`inner`), the
/// surface's pixels next to the blob (`ring`) and next to those (`outer`).
struct Parts {
    inner: Vec<usize>,
    edge: Vec<usize>,
    ring: Vec<usize>,
    outer: Vec<usize>,
}

/// Each blob's correction to its summed surface directions (area-weighted
/// as the binary sums of `class_blobs` are: those count every mask pixel
/// whole): the ring's pixels added, and the edge's taken away, by the
/// share of them the mark does and does not cover. `None` for a blob
/// whose mark and surface colours cannot be told apart (no surface around
/// it, or colours within 4 DN), and for one of fewer than `min_px`
/// pixels, which `class_blobs` drops. The work is the edge's, not the
/// area's.
pub(super) fn soft_corrections(
    image: &Image,
    (circle, lift): (&Circle, &SphereLift),
    (u0, v0, w, h): (usize, usize, usize, usize),
    (runs, n, min_px): (&[Run], u32, usize),
    (m, blind): (&[bool], &[bool]),
) -> Vec<Option<DVec3>> {
    let mut pixels: Vec<Vec<usize>> = vec![Vec::new(); n as usize];
    for run in runs {
        let row = run.v * w;
        pixels[run.label as usize - 1].extend(row + run.u0..row + run.u1);
    }
    CLAIMS.with_borrow_mut(|(claims, next)| {
        // Fresh stamps for this call's blobs (a full wipe only when the
        // stamps would wrap).
        if u32::MAX - *next <= n {
            claims.fill(0);
            *next = 0;
        }
        if claims.len() < w * h {
            claims.resize(w * h, 0);
        }
        let mut grid = Grid {
            circle,
            origin: (u0, v0),
            dims: (w, h),
            m,
            blind,
            claimed: &mut claims[..w * h],
            stamp: *next,
        };
        *next += n;
        (pixels.iter().enumerate())
            .map(|(k, px)| {
                (px.len() >= min_px)
                    .then(|| grid.parts(k as u32 + 1, px))
                    .and_then(|parts| correction(image, lift, (u0, v0, w), &parts))
            })
            .collect()
    })
}

thread_local! {
    /// Each thread's claim map (see [`Grid::claimed`]) and the next free
    /// stamp: kept from call to call, so that a frame's classes do not
    /// each allocate and clear a map of the sphere's square (they did: 5 %
    /// of a tracked frame's instructions, by cachegrind). A map entry
    /// equals a blob's stamp only where that blob claimed it: earlier
    /// calls left smaller stamps, whatever the square's size was then.
    static CLAIMS: RefCell<(Vec<u32>, u32)> = const { RefCell::new((Vec::new(), 0)) };
}

/// The mask's square about a sphere (mask coordinates). A blob's pixels'
/// neighbours in the mask are its own (the blobs are the mask's connected
/// parts), so the mask tells a blob from what is around it.
struct Grid<'a> {
    circle: &'a Circle,
    origin: (usize, usize),
    dims: (usize, usize),
    m: &'a [bool],
    blind: &'a [bool],
    /// Which blob last claimed a pixel for its ring (pixels outside the
    /// mask) or as its edge (inside it), as the blob's label plus `stamp`:
    /// blobs in turn, so no clearing.
    claimed: &'a mut [u32],
    stamp: u32,
}

impl Grid<'_> {
    fn neighbours(&self, p: usize) -> [Option<usize>; 4] {
        let (w, h) = self.dims;
        let (u, v) = (p % w, p / w);
        [
            (u > 0).then(|| p - 1),
            (u + 1 < w).then(|| p + 1),
            (v > 0).then(|| p - w),
            (v + 1 < h).then(|| p + w),
        ]
    }

    /// Whether pixel `p` is surface the blob stamped `mine` (see
    /// [`Grid::claimed`]) has not claimed yet: not a mark, not blind, and
    /// on the sphere clear of the limb's blend.
    fn free_surface(&self, p: usize, mine: u32) -> bool {
        let w = self.dims.0;
        let q = DVec2::new(
            (self.origin.0 + p % w) as f64,
            (self.origin.1 + p / w) as f64,
        );
        !self.m[p]
            && !self.blind[p]
            && self.claimed[p] != mine
            && (q - self.circle.center).length() < self.circle.radius - 1.0
    }

    /// The [`Parts`] of blob `l`, whose pixels are `px`.
    fn parts(&mut self, l: u32, px: &[usize]) -> Parts {
        let mine = l + self.stamp;
        let mut parts = Parts {
            inner: Vec::new(),
            edge: Vec::new(),
            ring: Vec::new(),
            outer: Vec::new(),
        };
        let mut inside = Vec::new();
        for &p in px {
            let mut whole = true;
            for q in self.neighbours(p) {
                match q {
                    Some(q) if self.m[q] => {}
                    Some(q) => {
                        whole = false;
                        if self.free_surface(q, mine) {
                            self.claimed[q] = mine;
                            parts.ring.push(q);
                        }
                    }
                    None => whole = false,
                }
            }
            if whole {
                inside.push(p);
            } else {
                self.claimed[p] = mine;
                parts.edge.push(p);
            }
        }
        parts.inner = (inside.into_iter())
            .filter(|&p| {
                (self.neighbours(p).into_iter().flatten())
                    .any(|q| self.m[q] && self.claimed[q] == mine)
            })
            .collect();
        for i in 0..parts.ring.len() {
            for q in self.neighbours(parts.ring[i]).into_iter().flatten() {
                if !self.m[q] && self.free_surface(q, mine) {
                    self.claimed[q] = mine;
                    parts.outer.push(q);
                }
            }
        }
        parts
    }
}

/// The correction of one blob's `parts` (see [`soft_corrections`]).
fn correction(
    image: &Image,
    lift: &SphereLift,
    (u0, v0, w): (usize, usize, usize),
    parts: &Parts,
) -> Option<DVec3> {
    if parts.ring.is_empty() {
        return None;
    }
    let at = |p: usize| (u0 + p % w, v0 + p / w);
    let inner = if parts.inner.is_empty() {
        &parts.edge
    } else {
        &parts.inner
    };
    let outer = if parts.outer.is_empty() {
        &parts.ring
    } else {
        &parts.outer
    };
    let (mark, surface) = (
        Colour::fit(image, at, inner)?,
        Colour::fit(image, at, outer)?,
    );
    let cover = |p: usize| {
        let (u, v) = at(p);
        let (s, k) = (surface.at(u, v), mark.at(u, v));
        let line = k - s;
        // (At least 4 DN apart in colour: two noise σ of a typical
        // sensor; the mask itself asks more of a mark.)
        if line.length_squared() < 16.0 {
            return None;
        }
        let c = DVec3::from(image.rgb(u, v).map(f64::from));
        Some(((c - s).dot(line) / line.length_squared()).clamp(0.0, 1.0))
    };
    let mut sum = DVec3::ZERO;
    let mut add = |p: usize, share: f64| {
        let (u, v) = at(p);
        let d = lift.direction(DVec2::new(u as f64, v as f64));
        // Each pixel covers surface area ∝ 1/z' (as in `class_blobs`).
        sum += d * (share / d.z.max(0.1));
    };
    for &p in &parts.edge {
        add(p, cover(p)? - 1.0);
    }
    for &p in &parts.ring {
        add(p, cover(p)?);
    }
    Some(sum)
}

/// A colour across a few pixels: a plane in each channel where 6 or more
/// pixels allow (the shading's gradient across a mark: with one mean
/// colour for the surface around it and one for the mark, the edge
/// pixels on its darker side counted as more of a dark mark, and on the
/// small-bead map's best rig at r 20 px |ω| read 0.5-1.4 points further
/// off at the 90th percentile at polar angles 45-85°), else their mean.
struct Colour {
    at: DVec2,
    level: DVec3,
    du: DVec3,
    dv: DVec3,
}

impl Colour {
    fn fit(image: &Image, at: impl Fn(usize) -> (usize, usize), ps: &[usize]) -> Option<Colour> {
        if ps.is_empty() {
            return None;
        }
        let xy = |p: usize| {
            let (u, v) = at(p);
            DVec2::new(u as f64, v as f64)
        };
        let rgb = |p: usize| {
            let (u, v) = at(p);
            DVec3::from(image.rgb(u, v).map(f64::from))
        };
        let n = ps.len() as f64;
        let c = ps.iter().map(|&p| xy(p)).sum::<DVec2>() / n;
        let level = ps.iter().map(|&p| rgb(p)).sum::<DVec3>() / n;
        let flat = Colour {
            at: c,
            level,
            du: DVec3::ZERO,
            dv: DVec3::ZERO,
        };
        if ps.len() < 6 {
            return Some(flat);
        }
        let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
        let (mut scu, mut scv) = (DVec3::ZERO, DVec3::ZERO);
        for &p in ps {
            let d = xy(p) - c;
            let e = rgb(p) - level;
            (suu, suv, svv) = (suu + d.x * d.x, suv + d.x * d.y, svv + d.y * d.y);
            (scu, scv) = (scu + e * d.x, scv + e * d.y);
        }
        let det = suu * svv - suv * suv;
        if det <= 1e-9 * (suu * svv).max(1e-12) {
            return Some(flat);
        }
        Some(Colour {
            du: (scu * svv - scv * suv) / det,
            dv: (scv * suu - scu * suv) / det,
            ..flat
        })
    }

    fn at(&self, u: usize, v: usize) -> DVec3 {
        let d = DVec2::new(u as f64, v as f64) - self.at;
        self.level + self.du * d.x + self.dv * d.y
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use crate::measure::image::Image;
    use crate::measure::lift::Lifter;
    use crate::measure::sphere::Circle;
    use crate::measure::stickers::{StickerOptions, stickers};

    /// A flat grey disk of r 60 px about (80, 80) with a green disc of r
    /// 3.2 px about `at`, each pixel the area-weighted blend of the two
    /// (16 × 16 samples), 8-bit.
    fn frame_with_mark(at: DVec2) -> crate::frame::Frame {
        let (w, h) = (160u32, 160u32);
        let mut data = vec![0u8; (w * h * 3) as usize];
        let (grey, green) = ([150.0, 150.0, 150.0], [30.0, 160.0, 40.0]);
        for v in 0..h {
            for u in 0..w {
                let p = DVec2::new(u as f64, v as f64);
                if (p - DVec2::splat(80.0)).length() >= 60.0 {
                    continue;
                }
                let mut cover = 0.0;
                for k in 0..256 {
                    let s = p + DVec2::new((k % 16) as f64 + 0.5, (k / 16) as f64 + 0.5) / 16.0
                        - DVec2::splat(0.5);
                    cover += f64::from(u8::from((s - at).length() < 3.2)) / 256.0;
                }
                let i = ((v * w + u) * 3) as usize;
                for c in 0..3 {
                    data[i + c] = (grey[c] + cover * (green[c] - grey[c])).round() as u8;
                }
            }
        }
        crate::frame::Frame {
            index: 0,
            time_s: 0.0,
            width: w,
            height: h,
            data: crate::frame::Samples::Eight(data),
        }
    }

    #[test]
    fn a_marks_centre_follows_it_between_pixels() {
        // The mark moved across a pixel in eighths: its surface centre,
        // back in pixels, keeps its place relative to the mark's true
        // centre within 0.01 px (measured 0.006 px; the 0.03 px it sits
        // out of that centre is the surface's, not the pixels': the
        // centroid of a disc's area on the sphere), where the pixel mean
        // of the mask moves by 0.17 px.
        let c = Circle::given(DVec2::splat(80.0), 60.0);
        let lift = Lifter::Orthographic.for_circle(&c);
        let (mut soft, mut binary) = (Vec::new(), Vec::new());
        for k in 0..8 {
            let at = DVec2::new(95.0 + k as f64 / 8.0, 70.0 + k as f64 / 16.0);
            let f = frame_with_mark(at);
            let opts = StickerOptions::default();
            let blobs = stickers(&Image::new(&f), &c, &Lifter::Orthographic, &opts);
            assert_eq!(blobs.len(), 1, "{blobs:?}");
            soft.push(lift.project(blobs[0].surface_dir).unwrap() - at);
            binary.push(blobs[0].mean_px - at);
        }
        let spread = |d: &[DVec2]| {
            let mean = d.iter().copied().sum::<DVec2>() / d.len() as f64;
            d.iter().map(|x| (*x - mean).length()).fold(0.0, f64::max)
        };
        let (s, b) = (spread(&soft), spread(&binary));
        assert!(s < 0.01 && b > 0.1, "soft {s:.4} px, binary {b:.4} px");
    }
}

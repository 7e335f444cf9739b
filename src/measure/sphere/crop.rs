//! The circle of a ball that fills its crop (a ball detector's output):
//! the ball may be larger than the crop and off its centre, so the limb
//! shows only where the crop leaves room for it (its corners, a side the
//! ball does not reach), and the limb rays there run off the crop's edge.
//! The crop is seen with its edges continued outward: every ray has its
//! whole profile, a side where the crop cuts the ball continues flat (no
//! step to read), and a limb point read within [`EDGE_MARGIN_PX`] of the
//! crop's edge, or beyond it, is not taken.

use glam::DVec2;

use crate::measure::image::{Luma, Plane};

use super::limb::limb_points;
use super::track::track;
use super::{Circle, LimbPoints, SphereOptions};

/// Limb points this close to the crop's edge, or outside it, are not
/// read: the bilinear sample's neighbour and the continued edge pixel
/// make a step there that is the crop's, not the ball's. Pixels.
const EDGE_MARGIN_PX: f64 = 1.5;

/// A crop with its edge pixels continued `pad` px outward on every side.
struct Continued {
    plane: Plane,
    pad: f64,
    width: f64,
    height: f64,
}

impl Continued {
    fn new<L: Luma>(crop: &L, pad: usize) -> Continued {
        let (w, h) = crop.dims();
        let (pw, ph) = (w + 2 * pad, h + 2 * pad);
        let mut data = Vec::with_capacity(pw * ph);
        let mut row = vec![0.0f32; w];
        for v in 0..ph {
            crop.luma_row(v.saturating_sub(pad).min(h - 1), 0, &mut row);
            data.extend(std::iter::repeat_n(row[0], pad));
            data.extend_from_slice(&row);
            data.extend(std::iter::repeat_n(row[w - 1], pad));
        }
        Continued {
            plane: Plane {
                width: pw,
                height: ph,
                data,
            },
            pad: pad as f64,
            width: w as f64,
            height: h as f64,
        }
    }
}

impl Luma for Continued {
    fn dims(&self) -> (usize, usize) {
        self.plane.dims()
    }

    fn luma(&self, u: usize, v: usize) -> f32 {
        self.plane.luma(u, v)
    }

    fn luma_row(&self, v: usize, u0: usize, out: &mut [f32]) {
        self.plane.luma_row(v, u0, out);
    }

    fn shows(&self, u: f64, v: f64) -> bool {
        let (x, y) = (u - self.pad, v - self.pad);
        let m = EDGE_MARGIN_PX;
        x >= m && y >= m && x <= self.width - 1.0 - m && y <= self.height - 1.0 - m
    }
}

/// `crop` continued far enough for limb searches around `near` (room for
/// the wide first pass's band, at most 8 px, around a ball up to 15 %
/// larger), and the shift from crop pixels to the view's.
fn view_around<L: Luma>(crop: &L, near: &Circle) -> Option<(Continued, DVec2)> {
    let (w, h) = crop.dims();
    if w == 0 || h == 0 || !near.radius.is_finite() {
        return None;
    }
    let pad = (0.15 * near.radius.max(0.0) + 12.0).ceil() as usize;
    Some((Continued::new(crop, pad), DVec2::splat(pad as f64)))
}

/// `c` moved by `by`.
fn moved(c: &Circle, by: DVec2) -> Circle {
    Circle {
        center: c.center + by,
        ..*c
    }
}

/// The ball's circle in `crop` (crop pixels), refined from `guess` on
/// the limb the crop shows; `None` when too little of it shows (less than
/// `opts.min_support` of the limb).
pub(crate) fn fit_in_crop<L: Luma>(
    crop: &L,
    guess: &Circle,
    opts: &SphereOptions,
) -> Option<Circle> {
    let (view, shift) = view_around(crop, guess)?;
    track(&view, &moved(guess, shift), opts).map(|c| moved(&c, -shift))
}

/// The limb points the crop shows around `circle` (crop pixels), for a
/// perspective model of the limb (see `limb_points`).
pub(crate) fn limb_points_in_crop<L: Luma>(
    crop: &L,
    circle: &Circle,
    opts: &SphereOptions,
) -> Option<LimbPoints> {
    let (view, shift) = view_around(crop, circle)?;
    let mut limb = limb_points(&view, &moved(circle, shift), opts)?;
    for p in &mut limb.pts {
        *p -= shift;
    }
    Some(limb)
}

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

use super::track::track;
use super::{Circle, SphereOptions};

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

/// The ball's circle in `crop` (crop pixels), refined from `guess` on
/// the limb the crop shows; `None` when too little of it shows (less than
/// `opts.min_support` of the limb).
pub(crate) fn fit_in_crop<L: Luma>(
    crop: &L,
    guess: &Circle,
    opts: &SphereOptions,
) -> Option<Circle> {
    let (w, h) = crop.dims();
    if w == 0 || h == 0 {
        return None;
    }
    // Room for the wide first pass's band (at most 8 px) around a ball up
    // to 15 % larger than the guess.
    let pad = (0.15 * guess.radius + 12.0).ceil() as usize;
    let view = Continued::new(crop, pad);
    let shift = DVec2::splat(pad as f64);
    let moved = Circle {
        center: guess.center + shift,
        ..*guess
    };
    track(&view, &moved, opts).map(|c| Circle {
        center: c.center - shift,
        ..c
    })
}

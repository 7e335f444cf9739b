//! Image planes for measurement: a [`Frame`] split into `f32` colour planes
//! in 8-bit units (0–255, whatever the file's bit depth), plus luminance,
//! bilinear sampling and a 2× box downsample for coarse detection.

use crate::frame::Frame;

/// A single-channel `f32` image, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Samples, row-major.
    pub data: Vec<f32>,
}

impl Plane {
    /// Sample at integer pixel `(u, v)`; `u < width`, `v < height`.
    #[inline]
    pub fn at(&self, u: usize, v: usize) -> f32 {
        self.data[v * self.width + u]
    }

    /// Bilinear sample at pixel position `(u, v)` (pixel centres at integers);
    /// `None` outside `[0, w − 1] × [0, h − 1]`.
    #[inline]
    pub fn bilinear(&self, u: f64, v: f64) -> Option<f32> {
        if !(u >= 0.0 && v >= 0.0 && u <= (self.width - 1) as f64 && v <= (self.height - 1) as f64) {
            return None;
        }
        let (u0, v0) = (u.floor() as usize, v.floor() as usize);
        let (u1, v1) = ((u0 + 1).min(self.width - 1), (v0 + 1).min(self.height - 1));
        let (fu, fv) = ((u - u0 as f64) as f32, (v - v0 as f64) as f32);
        let top = self.at(u0, v0) * (1.0 - fu) + self.at(u1, v0) * fu;
        let bot = self.at(u0, v1) * (1.0 - fu) + self.at(u1, v1) * fu;
        Some(top * (1.0 - fv) + bot * fv)
    }

    /// 2 × 2 box downsample (odd trailing row/column dropped). Pixel `(i, j)`
    /// of the result is centred on `(2i + 0.5, 2j + 0.5)` of the source.
    pub fn half(&self) -> Plane {
        let (w, h) = (self.width / 2, self.height / 2);
        let mut data = Vec::with_capacity(w * h);
        for j in 0..h {
            let r0 = &self.data[2 * j * self.width..];
            let r1 = &self.data[(2 * j + 1) * self.width..];
            for i in 0..w {
                data.push(0.25 * (r0[2 * i] + r0[2 * i + 1] + r1[2 * i] + r1[2 * i + 1]));
            }
        }
        Plane {
            width: w,
            height: h,
            data,
        }
    }
}

/// A frame as colour planes and luminance, 8-bit units.
#[derive(Debug, Clone, PartialEq)]
pub struct Planes {
    /// Red.
    pub r: Plane,
    /// Green.
    pub g: Plane,
    /// Blue.
    pub b: Plane,
    /// Luminance `(R + G + B) / 3`.
    pub luma: Plane,
}

impl Planes {
    /// Splits a frame into planes scaled to 8-bit units.
    pub fn from_frame(frame: &Frame) -> Planes {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let k = 255.0 / frame.max_value() as f32;
        let mut r = Vec::with_capacity(w * h);
        let mut g = Vec::with_capacity(w * h);
        let mut b = Vec::with_capacity(w * h);
        let mut l = Vec::with_capacity(w * h);
        for px in frame.data.chunks_exact(3) {
            let (x, y, z) = (px[0] as f32 * k, px[1] as f32 * k, px[2] as f32 * k);
            r.push(x);
            g.push(y);
            b.push(z);
            l.push((x + y + z) * (1.0 / 3.0));
        }
        let plane = |data| Plane {
            width: w,
            height: h,
            data,
        };
        Planes {
            r: plane(r),
            g: plane(g),
            b: plane(b),
            luma: plane(l),
        }
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.luma.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.luma.height
    }

    /// RGB at pixel `(u, v)`.
    #[inline]
    pub fn rgb(&self, u: usize, v: usize) -> [f32; 3] {
        let i = v * self.luma.width + u;
        [self.r.data[i], self.g.data[i], self.b.data[i]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_and_rejects_outside() {
        let p = Plane {
            width: 2,
            height: 2,
            data: vec![0.0, 10.0, 20.0, 30.0],
        };
        assert_eq!(p.bilinear(0.5, 0.5), Some(15.0));
        assert_eq!(p.bilinear(1.0, 0.0), Some(10.0));
        assert_eq!(p.bilinear(1.01, 0.0), None);
    }

    #[test]
    fn sixteen_bit_frames_scale_to_8_bit_units() {
        let f = Frame {
            index: 0,
            time_s: 0.0,
            width: 1,
            height: 1,
            bit_depth: 16,
            data: vec![65535, 0, 32768],
        };
        let p = Planes::from_frame(&f);
        assert_eq!(p.r.data[0], 255.0);
        assert!((p.b.data[0] - 127.5).abs() < 0.01);
    }
}

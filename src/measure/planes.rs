//! Image access for measurement: a [`Frame`] seen in 8-bit units (0–255,
//! whatever the file's bit depth) through [`Image`], converted on access,
//! and [`Plane`]s of luminance for the coarse levels of detection. Both give
//! bilinear sampling and 2× box downsampling through [`Luma`].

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

/// Read access to a luminance image (8-bit units), pixel centres at integers.
pub trait Luma {
    /// Width and height, pixels.
    fn dims(&self) -> (usize, usize);

    /// Luminance at integer pixel `(u, v)`; `u < width`, `v < height`.
    fn luma(&self, u: usize, v: usize) -> f32;

    /// Bilinear sample at `(u, v)`; `None` outside `[0, w − 1] × [0, h − 1]`.
    #[inline]
    fn bilinear(&self, u: f64, v: f64) -> Option<f32> {
        let (w, h) = self.dims();
        if !(u >= 0.0 && v >= 0.0 && u <= (w - 1) as f64 && v <= (h - 1) as f64) {
            return None;
        }
        let (u0, v0) = (u as usize, v as usize);
        let (u1, v1) = ((u0 + 1).min(w - 1), (v0 + 1).min(h - 1));
        let (fu, fv) = ((u - u0 as f64) as f32, (v - v0 as f64) as f32);
        let top = self.luma(u0, v0) * (1.0 - fu) + self.luma(u1, v0) * fu;
        let bot = self.luma(u0, v1) * (1.0 - fu) + self.luma(u1, v1) * fu;
        Some(top * (1.0 - fv) + bot * fv)
    }

    /// 2 × 2 box downsample (odd trailing row/column dropped). Pixel `(i, j)`
    /// of the result is centred on `(2i + 0.5, 2j + 0.5)` of the source.
    fn half(&self) -> Plane {
        let (w, h) = self.dims();
        let (w2, h2) = (w / 2, h / 2);
        let mut data = Vec::with_capacity(w2 * h2);
        for j in 0..h2 {
            for i in 0..w2 {
                let (u, v) = (2 * i, 2 * j);
                data.push(
                    0.25 * (self.luma(u, v)
                        + self.luma(u + 1, v)
                        + self.luma(u, v + 1)
                        + self.luma(u + 1, v + 1)),
                );
            }
        }
        Plane {
            width: w2,
            height: h2,
            data,
        }
    }
}

impl Luma for Plane {
    #[inline]
    fn dims(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    #[inline]
    fn luma(&self, u: usize, v: usize) -> f32 {
        self.data[v * self.width + u]
    }
}

/// A frame seen in 8-bit units, converted on access, so that tracking and
/// segmentation touch only the pixels around each sphere.
#[derive(Debug, Clone, Copy)]
pub struct Image<'a> {
    frame: &'a Frame,
    k: f32,
}

impl<'a> Image<'a> {
    /// A view of `frame`.
    pub fn new(frame: &'a Frame) -> Image<'a> {
        Image {
            frame,
            k: 255.0 / frame.max_value() as f32,
        }
    }

    /// RGB at pixel `(u, v)`, 8-bit units.
    #[inline]
    pub fn rgb(&self, u: usize, v: usize) -> [f32; 3] {
        let i = (v * self.frame.width as usize + u) * 3;
        let d = &self.frame.data[i..i + 3];
        [
            d[0] as f32 * self.k,
            d[1] as f32 * self.k,
            d[2] as f32 * self.k,
        ]
    }
}

impl Luma for Image<'_> {
    #[inline]
    fn dims(&self) -> (usize, usize) {
        (self.frame.width as usize, self.frame.height as usize)
    }

    #[inline]
    fn luma(&self, u: usize, v: usize) -> f32 {
        let i = (v * self.frame.width as usize + u) * 3;
        let d = &self.frame.data[i..i + 3];
        (d[0] as u32 + d[1] as u32 + d[2] as u32) as f32 * (self.k / 3.0)
    }

    fn half(&self) -> Plane {
        // Fused conversion and downsample straight from the samples.
        let (w, h) = self.dims();
        let (w2, h2) = (w / 2, h / 2);
        let k = self.k / 12.0;
        let d = &self.frame.data;
        let mut data = Vec::with_capacity(w2 * h2);
        for j in 0..h2 {
            let r0 = &d[2 * j * w * 3..(2 * j + 1) * w * 3];
            let r1 = &d[(2 * j + 1) * w * 3..(2 * j + 2) * w * 3];
            for i in 0..w2 {
                let o = 6 * i;
                let s: u32 = r0[o..o + 6]
                    .iter()
                    .chain(&r1[o..o + 6])
                    .map(|&x| x as u32)
                    .sum();
                data.push(s as f32 * k);
            }
        }
        Plane {
            width: w2,
            height: h2,
            data,
        }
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
            width: 2,
            height: 2,
            bit_depth: 16,
            data: vec![65535, 0, 32768, 0, 0, 0, 0, 0, 0, 65535, 65535, 65535],
        };
        let img = Image::new(&f);
        assert_eq!(img.rgb(0, 0)[0], 255.0);
        assert!((img.rgb(0, 0)[2] - 127.5).abs() < 0.01);
        assert!((img.luma(1, 1) - 255.0).abs() < 1e-3);
        let half = img.half();
        let expect = (255.0 + 127.5 + 3.0 * 255.0) / 12.0;
        assert!((half.data[0] - expect).abs() < 0.01, "{}", half.data[0]);
    }
}

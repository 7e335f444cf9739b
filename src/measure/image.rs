//! Image access for measurement: a [`Frame`] seen in 8-bit units (0–255,
//! whatever the file's bit depth) through [`Image`], converted on access,
//! and [`Plane`]s of luminance for the coarse levels of detection. Both give
//! bilinear sampling and 2× box downsampling through [`Luma`].

use crate::frame::{Frame, Samples};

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

    /// Luminance of pixels `u0..u0 + out.len()` of row `v` into `out`
    /// (a run at once, which the implementations vectorise).
    fn luma_row(&self, v: usize, u0: usize, out: &mut [f32]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.luma(u0 + i, v);
        }
    }

    /// Whether the image shows the point `(u, v)`: always, but for a view
    /// that pads an image (a crop seen with its edges continued), where a
    /// limb read outside the real pixels is not the limb.
    fn shows(&self, _u: f64, _v: f64) -> bool {
        true
    }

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

    fn luma_row(&self, v: usize, u0: usize, out: &mut [f32]) {
        let i = v * self.width + u0;
        out.copy_from_slice(&self.data[i..i + out.len()]);
    }

    fn half(&self) -> Plane {
        // Row pairs summed first (vectorised), then neighbouring pairs.
        let (w, w2, h2) = (self.width, self.width / 2, self.height / 2);
        let mut data = vec![0.0f32; w2 * h2];
        let mut pair = vec![0.0f32; 2 * w2];
        for (j, out) in data.chunks_exact_mut(w2.max(1)).enumerate().take(h2) {
            let r0 = &self.data[2 * j * w..][..2 * w2];
            let r1 = &self.data[(2 * j + 1) * w..][..2 * w2];
            for ((p, &a), &b) in pair.iter_mut().zip(r0).zip(r1) {
                *p = a + b;
            }
            for (o, s) in out.iter_mut().zip(pair.chunks_exact(2)) {
                *o = 0.25 * (s[0] + s[1]);
            }
        }
        Plane {
            width: w2,
            height: h2,
            data,
        }
    }
}

/// The luminance of an annulus, copied once into a plane so that the many
/// bilinear samples of a limb search read one `f32` each instead of
/// converting RGB samples four times over. Pixels of the bounding box
/// outside the annulus are left at 0 and must not be sampled; coordinates
/// are those of the source image.
#[derive(Debug, Clone)]
pub(crate) struct RingPatch {
    u0: usize,
    v0: usize,
    plane: Plane,
}

impl RingPatch {
    /// The pixels of `src` between radii `inner` and `outer` (plus one
    /// pixel either side, for bilinear neighbours) around `center`,
    /// clipped to the image.
    pub fn new<L: Luma>(src: &L, center: (f64, f64), inner: f64, outer: f64) -> RingPatch {
        let (w, h) = src.dims();
        let (cx, cy) = center;
        let (ri, ro) = ((inner - 1.5).max(0.0), outer + 1.5);
        let clip = |x: f64, n: usize| x.clamp(0.0, n as f64) as usize;
        let (u0, u1) = (clip((cx - ro).floor(), w), clip((cx + ro).ceil() + 1.0, w));
        let (v0, v1) = (clip((cy - ro).floor(), h), clip((cy + ro).ceil() + 1.0, h));
        let (pw, ph) = (u1.saturating_sub(u0), v1.saturating_sub(v0));
        let mut data = vec![0.0f32; pw * ph];
        for v in v0..v1 {
            let dy = v as f64 - cy;
            let xo = (ro * ro - dy * dy).max(0.0).sqrt();
            let row = &mut data[(v - v0) * pw..(v - v0 + 1) * pw];
            let mut fill = |a: f64, b: f64| {
                let (a, b) = (clip(a.floor(), w).max(u0), clip(b.ceil() + 1.0, w).min(u1));
                if a < b {
                    src.luma_row(v, a, &mut row[a - u0..b - u0]);
                }
            };
            if dy.abs() < ri {
                let xi = (ri * ri - dy * dy).sqrt();
                fill(cx - xo, cx - xi);
                fill(cx + xi, cx + xo);
            } else {
                fill(cx - xo, cx + xo);
            }
        }
        RingPatch {
            u0,
            v0,
            plane: Plane {
                width: pw,
                height: ph,
                data,
            },
        }
    }

    /// Bilinear samples along a ray: `out[i]` at image position
    /// `start + i · step · dir`. `false` (and `out` unspecified) if the ray
    /// leaves the image.
    pub fn profile(&self, start: (f64, f64), dir: (f64, f64), step: f64, out: &mut [f32]) -> bool {
        let n = out.len();
        if n == 0 {
            return true;
        }
        let (x0, y0) = (start.0 - self.u0 as f64, start.1 - self.v0 as f64);
        let len = (n - 1) as f64 * step;
        let (x1, y1) = (x0 + dir.0 * len, y0 + dir.1 * len);
        let (wl, hl) = (
            self.plane.width as f64 - 1.0,
            self.plane.height as f64 - 1.0,
        );
        // Strictly inside, so that every sample has its right and lower
        // neighbours (a ray touching the last row or column is dropped).
        let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < wl && y < hl;
        // The patch is convex: both ends inside means every sample is.
        if !(inside(x0, y0) && inside(x1, y1)) {
            return false;
        }
        let w = self.plane.width;
        let d = &self.plane.data;
        // Positions in 32.32 fixed point: one integer add per sample, and
        // the cell and fractions by shift and mask (several times faster
        // than converting floats per sample). Both ends are inside, so
        // every sample is at a non-negative position with its neighbours.
        const ONE: f64 = 4_294_967_296.0;
        let fixed = |x: f64| (x * ONE) as i64;
        let (mut xf, mut yf) = (fixed(x0), fixed(y0));
        let (dx, dy) = (fixed(dir.0 * step), fixed(dir.1 * step));
        let frac = |f: i64| (f as u32) as f32 * (1.0 / ONE as f32);
        for o in out.iter_mut() {
            let (u, v) = ((xf >> 32) as usize, (yf >> 32) as usize);
            let (fu, fv) = (frac(xf), frac(yf));
            let k = v * w + u;
            let q = &d[k..k + w + 2];
            let t = q[0] + (q[1] - q[0]) * fu;
            let b = q[w] + (q[w + 1] - q[w]) * fu;
            *o = t + (b - t) * fv;
            xf += dx;
            yf += dy;
        }
        true
    }

    /// Luminance at image pixel `(u, v)`, which must lie in the annulus.
    #[inline]
    pub(crate) fn luma(&self, u: usize, v: usize) -> Option<f32> {
        let (x, y) = (u.checked_sub(self.u0)?, v.checked_sub(self.v0)?);
        (x < self.plane.width && y < self.plane.height).then(|| self.plane.luma(x, y))
    }
}

/// A frame seen in 8-bit units, converted on access, so that tracking and
/// segmentation touch only the pixels around each sphere.
#[derive(Debug, Clone, Copy)]
pub struct Image<'a> {
    raw: Raw<'a>,
    width: usize,
    height: usize,
    k: f32,
}

/// Raw interleaved RGB samples at their bit depth.
#[derive(Debug, Clone, Copy)]
pub enum Raw<'a> {
    /// 8-bit samples.
    Eight(&'a [u8]),
    /// 16-bit samples.
    Sixteen(&'a [u16]),
}

impl<'a> Image<'a> {
    /// A view of `frame`.
    pub fn new(frame: &'a Frame) -> Image<'a> {
        Image {
            raw: match &frame.data {
                Samples::Eight(d) => Raw::Eight(d),
                Samples::Sixteen(d) => Raw::Sixteen(d),
            },
            width: frame.width as usize,
            height: frame.height as usize,
            k: 255.0 / frame.max_value() as f32,
        }
    }

    /// A view of `frame` whose sample value `white` (its camera's largest)
    /// maps to 255: a 12-bit camera's data in a 16-bit file is seen at full
    /// range with `white = 4095`. Brighter samples map above 255.
    pub(crate) fn with_white(frame: &'a Frame, white: u16) -> Image<'a> {
        Image {
            k: 255.0 / white.max(1) as f32,
            ..Image::new(frame)
        }
    }

    /// The raw samples of row `v`, pixels `u0..u1`, RGB interleaved; multiply
    /// by [`Image::scale`] for 8-bit units.
    #[inline]
    pub(crate) fn row_rgb(&self, v: usize, u0: usize, u1: usize) -> Raw<'a> {
        let (a, b) = ((v * self.width + u0) * 3, (v * self.width + u1) * 3);
        match self.raw {
            Raw::Eight(d) => Raw::Eight(&d[a..b]),
            Raw::Sixteen(d) => Raw::Sixteen(&d[a..b]),
        }
    }

    /// The factor from raw samples to 8-bit units (255 / the largest value).
    #[inline]
    pub fn scale(&self) -> f32 {
        self.k
    }

    /// RGB at pixel `(u, v)`, 8-bit units.
    #[inline]
    pub fn rgb(&self, u: usize, v: usize) -> [f32; 3] {
        let i = (v * self.width + u) * 3;
        let px = |d: [u16; 3]| d.map(|x| x as f32 * self.k);
        match self.raw {
            Raw::Eight(d) => px([d[i], d[i + 1], d[i + 2]].map(u16::from)),
            Raw::Sixteen(d) => px([d[i], d[i + 1], d[i + 2]]),
        }
    }
}

/// Luminance of interleaved RGB samples into `out` (`k` converts the sum
/// of a pixel's three samples to 8-bit units of luminance).
fn luma_run<T: Copy + Into<u32>>(rgb: &[T], k: f32, out: &mut [f32]) {
    for (o, p) in out.iter_mut().zip(rgb.chunks_exact(3)) {
        *o = (p[0].into() + p[1].into() + p[2].into()) as f32 * k;
    }
}

/// The distance of each pixel's colour from the grey axis, 8-bit units:
/// the opponent channels `(R − G)/√2` and `(R + G − 2B)/√6` as one
/// magnitude. A bead as bright as the wall behind it, but coloured on a
/// grey one, stands out here where luminance shows nothing (our addition:
/// the paper finds spheres in luminance alone).
pub fn chroma(image: &Image) -> Plane {
    let (w, h) = (image.width, image.height);
    let mut data = vec![0.0f32; w * h];
    let k = image.k;
    // (c1² + c2² = ((R − G)²/2 + (R + G − 2B)²/6) k², in 8-bit units.)
    fn run<T: Copy + Into<f32>>(rgb: &[T], k: f32, out: &mut [f32]) {
        for (o, p) in out.iter_mut().zip(rgb.chunks_exact(3)) {
            let (r, g, b) = (p[0].into(), p[1].into(), p[2].into());
            let (d, s) = (r - g, r + g - 2.0 * b);
            *o = (0.5 * d * d + s * s / 6.0).sqrt() * k;
        }
    }
    for (v, out) in data.chunks_exact_mut(w.max(1)).enumerate().take(h) {
        match image.row_rgb(v, 0, w) {
            Raw::Eight(d) => run(d, k, out),
            Raw::Sixteen(d) => run(d, k, out),
        }
    }
    Plane {
        width: w,
        height: h,
        data,
    }
}

/// Whether a frame holds colour: any of about a thousand pixels spread
/// over it with channels that differ (a grey or monochrome frame's are
/// equal everywhere).
pub fn has_colour(image: &Image) -> bool {
    let n = image.width * image.height;
    let step = (n / 1024).max(1);
    (0..n).step_by(step).any(|i| {
        let [r, g, b] = image.rgb(i % image.width, i / image.width);
        r != g || g != b
    })
}

/// A sample type for the pyramid's first level, whose sums of 12 samples
/// are kept in `u16` (eight lanes per vector): 8-bit samples exactly,
/// 16-bit ones with their 4 low bits dropped first (12 bits, 0.06 of an
/// 8-bit unit, far below the noise a 2 × 2 box leaves; the limb is refined
/// on the full samples).
trait Sample: Copy {
    /// Low bits dropped before summing.
    const SHIFT: u32;
    fn pair(a: Self, b: Self) -> u16;
}

impl Sample for u8 {
    const SHIFT: u32 = 0;
    #[inline]
    fn pair(a: u8, b: u8) -> u16 {
        a as u16 + b as u16
    }
}

impl Sample for u16 {
    const SHIFT: u32 = 4;
    #[inline]
    fn pair(a: u16, b: u16) -> u16 {
        (a >> 4) + (b >> 4)
    }
}

/// 2 × 2 box downsample of interleaved RGB samples straight to luminance.
/// Vectorised steps first: row pairs summed, then each sample with its next
/// two (so position 3m holds pixel m's R + G + B); then per output pixel
/// the two sums of its pixels. `k` converts the 12 samples' sum to 8-bit
/// units.
fn half_rgb<T: Sample>(d: &[T], w: usize, h: usize, k: f32) -> Plane {
    let (w2, h2) = (w / 2, h / 2);
    let n = 6 * w2;
    let k = k * (1u32 << T::SHIFT) as f32;
    let mut data = vec![0.0f32; w2 * h2];
    let mut pair = vec![0u16; n + 2];
    let mut triple = vec![0u16; n];
    for (j, out) in data.chunks_exact_mut(w2.max(1)).enumerate().take(h2) {
        let r0 = &d[2 * j * w * 3..][..n];
        let r1 = &d[(2 * j + 1) * w * 3..][..n];
        for ((p, &a), &b) in pair.iter_mut().zip(r0).zip(r1) {
            *p = T::pair(a, b);
        }
        for (((t, &x), &y), &z) in triple.iter_mut().zip(&pair).zip(&pair[1..]).zip(&pair[2..]) {
            *t = x + y + z;
        }
        for (o, s) in out.iter_mut().zip(triple.chunks_exact(6)) {
            // (12 samples of at most 255, or 4095 after the shift, fit a u16.)
            *o = (s[0] + s[3]) as f32 * k;
        }
    }
    Plane {
        width: w2,
        height: h2,
        data,
    }
}

impl Luma for Image<'_> {
    #[inline]
    fn dims(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    #[inline]
    fn luma(&self, u: usize, v: usize) -> f32 {
        let i = (v * self.width + u) * 3;
        let sum = match self.raw {
            Raw::Eight(d) => d[i] as u32 + d[i + 1] as u32 + d[i + 2] as u32,
            Raw::Sixteen(d) => d[i] as u32 + d[i + 1] as u32 + d[i + 2] as u32,
        };
        sum as f32 * (self.k / 3.0)
    }

    fn luma_row(&self, v: usize, u0: usize, out: &mut [f32]) {
        let k = self.k / 3.0;
        match self.row_rgb(v, u0, u0 + out.len()) {
            Raw::Eight(d) => luma_run(d, k, out),
            Raw::Sixteen(d) => luma_run(d, k, out),
        }
    }

    fn half(&self) -> Plane {
        let (w, h, k) = (self.width, self.height, self.k / 12.0);
        match self.raw {
            Raw::Eight(d) => half_rgb(d, w, h, k),
            Raw::Sixteen(d) => half_rgb(d, w, h, k),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::frame::{Frame, Samples};

    use super::{Image, Luma, Plane, RingPatch};

    #[test]
    fn chroma_is_the_distance_from_grey_and_grey_frames_have_none() {
        let px = |rgb: [u8; 3]| Frame {
            index: 0,
            time_s: 0.0,
            width: 2,
            height: 1,
            data: Samples::Eight([rgb, [90, 90, 90]].concat()),
        };
        let purple = px([158, 56, 143]);
        let c = super::chroma(&Image::new(&purple));
        // (R - G)/sqrt 2 and (R + G - 2B)/sqrt 6 of (158, 56, 143).
        let want = ((102.0f32 / 2f32.sqrt()).powi(2) + (-72.0f32 / 6f32.sqrt()).powi(2)).sqrt();
        assert!(
            (c.data[0] - want).abs() < 1e-3 && c.data[1] == 0.0,
            "{:?}",
            c.data
        );
        assert!(super::has_colour(&Image::new(&purple)));
        assert!(!super::has_colour(&Image::new(&px([90, 90, 90]))));
    }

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
    fn ring_patch_profiles_match_bilinear_sampling_and_stop_at_the_edge() {
        let (w, h) = (61, 47);
        let data = (0..w * h)
            .map(|i| ((i * 37 % 101) as f32) * 0.7 + (i / w) as f32)
            .collect();
        let p = Plane {
            width: w,
            height: h,
            data,
        };
        let (c, r) = ((30.3, 22.8), 15.0);
        let patch = RingPatch::new(&p, c, r - 4.0, r + 4.0);
        let mut out = [0.0f32; 33];
        for k in 0..24 {
            let t = k as f64 / 24.0 * std::f64::consts::TAU;
            let dir = (t.cos(), t.sin());
            let start = (c.0 + dir.0 * (r - 4.0), c.1 + dir.1 * (r - 4.0));
            assert!(patch.profile(start, dir, 0.25, &mut out));
            for (i, o) in out.iter().enumerate() {
                let q = (
                    start.0 + dir.0 * 0.25 * i as f64,
                    start.1 + dir.1 * 0.25 * i as f64,
                );
                let want = p.bilinear(q.0, q.1).unwrap();
                assert!((o - want).abs() < 1e-3, "ray {k} sample {i}: {o} vs {want}");
            }
        }
        // A ring cut by the image edge: rays leaving the image are refused,
        // including one that ends exactly on the last column.
        let cut = RingPatch::new(&p, (55.0, 20.0), 6.0, 10.0);
        assert!(!cut.profile((55.0 + 6.0, 20.0), (1.0, 0.0), 0.25, &mut out));
        let edge = (w - 1) as f64 - 8.0;
        assert!(!cut.profile((edge, 20.0), (1.0, 0.0), 0.25, &mut out));
    }

    #[test]
    fn sixteen_bit_frames_scale_to_8_bit_units() {
        let f = Frame {
            index: 0,
            time_s: 0.0,
            width: 2,
            height: 2,
            data: Samples::Sixteen(vec![65535, 0, 32768, 0, 0, 0, 0, 0, 0, 65535, 65535, 65535]),
        };
        let img = Image::new(&f);
        assert_eq!(img.rgb(0, 0)[0], 255.0);
        assert!((img.rgb(0, 0)[2] - 127.5).abs() < 0.01);
        assert!((img.luma(1, 1) - 255.0).abs() < 1e-3);
        // The first pyramid level drops 16-bit samples' 4 low bits: at most
        // 15/65535 · 255 = 0.058 of an 8-bit unit low.
        let half = img.half();
        let expect = (255.0 + 127.5 + 3.0 * 255.0) / 12.0;
        let err = expect - half.data[0];
        assert!((0.0..0.06).contains(&err), "{}", half.data[0]);
    }
}

//! The per-pixel test of a learned [`SurfaceModel`]: which class a pixel
//! is, without a division per pixel.

use glam::DVec3;

use super::{BLIND, WHITISH, basis};

/// [`super::SurfaceModel`]'s per-pixel test. Chromaticities are compared after
/// multiplying through by the pixel's channel sum `s` (they are `q / s` with
/// `q` linear in RGB), so the colour test has no division.
#[derive(Debug, Clone, PartialEq)]
pub struct Classifier {
    /// The luminance floor as a channel sum.
    pub(super) floor_sum: f32,
    /// Surface chromaticity.
    pub(super) cs: glam::Vec2,
    /// Surface chromaticity variance.
    pub(super) sigma2: f32,
    /// 3 × the luminance noise variance (the chromaticity noise variance
    /// times `s²`).
    pub(super) noise2x3: f32,
    /// Colour classes: (class, chromaticity, hue, |chromaticity|²).
    pub(super) colors: Vec<(u8, glam::Vec2, glam::Vec2, f32)>,
    /// Level classes: (class, dark, ratio threshold).
    pub(super) levels: Vec<(u8, bool, f32)>,
    /// Shading coefficients.
    pub(super) shading: [f32; 9],
}

impl Classifier {
    /// [`Self::classify`] over a run of raw RGB samples (`k` converts them
    /// to 8-bit units) into `out`: 0 for surface, 1 + the class, or the
    /// [`BLIND`] and [`WHITISH`] codes. `normal(i)` gives pixel `i`'s
    /// surface normal.
    pub(crate) fn mark_row<T: Copy + Into<f32>>(
        &self,
        raw: &[T],
        k: f32,
        out: &mut [u8],
        normal: impl Fn(usize) -> DVec3,
    ) {
        if self.levels.is_empty() {
            // Colour classes only: a branch-free first pass flags the few
            // pixels that depart from the surface or are too dark (most of
            // a sphere is surface), and only those take the full test.
            let (c1, c2) = (std::f32::consts::FRAC_1_SQRT_2, 1.0 / 6.0f32.sqrt());
            let (csx, csy) = (self.cs.x, self.cs.y);
            let (sig16, n16) = (16.0 * self.sigma2, 16.0 * self.noise2x3);
            for (o, p) in out.iter_mut().zip(raw.chunks_exact(3)) {
                let (r, g, b) = (p[0].into() * k, p[1].into() * k, p[2].into() * k);
                let s = r + g + b;
                let dx = (r - g) * c1 - csx * s;
                let dy = (r + g - 2.0 * b) * c2 - csy * s;
                let flag = (dx * dx + dy * dy > sig16 * s * s + n16) | (s <= self.floor_sum);
                *o = flag as u8;
            }
            for (o, p) in out.iter_mut().zip(raw.chunks_exact(3)) {
                if *o == 0 {
                    continue;
                }
                let rgb = [p[0].into() * k, p[1].into() * k, p[2].into() * k];
                *o = match self.classify(rgb, || DVec3::Z) {
                    Some(c) if c >= WHITISH => c,
                    Some(c) => c + 1,
                    None => 0,
                };
            }
            return;
        }
        let px = raw.chunks_exact(3);
        for (i, (o, p)) in out.iter_mut().zip(px).enumerate() {
            let rgb = [p[0].into() * k, p[1].into() * k, p[2].into() * k];
            if let Some(c) = self.classify(rgb, || normal(i)) {
                *o = if c >= WHITISH { c } else { c + 1 };
            }
        }
    }

    /// The class of a pixel (`rgb` 8-bit units; `normal` gives its surface
    /// normal, called only for dark and bright classes): `Some(k)` for a
    /// pixel of class `k`, `Some(BLIND)` for one too dark for any class to
    /// be told from the surface (a sticker there is partly unseen, so its
    /// centre is not to be trusted), `Some(WHITISH)` for a candidate
    /// highlight, `None` for surface.
    #[inline(always)]
    pub fn classify(&self, rgb: [f32; 3], normal: impl FnOnce() -> DVec3) -> Option<u8> {
        let s = rgb[0] + rgb[1] + rgb[2];
        let dark = s <= self.floor_sum;
        if dark && self.levels.is_empty() {
            return Some(BLIND);
        }
        let mut best: Option<(u8, f32)> = None;
        let mut highlight = false;
        if !dark && !self.colors.is_empty() {
            let q = glam::Vec2::new(
                (rgb[0] - rgb[1]) * std::f32::consts::FRAC_1_SQRT_2,
                (rgb[0] + rgb[1] - 2.0 * rgb[2]) * (1.0 / 6.0f32.sqrt()),
            );
            let s2 = s * s;
            // 4 σ of the surface's spread and the noise at this brightness.
            let depart2 = 16.0 * (self.sigma2 * s2 + self.noise2x3);
            let ds2 = (q - self.cs * s).length_squared();
            if ds2 > depart2 {
                // White (a specular highlight, which hides the colour of
                // whatever lies under it) competes with the sticker colours
                // where it is not the surface's own colour.
                let dw2 = q.length_squared();
                let white_departs = self.cs.length_squared() * s2 > depart2;
                for &(k, cm, hue, cm2) in &self.colors {
                    let qh = q.dot(hue);
                    if qh <= 0.0 || qh * qh <= 0.5 * dw2 {
                        continue;
                    }
                    let dm2 = (q - cm * s).length_squared();
                    let whitish = white_departs && dw2 < dm2 && cm2 * s2 > depart2;
                    if dm2 < ds2 && !whitish {
                        if best.is_none_or(|(_, d)| dm2 < d) {
                            best = Some((k, dm2));
                        }
                    } else if whitish && dw2 < ds2 {
                        highlight = true;
                    }
                }
            }
        }
        if best.is_none() && !self.levels.is_empty() {
            let b = basis(normal());
            let shade: f32 = b
                .iter()
                .zip(&self.shading)
                .map(|(x, c)| *x as f32 * c)
                .sum::<f32>()
                .max(1.0);
            if 3.0 * shade <= self.floor_sum {
                return Some(BLIND);
            }
            let r = s / (3.0 * shade);
            for &(k, is_dark, t) in &self.levels {
                if (is_dark && r < t) || (!is_dark && r > t) {
                    best = Some((k, f32::INFINITY));
                    break;
                }
            }
        }
        match best {
            Some((k, _)) => Some(k),
            None if highlight => Some(WHITISH),
            None => None,
        }
    }
}

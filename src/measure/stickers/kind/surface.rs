//! Learning a sphere's surface and its sticker classes from one frame.

use glam::{DVec2, DVec3};
use nalgebra::{SMatrix, SVector};

use crate::measure::image::{Image, Luma, Raw};
use crate::measure::lift::SphereLift;
use crate::measure::sphere::Circle;
use crate::stats::middle;

use super::{ClassKind, StickerClass, StickerKind, SurfaceModel, basis, chroma_of, hue_name};

/// The middle of `x` (reorders it, see [`middle`]); 0 if empty.
fn median(x: &mut [f32]) -> f32 {
    middle(x).unwrap_or(0.0)
}

/// Robust σ of `x` about `centre`: 1.4826 × the median absolute deviation.
fn mad_sigma(x: &[f32], centre: f32) -> f32 {
    let mut d: Vec<f32> = x.iter().map(|v| (v - centre).abs()).collect();
    1.4826 * median(&mut d)
}

/// The shading's coefficients: robust least squares (Cauchy weights,
/// three rounds) of the luminance on [`basis`] of the normal, the normal
/// equations summed over their upper triangle.
fn fit_shading(samples: &[Sample]) -> Option<[f64; 9]> {
    let mut coef = [0.0f64; 9];
    let mut scale = f64::INFINITY;
    let predict =
        |coef: &[f64; 9], b: &[f64; 9]| -> f64 { b.iter().zip(coef).map(|(x, c)| x * c).sum() };
    for _ in 0..3 {
        let mut m = [[0.0f64; 9]; 9];
        let mut rhs = [0.0f64; 9];
        for s in samples {
            let b = basis(s.n);
            let y = s.y as f64;
            let w = if scale.is_finite() {
                1.0 / (1.0 + ((y - predict(&coef, &b)) / (2.385 * scale)).powi(2))
            } else {
                1.0
            };
            for i in 0..9 {
                let wb = w * b[i];
                rhs[i] += wb * y;
                for j in i..9 {
                    m[i][j] += wb * b[j];
                }
            }
        }
        let mut full = SMatrix::<f64, 9, 9>::zeros();
        for i in 0..9 {
            for j in i..9 {
                full[(i, j)] = m[i][j];
                full[(j, i)] = m[i][j];
            }
            // A little ridge keeps the quadratic terms tame on small spheres.
            full[(i, i)] += 1e-6 * samples.len() as f64;
        }
        let x = full.lu().solve(&SVector::<f64, 9>::from(rhs))?;
        coef = x.into();
        let res: Vec<f32> = samples
            .iter()
            .map(|s| (s.y as f64 - predict(&coef, &basis(s.n))) as f32)
            .collect();
        let med = median(&mut res.clone());
        scale = (mad_sigma(&res, med) as f64).max(0.5);
    }
    Some(coef)
}

/// One sampled disk pixel for learning.
struct Sample {
    rgb: [f32; 3],
    y: f32,
    n: DVec3,
}

/// Learns a sphere's surface and the sticker classes asked for from one
/// frame. Returns the model even when no class is found (its `classes` is
/// then empty, and `SurfaceModel::describe` says so), or `None` when the
/// disk holds too few pixels to learn from.
///
/// Steps: sample the disk (inside the limb, where pixels blend with the
/// background); the noise from neighbouring pixels; the shading by robust
/// least squares (Cauchy weights, five rounds) of the luminance on a
/// quadratic in the normal; the surface chromaticity as the median (marks
/// are the minority of a sphere's surface); then each class from the pixels
/// that depart from the surface by more than 4 robust σ.
pub fn learn(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
    kinds: &[StickerKind],
    min_class_px: usize,
) -> Option<SurfaceModel> {
    let (samples, mut diffs, stride) = sample_disk(image, circle, lift);
    let per_sample = stride * stride;
    // A class needs at least the pixels of the smallest blob, and 0.2 % of
    // the disk: a sticker 1/20 of the sphere's diameter across covers
    // 0.25 % of it; scattered blend pixels at edges of other colours are
    // fewer than that. In samples, and at least 3 of them.
    let disk_px = samples.len() * per_sample;
    let min_class = (min_class_px.max(disk_px / 500).div_ceil(per_sample)).max(3);
    if samples.len() < 4 * min_class.max(8) {
        return None;
    }
    // 2. Noise: neighbour differences (σ√2 each); marks' edges are few. At
    // least 0.5 DN: 8-bit quantisation alone is 0.29 DN, and a smooth
    // noise-free image gives a median difference of 0.
    let noise = (1.4826 * median(&mut diffs) / std::f32::consts::SQRT_2).max(0.5);
    let mut model = SurfaceModel {
        chroma: [0.0, 0.0],
        chroma_sigma: 0.0,
        noise,
        shading: [0.0; 9],
        ratio_sigma: 0.0,
        classes: Vec::new(),
        pixels: disk_px,
    };
    // 3. Shading (only for dark and bright marks), robustly: marks,
    // highlights and texture are outliers.
    let wants_levels = kinds.iter().any(|m| !matches!(m, StickerKind::Color(_)));
    let mut ratios: Vec<f32> = Vec::new();
    if wants_levels && let Some(coef) = fit_shading(&samples) {
        model.shading = coef;
        ratios = samples.iter().map(|s| s.y / model.shade(s.n)).collect();
        model.ratio_sigma = mad_sigma(&ratios, 1.0).max(0.005);
    }
    // 4. Surface chromaticity over pixels bright enough to have one.
    let floor = model.chroma_floor();
    if let Some((chroma, sigma)) = surface_chroma(&samples, floor) {
        model.chroma = chroma;
        model.chroma_sigma = sigma;
    }
    // 5. Classes, from every pixel not black (each candidate's own noise
    // test below says whether its chromaticity can be trusted: a dark
    // sticker in the shade is still a sticker).
    let classes = Classes {
        chromas: samples
            .iter()
            .filter(|s| s.y > 3.0)
            .map(|s| (chroma_of(s.rgb), s.y))
            .collect(),
        ratios,
        cs: glam::Vec2::from(model.chroma),
        model: &model,
        min_class,
        stride,
    };
    let mut found = Vec::new();
    for m in kinds {
        match *m {
            StickerKind::Color(rgb) => {
                let hue = chroma_of(rgb).normalize_or_zero();
                found.extend(classes.color(hue, StickerKind::Color(rgb).name()));
            }
            StickerKind::Dark => found.extend(classes.level(true)),
            StickerKind::Bright => found.extend(classes.level(false)),
            StickerKind::Auto => found.extend(classes.auto()),
        }
    }
    model.classes = found;
    Some(model)
}

/// Step 1: samples inside the limb by 1.5 px (or 3 % of the radius), at
/// most ~6 000 of them (every `stride`-th pixel of every `stride`-th row
/// over big spheres: the fits need no more), and the luminance difference
/// of every adjacent pair on those rows for the noise. Returns the samples,
/// the differences and the stride.
fn sample_disk(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
) -> (Vec<Sample>, Vec<f32>, usize) {
    let margin = (0.03 * circle.radius).max(1.5);
    let area = std::f64::consts::PI * (circle.radius - margin).max(0.0).powi(2);
    let stride = ((area / 6_000.0).sqrt().ceil() as usize).max(1);
    let mut samples: Vec<Sample> = Vec::new();
    let mut diffs: Vec<f32> = Vec::new();
    let mut last: Option<(usize, usize, f32)> = None;
    for_disk(image, circle, margin, stride, |u, v, rgb| {
        let y = (rgb[0] + rgb[1] + rgb[2]) / 3.0;
        if let Some((lu, lv, ly)) = last
            && lv == v
            && lu + 1 == u
        {
            diffs.push((y - ly).abs());
        }
        last = Some((u, v, y));
        if u % stride == 0 {
            samples.push(Sample {
                rgb,
                y,
                n: lift.direction(DVec2::new(u as f64, v as f64)),
            });
        }
    });
    (samples, diffs, stride)
}

/// Step 4: the surface's chromaticity (the median over samples brighter
/// than `floor`: marks are the minority of a sphere's surface) and its
/// robust scatter.
fn surface_chroma(samples: &[Sample], floor: f32) -> Option<([f32; 2], f32)> {
    let chromas: Vec<(glam::Vec2, f32)> = samples
        .iter()
        .filter(|s| s.y > floor)
        .map(|s| (chroma_of(s.rgb), s.y))
        .collect();
    if chromas.is_empty() {
        return None;
    }
    let mut cx: Vec<f32> = chromas.iter().map(|c| c.0.x).collect();
    let mut cy: Vec<f32> = chromas.iter().map(|c| c.0.y).collect();
    let cs = glam::Vec2::new(median(&mut cx), median(&mut cy));
    let mut d: Vec<f32> = chromas.iter().map(|c| (c.0 - cs).length()).collect();
    // (A distance's median is 0.6745 σ·√2-ish for 2D Gaussian scatter:
    // 1.18 σ; its 1.4826 scaling overstates σ by ~25 %, on the safe side.)
    Some((cs.into(), (1.4826 * median(&mut d)).max(0.004)))
}

/// Step 5: the sticker classes from the samples that depart from the
/// surface.
struct Classes<'a> {
    /// (chromaticity, luminance) of every sample not black.
    chromas: Vec<(glam::Vec2, f32)>,
    /// Luminance over the shading, per sample (empty without shading).
    ratios: Vec<f32>,
    /// The surface's chromaticity.
    cs: glam::Vec2,
    model: &'a SurfaceModel,
    /// Fewest samples of a class.
    min_class: usize,
    stride: usize,
}

impl Classes<'_> {
    /// Whether a sample's chromaticity departs from the surface's by more
    /// than 4 σ (its scatter and the sample's own noise).
    fn departing(&self, c: glam::Vec2, y: f32) -> bool {
        let nc = self.model.noise / (3f32.sqrt() * y);
        (c - self.cs).length_squared() > 16.0 * (self.model.chroma_sigma.powi(2) + nc * nc)
    }

    /// Whether a departing sample's chromaticity is clear of its noise.
    fn chromatic(&self, c: glam::Vec2, y: f32) -> bool {
        self.departing(c, y) && c.length() > 4.0 * self.model.noise / (3f32.sqrt() * y)
    }

    /// A colour class: chromatic pixels departing from the surface whose
    /// own hue lies within 45° of `hue`.
    fn color(&self, hue: glam::Vec2, label: String) -> Option<StickerClass> {
        let cand: Vec<glam::Vec2> = self
            .chromas
            .iter()
            .filter(|(c, y)| {
                self.chromatic(*c, *y)
                    && c.normalize_or_zero().dot(hue) > std::f32::consts::FRAC_1_SQRT_2
            })
            .map(|(c, _)| *c)
            .collect();
        if cand.len() < self.min_class {
            return None;
        }
        let mut cx: Vec<f32> = cand.iter().map(|c| c.x).collect();
        let mut cy: Vec<f32> = cand.iter().map(|c| c.y).collect();
        let cm = [median(&mut cx), median(&mut cy)];
        Some(StickerClass {
            kind: ClassKind::Color {
                chroma: cm,
                hue: hue.into(),
            },
            label,
            pixels: cand.len() * self.stride * self.stride,
        })
    }

    /// A dark (or bright) class: samples darker (brighter) than the shading
    /// predicts by more than 4 σ of the ratio.
    fn level(&self, dark: bool) -> Option<StickerClass> {
        let sigma = self.model.ratio_sigma;
        let lim = 4.0 * sigma;
        let mut cand: Vec<f32> = self
            .ratios
            .iter()
            .copied()
            .filter(|&r| if dark { r < 1.0 - lim } else { r > 1.0 + lim })
            .collect();
        if cand.len() < self.min_class {
            return None;
        }
        let level = median(&mut cand);
        let half = 0.5 * (1.0 + level);
        // Never closer to the surface than 3 σ.
        let threshold = if dark {
            half.min(1.0 - 3.0 * sigma)
        } else {
            half.max(1.0 + 3.0 * sigma)
        };
        Some(StickerClass {
            kind: if dark {
                ClassKind::Dark { threshold }
            } else {
                ClassKind::Bright { threshold }
            },
            label: if dark { "dark" } else { "bright" }.into(),
            pixels: cand.len() * self.stride * self.stride,
        })
    }

    /// How far the dark (or bright) samples depart from the shading in
    /// all: the sum of `|ratio − 1|`, at most 1 each (a dark mark's full
    /// contrast; where the shading predicts almost nothing, at the limb, a
    /// ratio is unbounded), over the samples past 4 σ.
    fn departure(&self, dark: bool) -> f32 {
        let lim = 4.0 * self.model.ratio_sigma;
        (self.ratios.iter())
            .map(|&r| r - 1.0)
            .filter(|&d| if dark { d < -lim } else { d > lim })
            .map(|d| d.abs().min(1.0))
            .sum()
    }

    /// `auto`: the colour classes at the hue peaks of the departing
    /// chromatic samples, or a level class when it outweighs them.
    fn auto(&self) -> Vec<StickerClass> {
        let found = self.hue_peaks();
        // The marks are colours, or a level: the stronger of dark and
        // bright (by pixels) when it outweighs the largest colour class
        // three times (the near-black pixels of black dots have a noisy hue
        // and can gather a faint colour class; a highlight is a smaller
        // bright blob than the colour marks it sits among).
        // Of dark and bright, the one that departs more from the shading
        // (each sample by how far its ratio lies past 1): marks depart by
        // tens of per cent, a shading misfit (the quadratic's across a
        // terminator) by a few, over however many pixels; counted by
        // pixels, thin dark lines lost to such a misfit and were read as
        // bright marks at the limb.
        let level = match (self.level(true), self.level(false)) {
            (Some(d), Some(b)) => Some(if self.departure(true) >= self.departure(false) {
                d
            } else {
                b
            }),
            (d, b) => d.or(b),
        };
        let colour = found.iter().map(|c| c.pixels).max().unwrap_or(0);
        match level {
            Some(l) if l.pixels > 3 * colour => vec![l],
            _ => found,
        }
    }

    /// Hues of the departing chromatic samples in 24 bins; every peak (the
    /// largest bin within ±2 bins, 30° of hue) holding enough samples is a
    /// colour class, the largest first; a peak within 45° of a class
    /// already found is the same colour (its edge blend, say).
    fn hue_peaks(&self) -> Vec<StickerClass> {
        let mut bins = [0usize; 24];
        let hue_bin = |c: glam::Vec2| {
            let t = c.y.atan2(c.x) / std::f32::consts::TAU + 0.5;
            ((t * 24.0) as usize).min(23)
        };
        for (c, y) in &self.chromas {
            if self.chromatic(*c, *y) {
                bins[hue_bin(*c)] += 1;
            }
        }
        let mut order: Vec<usize> = (0..24)
            .filter(|&b| {
                bins[b] >= self.min_class
                    && (1..=2)
                        .all(|d| bins[b] >= bins[(b + 24 - d) % 24] && bins[b] > bins[(b + d) % 24])
            })
            .collect();
        order.sort_by(|x, y| bins[*y].cmp(&bins[*x]));
        let mut found: Vec<StickerClass> = Vec::new();
        let mut hues: Vec<glam::Vec2> = Vec::new();
        for b in order {
            let t = (b as f32 + 0.5) / 24.0 * std::f32::consts::TAU - std::f32::consts::PI;
            let hue = glam::Vec2::new(t.cos(), t.sin());
            if hues
                .iter()
                .any(|h| h.dot(hue) > std::f32::consts::FRAC_1_SQRT_2)
            {
                continue;
            }
            hues.push(hue);
            let Some(mut c) = self.color(hue, String::new()) else {
                continue;
            };
            if let ClassKind::Color { chroma, .. } = c.kind {
                let cm = glam::Vec2::from(chroma);
                if self.not_a_mark(cm, &found) {
                    continue;
                }
                c.label = hue_name(cm).into();
            }
            found.push(c);
        }
        found
    }

    /// Whether a colour class of chromaticity `cm` is the surface itself
    /// or a blend: the surface's own hue, less saturated, is the surface
    /// under white light (a specular highlight); between the surface and a
    /// class found before is the blend at that class's edge (red on green
    /// blends to yellow).
    fn not_a_mark(&self, cm: glam::Vec2, found: &[StickerClass]) -> bool {
        let cs = self.cs;
        let toward_white =
            cm.length() < cs.length() && cm.normalize_or_zero().dot(cs.normalize_or_zero()) > 0.87;
        let blend = found.iter().any(|f| match f.kind {
            ClassKind::Color { chroma: ck, .. } => {
                let d = glam::Vec2::from(ck) - cs;
                let t = ((cm - cs).dot(d) / d.length_squared()).clamp(0.0, 1.0);
                let off = (cm - (cs + t * d)).length();
                off < (4.0 * self.model.chroma_sigma).max(0.15 * d.length())
            }
            _ => false,
        });
        toward_white || blend
    }
}

/// Visits every pixel of every `stride`-th row of `circle`'s disk shrunk by
/// `margin` px, in 8-bit units: `f(u, v, rgb)`.
fn for_disk(
    image: &Image,
    circle: &Circle,
    margin: f64,
    stride: usize,
    mut f: impl FnMut(usize, usize, [f32; 3]),
) {
    let (w, h) = image.dims();
    let r = (circle.radius - margin).max(0.0);
    let k = image.scale();
    let v0 = (circle.center.y - r).ceil().max(0.0) as usize;
    let v1 = ((circle.center.y + r).floor() as i64).min(h as i64 - 1);
    let stride = stride.max(1);
    let mut v = v0;
    while (v as i64) <= v1 {
        let dv = v as f64 - circle.center.y;
        let half = (r * r - dv * dv).max(0.0).sqrt();
        let ua = (circle.center.x - half).ceil().max(0.0) as usize;
        let ub = ((circle.center.x + half).floor() as i64).min(w as i64 - 1);
        if ub >= ua as i64 {
            let ub = ub as usize;
            match image.row_rgb(v, ua, ub + 1) {
                Raw::Eight(d) => {
                    for (i, p) in d.chunks_exact(3).enumerate() {
                        f(
                            ua + i,
                            v,
                            [p[0] as f32 * k, p[1] as f32 * k, p[2] as f32 * k],
                        );
                    }
                }
                Raw::Sixteen(d) => {
                    for (i, p) in d.chunks_exact(3).enumerate() {
                        f(
                            ua + i,
                            v,
                            [p[0] as f32 * k, p[1] as f32 * k, p[2] as f32 * k],
                        );
                    }
                }
            }
        }
        v += stride;
    }
}

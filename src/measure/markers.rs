//! Markers as a user describes them, and the classes learned from the data
//! that find their pixels (our replacement for Lin & Yang §2.1's fixed index
//! condition, which stays available as the baseline).
//!
//! Takes one sphere's pixels (a frame's colour planes, its circle and lift)
//! and what the user said the marks look like ([`Marker`]); gives a
//! [`SurfaceModel`]: the sphere's own surface (its chromaticity and spread,
//! its shading as a smooth function of the surface normal, the image noise)
//! and one [`MarkerClass`] per kind of mark found. A marker pixel is one
//! that departs from the sphere's local surface, by more than the surface's
//! own spread and the noise explain:
//! - in colour for coloured marks: the pixel's chromaticity (shading-free)
//!   lies nearer the learned marker colour than the surface colour or white
//!   (a specular highlight is white, not a sticker);
//! - in luminance relative to the local shading for `dark` and `bright`
//!   marks (black dots on a white or orange ball, white dots on a dark one,
//!   grey frames): the ratio of the pixel's luminance to the fitted shading
//!   passes half-way to the learned marker level (the half-contrast point,
//!   which puts a blob's edge where its outline is, whatever its contrast).
//!
//! Nothing here is a constant fitted to one renderer: every threshold is a
//! number of the data's own spreads (4 robust σ: a false marker pixel per
//! ~15 000 surface pixels under Gaussian noise), or half-way between two
//! learned levels. The model is learned once per sphere (the first frame
//! where a marker class is found) and applied to every later frame: shading
//! is fixed to the image of the sphere when the lights are fixed, however it
//! turns.

use glam::{DVec2, DVec3};
use nalgebra::{SMatrix, SVector};

use super::lift::SphereLift;
use super::planes::{Image, Luma, Raw};
use super::sphere::Circle;

/// What the marks glued on the sphere look like, as a user says it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marker {
    /// A colour, RGB 0–255 (a name such as `red`, or measured values); only
    /// its hue and saturation matter, not its brightness.
    Color([f32; 3]),
    /// Marks darker than the surface around them (black dots, pen marks).
    Dark,
    /// Marks brighter than the surface around them (white dots).
    Bright,
    /// Whatever departs from the surface: learned from the first frames.
    Auto,
}

/// The colour names [`Marker::parse`] knows, with their RGB.
pub const COLOR_NAMES: [(&str, [f32; 3]); 7] = [
    ("red", [220.0, 30.0, 30.0]),
    ("orange", [240.0, 130.0, 20.0]),
    ("yellow", [230.0, 210.0, 20.0]),
    ("green", [30.0, 170.0, 40.0]),
    ("cyan", [20.0, 190.0, 200.0]),
    ("blue", [30.0, 60.0, 210.0]),
    ("magenta", [200.0, 30.0, 200.0]),
];

impl Marker {
    /// Parses a colour name (see [`COLOR_NAMES`]), `R,G,B` (0–255), `dark`
    /// (or `black`), `bright` (or `white`) or `auto`. A grey `R,G,B` is
    /// taken as dark or bright by its level.
    ///
    /// # Errors
    /// A message listing the accepted words.
    ///
    /// # Examples
    /// ```
    /// use spinbench::measure::markers::Marker;
    /// assert_eq!(Marker::parse("dark"), Ok(Marker::Dark));
    /// assert_eq!(Marker::parse("20,20,20"), Ok(Marker::Dark));
    /// assert!(matches!(Marker::parse("Yellow"), Ok(Marker::Color(_))));
    /// assert!(Marker::parse("purple").is_err());
    /// ```
    pub fn parse(s: &str) -> Result<Marker, String> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "auto" => return Ok(Marker::Auto),
            "dark" | "black" => return Ok(Marker::Dark),
            "bright" | "white" => return Ok(Marker::Bright),
            _ => {}
        }
        if let Some((_, rgb)) = COLOR_NAMES.iter().find(|(n, _)| *n == t) {
            return Ok(Marker::Color(*rgb));
        }
        let names: Vec<&str> = COLOR_NAMES.iter().map(|(n, _)| *n).collect();
        let usage = || {
            format!(
                "marker {s:?}: expected auto, dark, bright, a colour ({}) or R,G,B in 0-255",
                names.join(", ")
            )
        };
        let v: Vec<f32> = t
            .split(',')
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| usage())?;
        if v.len() != 3 || v.iter().any(|c| !(0.0..=255.0).contains(c)) {
            return Err(usage());
        }
        Ok(Marker::from_rgb([v[0], v[1], v[2]]))
    }

    /// The marker a colour (RGB 0–255) describes: a colour, or, without
    /// chroma (within 0.05 of grey), dark or bright by its level.
    pub fn from_rgb(rgb: [f32; 3]) -> Marker {
        if chroma_of(rgb).length() < 0.05 {
            if rgb.iter().sum::<f32>() < 3.0 * 128.0 {
                Marker::Dark
            } else {
                Marker::Bright
            }
        } else {
            Marker::Color(rgb)
        }
    }

    /// A short name for messages: `dark`, `bright`, `auto`, a colour name
    /// when the RGB is one of [`COLOR_NAMES`], else `R,G,B`.
    pub fn name(&self) -> String {
        match self {
            Marker::Dark => "dark".into(),
            Marker::Bright => "bright".into(),
            Marker::Auto => "auto".into(),
            Marker::Color(rgb) => COLOR_NAMES
                .iter()
                .find(|(_, c)| c == rgb)
                .map(|(n, _)| n.to_string())
                .unwrap_or_else(|| format!("{},{},{}", rgb[0], rgb[1], rgb[2])),
        }
    }
}

/// Shading-free chromaticity: `(r, g, b) / (r + g + b)` projected onto the
/// plane orthogonal to grey, so that grey is `(0, 0)` and the direction is
/// the hue.
#[inline]
fn chroma_of(rgb: [f32; 3]) -> glam::Vec2 {
    let s = (rgb[0] + rgb[1] + rgb[2]).max(1e-6);
    glam::Vec2::new(
        (rgb[0] - rgb[1]) * std::f32::consts::FRAC_1_SQRT_2,
        (rgb[0] + rgb[1] - 2.0 * rgb[2]) * (1.0 / 6.0f32.sqrt()),
    ) / s
}

/// The hue name nearest a chromaticity, for messages.
fn hue_name(c: glam::Vec2) -> &'static str {
    COLOR_NAMES
        .iter()
        .min_by(|a, b| {
            let d = |rgb: [f32; 3]| {
                chroma_of(rgb)
                    .normalize_or_zero()
                    .dot(c.normalize_or_zero())
            };
            d(b.1).total_cmp(&d(a.1))
        })
        .map(|(n, _)| *n)
        .unwrap_or("colour")
}

/// The class [`SurfaceModel::classify`] gives a pixel too dark to judge.
pub const BLIND: u8 = u8::MAX;

/// The class [`SurfaceModel::classify`] gives a pixel nearer white than
/// the surface and every marker colour, on a coloured sphere: a specular
/// highlight, which hides the colour of what lies under it, or the blend
/// at a sticker's edge between complementary colours (yellow and blue
/// average to grey). The mask keeps only compact regions of them as blind.
pub const WHITISH: u8 = u8::MAX - 1;

/// What a learned class of marker pixels looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClassKind {
    /// A colour: the class's median chromaticity.
    Color {
        /// Chromaticity (see the module docs).
        chroma: [f32; 2],
        /// The hue asked for (unit direction in the chromaticity plane): a
        /// pixel's own hue must lie within 45° of it, as in learning.
        hue: [f32; 2],
    },
    /// Darker than the shading: pixels whose luminance over the shading is
    /// below `threshold` (half-way from 1 to the class's median ratio).
    Dark {
        /// Ratio threshold, below 1.
        threshold: f32,
    },
    /// Brighter than the shading: ratio above `threshold`.
    Bright {
        /// Ratio threshold, above 1.
        threshold: f32,
    },
}

/// One class of marker pixels learned from a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerClass {
    /// What it looks like.
    pub kind: ClassKind,
    /// A name for messages (`red`, `dark`, ...).
    pub label: String,
    /// Pixels of the learning frame in the class.
    pub pixels: usize,
}

/// A sphere's surface and the marker classes on it.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceModel {
    /// The surface's median chromaticity.
    pub chroma: [f32; 2],
    /// Robust spread of the surface's chromaticity (σ, 1.4826 × MAD).
    pub chroma_sigma: f32,
    /// Robust σ of the luminance noise on the surface (pixel to pixel,
    /// texture included), 8-bit units.
    pub noise: f32,
    /// Shading: luminance (8-bit units) as a quadratic in the surface
    /// normal `(x', y', z')`, coefficients of `[1, x, y, z, x², y², xy, xz, yz]`.
    pub shading: [f64; 9],
    /// Robust σ of the luminance over the shading (a ratio) on the surface.
    pub ratio_sigma: f32,
    /// The classes found, in the order asked for.
    pub classes: Vec<MarkerClass>,
    /// Disk pixels of the learning frame.
    pub pixels: usize,
}

/// Basis of the shading model at normal `n`.
#[inline]
fn basis(n: DVec3) -> [f64; 9] {
    [
        1.0,
        n.x,
        n.y,
        n.z,
        n.x * n.x,
        n.y * n.y,
        n.x * n.y,
        n.x * n.z,
        n.y * n.z,
    ]
}

impl SurfaceModel {
    /// The fitted shading at surface normal `n`, 8-bit units (at least 1).
    #[inline]
    pub fn shade(&self, n: DVec3) -> f32 {
        let b = basis(n);
        let s: f64 = b.iter().zip(&self.shading).map(|(x, c)| x * c).sum();
        s.max(1.0) as f32
    }

    /// Smallest luminance (8-bit units) at which the classes can be told
    /// from the surface; below it a pixel is blind, not surface, so a
    /// sticker fading into a dark limb counts as cut rather than as a
    /// smaller sticker. For a colour class: where the pixel's chromaticity
    /// noise σ/(√3 Y) is a quarter of the class's distance from the surface
    /// (the 4 σ departure test can still see it); for a dark or bright class:
    /// where the shading's 4 σ is the class's contrast with it. The largest
    /// over the classes, and at least 3. With no class yet (learning), 8 σ,
    /// which keeps the surface's chromaticity statistics clean.
    fn chroma_floor(&self) -> f32 {
        if self.classes.is_empty() {
            return (8.0 * self.noise).max(3.0);
        }
        let cs = glam::Vec2::from(self.chroma);
        let one = |c: &MarkerClass| match c.kind {
            ClassKind::Color { chroma, .. } => {
                let sep = (glam::Vec2::from(chroma) - cs).length().max(1e-3);
                4.0 * self.noise / (3f32.sqrt() * sep)
            }
            ClassKind::Dark { threshold } | ClassKind::Bright { threshold } => {
                4.0 * self.noise / (1.0 - threshold).abs().max(1e-3)
            }
        };
        self.classes.iter().map(one).fold(3.0, f32::max)
    }

    /// One line for users: `red + dark` or `no marker`.
    pub fn describe(&self) -> String {
        if self.classes.is_empty() {
            return "no marker".into();
        }
        let v: Vec<&str> = self.classes.iter().map(|c| c.label.as_str()).collect();
        v.join(" + ")
    }

    /// Keeps the classes whose `keep` is true (in order).
    pub fn retain_classes(&mut self, keep: &[bool]) {
        let mut k = keep.iter();
        self.classes.retain(|_| *k.next().unwrap_or(&false));
    }

    /// The per-pixel test of this model, with its constants worked out once.
    pub fn classifier(&self) -> Classifier {
        let mut colors = Vec::new();
        let mut levels = Vec::new();
        for (k, c) in self.classes.iter().enumerate() {
            match c.kind {
                ClassKind::Color { chroma, hue } => {
                    let cm = glam::Vec2::from(chroma);
                    colors.push((k as u8, cm, glam::Vec2::from(hue), cm.length_squared()));
                }
                ClassKind::Dark { threshold } => levels.push((k as u8, true, threshold)),
                ClassKind::Bright { threshold } => levels.push((k as u8, false, threshold)),
            }
        }
        Classifier {
            floor_sum: 3.0 * self.chroma_floor(),
            cs: glam::Vec2::from(self.chroma),
            sigma2: self.chroma_sigma.powi(2),
            noise2x3: 3.0 * self.noise.powi(2),
            colors,
            levels,
            shading: self.shading.map(|x| x as f32),
        }
    }
}

/// [`SurfaceModel`]'s per-pixel test. Chromaticities are compared after
/// multiplying through by the pixel's channel sum `s` (they are `q / s` with
/// `q` linear in RGB), so the colour test has no division.
#[derive(Debug, Clone, PartialEq)]
pub struct Classifier {
    /// The luminance floor as a channel sum.
    floor_sum: f32,
    /// Surface chromaticity.
    cs: glam::Vec2,
    /// Surface chromaticity variance.
    sigma2: f32,
    /// 3 × the luminance noise variance (the chromaticity noise variance
    /// times `s²`).
    noise2x3: f32,
    /// Colour classes: (class, chromaticity, hue, |chromaticity|²).
    colors: Vec<(u8, glam::Vec2, glam::Vec2, f32)>,
    /// Level classes: (class, dark, ratio threshold).
    levels: Vec<(u8, bool, f32)>,
    /// Shading coefficients.
    shading: [f32; 9],
}

impl Classifier {
    /// Whether the test reads the surface normal (a dark or bright class).
    pub fn needs_normal(&self) -> bool {
        !self.levels.is_empty()
    }

    /// [`Self::classify`] over a run of raw RGB samples (`k` converts them
    /// to 8-bit units) into `out`: 0 for surface, 1 + the class, or the
    /// [`BLIND`] and [`WHITISH`] codes. `normal(i)` gives pixel `i`'s
    /// surface normal.
    pub fn mark_row<T: Copy + Into<f32>>(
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
    /// be told from the surface (a marker there is partly unseen, so its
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
                // whatever lies under it) competes with the marker colours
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

/// Visits every pixel of every `stride`-th row of `circle`'s disk shrunk by
/// `margin` px, in 8-bit units: `f(u, v, rgb)`.
pub(crate) fn for_disk(
    planes: &Image,
    circle: &Circle,
    margin: f64,
    stride: usize,
    mut f: impl FnMut(usize, usize, [f32; 3]),
) {
    let (w, h) = planes.dims();
    let r = (circle.radius - margin).max(0.0);
    let k = planes.scale();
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
            match planes.row_rgb(v, ua, ub + 1) {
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

/// Median of `x` (reorders it); 0 if empty.
fn median(x: &mut [f32]) -> f32 {
    if x.is_empty() {
        return 0.0;
    }
    let mid = x.len() / 2;
    *x.select_nth_unstable_by(mid, f32::total_cmp).1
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

/// Learns a sphere's surface and the marker classes asked for from one
/// frame. Returns the model even when no class is found (its `classes` is
/// then empty, and [`SurfaceModel::describe`] says so), or `None` when the
/// disk holds too few pixels to learn from.
///
/// Steps: sample the disk (inside the limb, where pixels blend with the
/// background); the noise from neighbouring pixels; the shading by robust
/// least squares (Cauchy weights, five rounds) of the luminance on a
/// quadratic in the normal; the surface chromaticity as the median (marks
/// are the minority of a sphere's surface); then each class from the pixels
/// that depart from the surface by more than 4 robust σ.
pub fn learn(
    planes: &Image,
    circle: &Circle,
    lift: &SphereLift,
    markers: &[Marker],
    min_class_px: usize,
) -> Option<SurfaceModel> {
    // 1. Samples: inside the limb by 1.5 px (or 3 % of the radius), at most
    // ~6 000 of them (every `stride`-th pixel of every `stride`-th row over
    // big spheres: the fits below need no more), and the luminance
    // difference of every adjacent pair on those rows for the noise.
    let margin = (0.03 * circle.radius).max(1.5);
    let area = std::f64::consts::PI * (circle.radius - margin).max(0.0).powi(2);
    let stride = ((area / 6_000.0).sqrt().ceil() as usize).max(1);
    let mut samples: Vec<Sample> = Vec::new();
    let mut diffs: Vec<f32> = Vec::new();
    let mut last: Option<(usize, usize, f32)> = None;
    for_disk(planes, circle, margin, stride, |u, v, rgb| {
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
    let wants_levels = markers
        .iter()
        .any(|m| matches!(m, Marker::Dark | Marker::Bright | Marker::Auto));
    let mut ratios: Vec<f32> = Vec::new();
    if wants_levels && let Some(coef) = fit_shading(&samples) {
        model.shading = coef;
        ratios = samples.iter().map(|s| s.y / model.shade(s.n)).collect();
        model.ratio_sigma = mad_sigma(&ratios, 1.0).max(0.005);
    }
    let min_class_px = min_class;
    // 4. Surface chromaticity over pixels bright enough to have one.
    let floor = model.chroma_floor();
    let chromas: Vec<(glam::Vec2, f32)> = samples
        .iter()
        .filter(|s| s.y > floor)
        .map(|s| (chroma_of(s.rgb), s.y))
        .collect();
    if !chromas.is_empty() {
        let mut cx: Vec<f32> = chromas.iter().map(|c| c.0.x).collect();
        let mut cy: Vec<f32> = chromas.iter().map(|c| c.0.y).collect();
        let cs = glam::Vec2::new(median(&mut cx), median(&mut cy));
        let mut d: Vec<f32> = chromas.iter().map(|c| (c.0 - cs).length()).collect();
        model.chroma = cs.into();
        // (A distance's median is 0.6745 σ·√2-ish for 2D Gaussian scatter:
        // 1.18 σ; its 1.4826 scaling overstates σ by ~25 %, on the safe side.)
        model.chroma_sigma = (1.4826 * median(&mut d)).max(0.004);
    }
    // 5. Classes, from every pixel not black (each candidate's own noise
    // test below says whether its chromaticity can be trusted: a dark
    // sticker in the shade is still a sticker).
    let chromas: Vec<(glam::Vec2, f32)> = samples
        .iter()
        .filter(|s| s.y > 3.0)
        .map(|s| (chroma_of(s.rgb), s.y))
        .collect();
    let cs = glam::Vec2::from(model.chroma);
    let departing = |c: glam::Vec2, y: f32| {
        let nc = noise / (3f32.sqrt() * y);
        (c - cs).length_squared() > 16.0 * (model.chroma_sigma.powi(2) + nc * nc)
    };
    let color_class = |hue: glam::Vec2, label: String| -> Option<MarkerClass> {
        // Chromatic pixels departing from the surface whose own hue lies
        // within 45° of the target's.
        let cand: Vec<glam::Vec2> = chromas
            .iter()
            .filter(|(c, y)| {
                departing(*c, *y)
                    && c.length() > 4.0 * noise / (3f32.sqrt() * y)
                    && c.normalize_or_zero().dot(hue) > std::f32::consts::FRAC_1_SQRT_2
            })
            .map(|(c, _)| *c)
            .collect();
        if cand.len() < min_class_px {
            return None;
        }
        let mut cx: Vec<f32> = cand.iter().map(|c| c.x).collect();
        let mut cy: Vec<f32> = cand.iter().map(|c| c.y).collect();
        let cm = [median(&mut cx), median(&mut cy)];
        Some(MarkerClass {
            kind: ClassKind::Color {
                chroma: cm,
                hue: hue.into(),
            },
            label,
            pixels: cand.len() * stride * stride,
        })
    };
    let level_class = |dark: bool| -> Option<MarkerClass> {
        let lim = 4.0 * model.ratio_sigma;
        let mut cand: Vec<f32> = ratios
            .iter()
            .copied()
            .filter(|&r| if dark { r < 1.0 - lim } else { r > 1.0 + lim })
            .collect();
        if cand.len() < min_class_px {
            return None;
        }
        let level = median(&mut cand);
        let half = 0.5 * (1.0 + level);
        // Never closer to the surface than 3 σ.
        let threshold = if dark {
            half.min(1.0 - 3.0 * model.ratio_sigma)
        } else {
            half.max(1.0 + 3.0 * model.ratio_sigma)
        };
        Some(MarkerClass {
            kind: if dark {
                ClassKind::Dark { threshold }
            } else {
                ClassKind::Bright { threshold }
            },
            label: if dark { "dark" } else { "bright" }.into(),
            pixels: cand.len() * stride * stride,
        })
    };
    for m in markers {
        match *m {
            Marker::Color(rgb) => {
                let hue = chroma_of(rgb).normalize_or_zero();
                if let Some(c) = color_class(hue, Marker::Color(rgb).name()) {
                    model.classes.push(c);
                }
            }
            Marker::Dark => model.classes.extend(level_class(true)),
            Marker::Bright => model.classes.extend(level_class(false)),
            Marker::Auto => {
                // Hues of the departing chromatic pixels, in 24 bins; every
                // peak holding enough pixels is a colour class.
                let mut bins = [0usize; 24];
                let hue_bin = |c: glam::Vec2| {
                    let t = c.y.atan2(c.x) / std::f32::consts::TAU + 0.5;
                    ((t * 24.0) as usize).min(23)
                };
                for (c, y) in &chromas {
                    if departing(*c, *y) && c.length() > 4.0 * noise / (3f32.sqrt() * y) {
                        bins[hue_bin(*c)] += 1;
                    }
                }
                // Peaks (the largest bin within ±2 bins, 30° of hue), the
                // largest first; a peak within 45° of a class already found
                // is the same colour (its edge blend, say).
                let mut order: Vec<usize> = (0..24)
                    .filter(|&b| {
                        bins[b] >= min_class_px
                            && (1..=2).all(|d| {
                                bins[b] >= bins[(b + 24 - d) % 24] && bins[b] > bins[(b + d) % 24]
                            })
                    })
                    .collect();
                order.sort_by(|x, y| bins[*y].cmp(&bins[*x]));
                let mut found: Vec<MarkerClass> = Vec::new();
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
                    if let Some(mut c) = color_class(hue, String::new()) {
                        if let ClassKind::Color { chroma, .. } = c.kind {
                            // The surface's own hue, less saturated, is the
                            // surface under white light (a specular
                            // highlight), not a mark.
                            let cm = glam::Vec2::from(chroma);
                            let toward_white = cm.length() < cs.length()
                                && cm.normalize_or_zero().dot(cs.normalize_or_zero()) > 0.87;
                            // Between the surface and a class found
                            // before: the blend at that class's edge (red
                            // on green blends to yellow), not a mark.
                            let blend = found.iter().any(|f| match f.kind {
                                ClassKind::Color { chroma: ck, .. } => {
                                    let d = glam::Vec2::from(ck) - cs;
                                    let t = ((cm - cs).dot(d) / d.length_squared()).clamp(0.0, 1.0);
                                    let off = (cm - (cs + t * d)).length();
                                    off < (4.0 * model.chroma_sigma).max(0.15 * d.length())
                                }
                                _ => false,
                            });
                            if toward_white || blend {
                                continue;
                            }
                            c.label = hue_name(cm).into();
                        }
                        found.push(c);
                    }
                }
                // The marks are colours, or a level: the stronger of dark
                // and bright (by pixels) when it outweighs the largest
                // colour class three times (the near-black pixels of black
                // dots have a noisy hue and can gather a faint colour
                // class; a highlight is a smaller bright blob than the
                // colour marks it sits among).
                let (d, b) = (level_class(true), level_class(false));
                let level = match (d, b) {
                    (Some(d), Some(b)) => Some(if d.pixels >= b.pixels { d } else { b }),
                    (d, b) => d.or(b),
                };
                let colour = found.iter().map(|c| c.pixels).max().unwrap_or(0);
                match level {
                    Some(l) if l.pixels > 3 * colour => model.classes.push(l),
                    _ => model.classes.extend(found),
                }
            }
        }
    }
    Some(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_triples_parse() {
        assert_eq!(Marker::parse("auto"), Ok(Marker::Auto));
        assert_eq!(Marker::parse("BLACK"), Ok(Marker::Dark));
        assert_eq!(Marker::parse("250,250,250"), Ok(Marker::Bright));
        assert_eq!(
            Marker::parse("208,57,55"),
            Ok(Marker::Color([208.0, 57.0, 55.0]))
        );
        let e = Marker::parse("teal").unwrap_err();
        assert!(e.contains("magenta") && e.contains("dark"), "{e}");
        assert!(Marker::parse("1,2").is_err());
        assert!(Marker::parse("1,2,300").is_err());
        assert_eq!(Marker::parse("red").unwrap().name(), "red");
    }

    #[test]
    fn chroma_ignores_brightness_and_grey_is_the_origin() {
        let a = chroma_of([200.0, 50.0, 40.0]);
        let b = chroma_of([20.0, 5.0, 4.0]);
        assert!((a - b).length() < 1e-6);
        assert!(chroma_of([90.0, 90.0, 90.0]).length() < 1e-6);
        assert_eq!(hue_name(chroma_of([208.0, 57.0, 55.0])), "red");
        assert_eq!(hue_name(chroma_of([42.0, 67.0, 154.0])), "blue");
    }
}

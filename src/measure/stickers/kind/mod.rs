//! Stickers as a user describes them, and the classes learned from the data
//! that find their pixels (our replacement for Lin & Yang §2.1's fixed index
//! condition, which stays available as the baseline).
//!
//! Takes one sphere's pixels (a frame's colour planes, its circle and lift)
//! and what the user said the marks look like ([`StickerKind`]); gives a
//! [`SurfaceModel`]: the sphere's own surface (its chromaticity and spread,
//! its shading as a smooth function of the surface normal, the image noise)
//! and one [`StickerClass`] per kind of mark found. A sticker pixel is one
//! that departs from the sphere's local surface, by more than the surface's
//! own spread and the noise explain:
//! - in colour for coloured marks: the pixel's chromaticity (shading-free)
//!   lies nearer the learned sticker colour than the surface colour or white
//!   (a specular highlight is white, not a sticker);
//! - in luminance relative to the local shading for `dark` and `bright`
//!   marks (black dots on a white or orange ball, white dots on a dark one,
//!   grey frames): the ratio of the pixel's luminance to the fitted shading
//!   passes half-way to the learned sticker level (the half-contrast point,
//!   which puts a blob's edge where its outline is, whatever its contrast).
//!
//! Nothing here is a constant fitted to one renderer: every threshold is a
//! number of the data's own spreads (4 robust σ: a false sticker pixel per
//! ~15 000 surface pixels under Gaussian noise), or half-way between two
//! learned levels. The model is learned once per sphere (the first frame
//! where a sticker class is found) and applied to every later frame: shading
//! is fixed to the image of the sphere when the lights are fixed, however it
//! turns.

use glam::DVec3;

mod classify;
mod surface;

pub use classify::Classifier;
pub use surface::learn;

/// What the marks glued on the sphere look like, as a user says it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StickerKind {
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

/// The colour names [`StickerKind::parse`] knows, with their RGB.
pub const COLOR_NAMES: [(&str, [f32; 3]); 7] = [
    ("red", [220.0, 30.0, 30.0]),
    ("orange", [240.0, 130.0, 20.0]),
    ("yellow", [230.0, 210.0, 20.0]),
    ("green", [30.0, 170.0, 40.0]),
    ("cyan", [20.0, 190.0, 200.0]),
    ("blue", [30.0, 60.0, 210.0]),
    ("magenta", [200.0, 30.0, 200.0]),
];

impl StickerKind {
    /// Parses a colour name (see [`COLOR_NAMES`]), `R,G,B` (0–255), `dark`
    /// (or `black`), `bright` (or `white`) or `auto`. A grey `R,G,B` is
    /// taken as dark or bright by its level.
    ///
    /// # Errors
    /// A message listing the accepted words.
    ///
    /// # Examples
    /// ```
    /// use spinbench::measure::stickers::kind::StickerKind;
    /// assert_eq!(StickerKind::parse("dark"), Ok(StickerKind::Dark));
    /// assert_eq!(StickerKind::parse("20,20,20"), Ok(StickerKind::Dark));
    /// assert!(matches!(StickerKind::parse("Yellow"), Ok(StickerKind::Color(_))));
    /// assert!(StickerKind::parse("purple").is_err());
    /// ```
    pub fn parse(s: &str) -> Result<StickerKind, String> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "auto" => return Ok(StickerKind::Auto),
            "dark" | "black" => return Ok(StickerKind::Dark),
            "bright" | "white" => return Ok(StickerKind::Bright),
            _ => {}
        }
        if let Some((_, rgb)) = COLOR_NAMES.iter().find(|(n, _)| *n == t) {
            return Ok(StickerKind::Color(*rgb));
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
        Ok(StickerKind::from_rgb([v[0], v[1], v[2]]))
    }

    /// The sticker a colour (RGB 0–255) describes: a colour, or, without
    /// chroma (within 0.05 of grey), dark or bright by its level.
    pub(crate) fn from_rgb(rgb: [f32; 3]) -> StickerKind {
        if chroma_of(rgb).length() < 0.05 {
            if rgb.iter().sum::<f32>() < 3.0 * 128.0 {
                StickerKind::Dark
            } else {
                StickerKind::Bright
            }
        } else {
            StickerKind::Color(rgb)
        }
    }

    /// A short name for messages: `dark`, `bright`, `auto`, a colour name
    /// when the RGB is one of [`COLOR_NAMES`], else `R,G,B`.
    pub fn name(&self) -> String {
        match self {
            StickerKind::Dark => "dark".into(),
            StickerKind::Bright => "bright".into(),
            StickerKind::Auto => "auto".into(),
            StickerKind::Color(rgb) => COLOR_NAMES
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
pub(crate) const BLIND: u8 = u8::MAX;

/// The class [`SurfaceModel::classify`] gives a pixel nearer white than
/// the surface and every sticker colour, on a coloured sphere: a specular
/// highlight, which hides the colour of what lies under it, or the blend
/// at a sticker's edge between complementary colours (yellow and blue
/// average to grey). The mask keeps only compact regions of them as blind.
pub(crate) const WHITISH: u8 = u8::MAX - 1;

/// What a learned class of sticker pixels looks like.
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

/// One class of sticker pixels learned from a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct StickerClass {
    /// What it looks like.
    pub kind: ClassKind,
    /// A name for messages (`red`, `dark`, ...).
    pub label: String,
    /// Pixels of the learning frame in the class.
    pub pixels: usize,
}

/// A sphere's surface and the sticker classes on it.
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
    pub classes: Vec<StickerClass>,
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
        let one = |c: &StickerClass| match c.kind {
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

    /// One line for users: `red + dark` or `no sticker`.
    pub(crate) fn describe(&self) -> String {
        if self.classes.is_empty() {
            return "no marker".into();
        }
        let v: Vec<&str> = self.classes.iter().map(|c| c.label.as_str()).collect();
        v.join(" + ")
    }

    /// Keeps the classes whose `keep` is true (in order).
    pub(crate) fn retain_classes(&mut self, keep: &[bool]) {
        let mut k = keep.iter();
        self.classes.retain(|_| *k.next().unwrap_or(&false));
    }

    /// The per-pixel test of this model, with its constants worked out once.
    pub(crate) fn classifier(&self) -> Classifier {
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

#[cfg(test)]
mod tests {
    use super::{StickerKind, chroma_of, hue_name};

    #[test]
    fn names_and_triples_parse() {
        assert_eq!(StickerKind::parse("auto"), Ok(StickerKind::Auto));
        assert_eq!(StickerKind::parse("BLACK"), Ok(StickerKind::Dark));
        assert_eq!(StickerKind::parse("250,250,250"), Ok(StickerKind::Bright));
        assert_eq!(
            StickerKind::parse("208,57,55"),
            Ok(StickerKind::Color([208.0, 57.0, 55.0]))
        );
        let e = StickerKind::parse("teal").unwrap_err();
        assert!(e.contains("magenta") && e.contains("dark"), "{e}");
        assert!(StickerKind::parse("1,2").is_err());
        assert!(StickerKind::parse("1,2,300").is_err());
        assert_eq!(StickerKind::parse("red").unwrap().name(), "red");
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

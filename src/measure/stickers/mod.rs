//! Sticker segmentation (Lin & Yang §2.1): colour mask, then connected
//! labels, then blob statistics.
//!
//! Takes a frame's colour planes and one detected sphere, gives the stickers
//! on it. The mask scans the sphere's bounding square, as the paper does, and
//! keeps pixels inside the disk that pass a colour condition:
//! - [`ColorRule::Index`], the paper's index condition: for a red target,
//!   `R > G + C and R > B + C`; likewise for green or blue (the target's
//!   dominant channel must exceed both others by C);
//! - [`ColorRule::Chroma`], our addition: the pixel's chromaticity
//!   `(r, g, b)/(r + g + b)` lies within a distance of the target's, and the
//!   pixel is not too dark. Chromaticity does not change with shading, so it
//!   keeps sticker pixels in the dark limb the index condition loses, and a
//!   white highlight (grey chromaticity) is never taken for a sticker.
//!
//! Each sticker gets two centres: the paper's 2D pixel mean, and a
//! sphere-surface centre (every pixel lifted onto the sphere and averaged
//! there, weighted by `1/z'` for the surface area a pixel covers), which
//! removes the 2D mean's bias toward the disk centre near the limb.

use glam::{DVec2, DVec3};

use super::image::Image;
use super::lift::{Lifter, SphereLift};
pub mod kind;

use super::sphere::{Circle, CoveredArc};
pub use kind::{StickerKind, SurfaceModel};

mod blobs;
mod labels;
mod mask;
mod soft;

use blobs::class_blobs;
pub use labels::Run;
pub use mask::{is_sticker, mask};

/// The condition for sticker pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorRule {
    /// Departure from the sphere's own surface, learned from the data (see
    /// [`stickers`]): works for any sticker colour, dark and bright marks and
    /// grey frames. The default.
    Surface,
    /// The paper's index condition with threshold C (8-bit units).
    Index {
        /// Threshold C.
        c: f32,
    },
    /// Chromaticity within `tolerance` of the target's, and `R + G + B`
    /// above `min_sum` (8-bit units).
    Chroma {
        /// Largest Euclidean chromaticity distance.
        tolerance: f32,
        /// Smallest channel sum.
        min_sum: f32,
    },
}

/// Options of sticker segmentation.
#[derive(Debug, Clone, PartialEq)]
pub struct StickerOptions {
    /// What the marks look like; a pixel of any of them is a sticker pixel.
    /// Default `[StickerKind::Auto]`. The paper's index rule and the chroma rule
    /// use the colours only.
    pub kinds: Vec<StickerKind>,
    /// Pixel condition. Default [`ColorRule::Surface`].
    pub rule: ColorRule,
    /// Blobs smaller than this many pixels are dropped as specks. Default 6.
    pub min_area_px: usize,
    /// A blob with a pixel farther than `radius − limb_margin_px` from the
    /// centre is flagged as near the limb (a blob with a pixel within half
    /// a pixel of it, as cut). Default 1.5.
    pub limb_margin_px: f64,
    /// A blob whose surface centre is farther than this from the view
    /// direction is flagged too, degrees. Default 72. Near the limb the
    /// shading is dark enough that a sticker's last pixels fail the colour
    /// rule before the limb is reached, so the pixel test alone misses
    /// stickers that are partly hidden.
    pub max_view_angle_deg: f64,
}

impl Default for StickerOptions {
    fn default() -> Self {
        StickerOptions {
            kinds: vec![StickerKind::Auto],
            rule: ColorRule::Surface,
            min_area_px: 6,
            limb_margin_px: 1.5,
            max_view_angle_deg: 72.0,
        }
    }
}

/// One segmented sticker.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Number of pixels.
    pub area_px: usize,
    /// The paper's centre: the mean pixel position `(Σx/N, Σy/N)`, pixels.
    pub mean_px: DVec2,
    /// Sphere-surface centre: unit vector from the sphere centre, camera frame.
    pub surface_dir: DVec3,
    /// The paper's centre lifted onto the sphere: unit vector, camera frame.
    pub mean_dir: DVec3,
    /// Whether the blob's outline is cut: it reaches the limb, faces the
    /// camera too obliquely, or touches the edge of the frame (a sphere
    /// partly out of view: the visible part of a sticker there moves its
    /// centroid as the sticker turns into view).
    pub at_limb: bool,
    /// Whether the blob, not cut, reaches within `limb_margin_px` of the
    /// limb: whole, but foreshortened there to a few pixels across, so its
    /// centre is less certain (measured on rendered avalanches of r 24 px
    /// beads: 1.2° median error against 0.5° for the blobs inside). Left
    /// out unless a window cannot answer without it.
    pub near_limb: bool,
    /// The arc of the limb the blob covers: the angles its pixels within
    /// `limb_margin_px` of the limb take about the sphere's centre, when
    /// it reaches there (cut, or near the limb). Limb rays across it read
    /// the mark's edge (see `sphere::refit_uncovered`).
    pub limb_arc: Option<CoveredArc>,
    /// Surface area covered on the sphere, in units of the sphere radius²
    /// (Σ 1/z' over the pixels, divided by R²).
    pub surface_area: f64,
    /// Whether the blob looks like two or more touching stickers merged
    /// (surface area over 1.7 × the median of the frame's whole blobs of
    /// its class).
    pub merged: bool,
    /// The sticker class it belongs to (index into the learned classes, or
    /// into the colours for the index and chroma rules).
    pub class: u8,
    /// Mean luminance inside over the mean of the surface just beside it
    /// (`None` when nothing beside it is surface).
    pub local_ratio: Option<f64>,
}

impl Blob {
    /// Whether a dark (bright) blob is darker (brighter) than the surface
    /// right beside it past the class's own ratio threshold. The pixel test
    /// compares with the fitted shading, a smooth function of the normal
    /// that cannot follow every real shading (Lambert's clamp at the
    /// terminator: measured, a dim crescent there read as 4 dark blobs
    /// per frame); a mark has an edge, and its contrast with its own
    /// surroundings is the mark's contrast, while a shading misfit's is
    /// near 1.
    fn local_contrast_passes(&self, dark: bool, threshold: f32) -> bool {
        match self.local_ratio {
            None => true,
            Some(r) if dark => r < threshold as f64,
            Some(r) => r > threshold as f64,
        }
    }

    /// The blob's directions lifted through `to` instead of `from`, the
    /// lift of a circle refitted by a fraction of a pixel (the surface
    /// centre's image point lifted again; its pixels are not summed anew).
    pub(crate) fn relift(&mut self, from: &SphereLift, to: &SphereLift) {
        if let Some(p) = from.project(self.surface_dir) {
            self.surface_dir = to.direction(p);
        }
        self.mean_dir = to.direction(self.mean_px);
    }

    /// Whether the blob's centre can be trusted in a fit.
    pub(crate) fn usable(&self) -> bool {
        !self.at_limb && !self.merged && !self.near_limb
    }

    /// Whether the blob's centre can be used when the window cannot answer
    /// from the [`usable`](Self::usable) ones: also those near the limb.
    pub(crate) fn usable_near_limb(&self) -> bool {
        !self.at_limb && !self.merged
    }
}

/// Segments the stickers on one sphere, lifting with `lifter` about its
/// circle (the surface model, for the default rule, is learned from this
/// frame).
pub fn stickers(
    image: &Image,
    circle: &Circle,
    lifter: &Lifter,
    opts: &StickerOptions,
) -> Vec<Blob> {
    let lift = lifter.for_circle(circle);
    let model = learn(image, circle, &lift, opts);
    stickers_lifted(image, circle, &lift, model.as_ref(), opts)
}

/// The surface model of one sphere for `opts`' stickers, learned from this
/// frame (`None` for the fixed-colour rules, or a disk too small to learn
/// from).
pub fn learn(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
    opts: &StickerOptions,
) -> Option<SurfaceModel> {
    if opts.rule != ColorRule::Surface {
        return None;
    }
    let mut model = kind::learn(image, circle, lift, &opts.kinds, opts.min_area_px)?;
    // A mark is a compact blob: a class none of whose pixels form a blob
    // in the learning frame, whole or of 4 × the minimum area (a sticker
    // turning out of view at the limb), is scattered noise (the noisy hue
    // of near-black pixels, say), not a kind of mark.
    if !model.classes.is_empty() {
        let blobs = stickers_lifted(image, circle, lift, Some(&model), opts);
        let keep: Vec<bool> = (0..model.classes.len())
            .map(|k| {
                blobs.iter().any(|b| {
                    b.class as usize == k
                        && (!(b.at_limb || b.near_limb) || b.area_px >= 4 * opts.min_area_px)
                })
            })
            .collect();
        model.retain_classes(&keep);
    }
    Some(model)
}

/// [`stickers`] with the lift prepared for this sphere (a pinhole lift from
/// a cone fitted to the limb, say) and its surface model learned before.
pub fn stickers_lifted(
    image: &Image,
    circle: &Circle,
    lift: &SphereLift,
    model: Option<&SurfaceModel>,
    opts: &StickerOptions,
) -> Vec<Blob> {
    let (u0, v0, w, h, classes) = mask(image, circle, lift, model, opts);
    let nclass = classes
        .iter()
        .copied()
        .filter(|&c| c < kind::WHITISH)
        .max()
        .unwrap_or(0);
    let blind: Vec<bool> = classes.iter().map(|&x| x == kind::BLIND).collect();
    let mut blobs = Vec::new();
    for c in 1..=nclass {
        let m: Vec<bool> = classes.iter().map(|&x| x == c).collect();
        let level = model
            .and_then(|md| md.classes.get(c as usize - 1))
            .and_then(|k| match k.kind {
                kind::ClassKind::Dark { threshold } => Some((true, threshold)),
                kind::ClassKind::Bright { threshold } => Some((false, threshold)),
                kind::ClassKind::Color { .. } => None,
            });
        let mut b = class_blobs(image, circle, lift, (u0, v0, w, h), (&m, &blind), opts);
        if let Some((dark, threshold)) = level {
            b.retain(|x| x.local_contrast_passes(dark, threshold));
        }
        for x in b.iter_mut() {
            x.class = c - 1;
        }
        blobs.extend(b);
    }
    blobs
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use crate::measure::image::Image;
    use crate::measure::lift::Lifter;
    use crate::measure::sphere::Circle;

    use super::{StickerOptions, stickers};

    /// The blobs of a grey sphere of r 30 px about `center` in a `w` x `h`
    /// frame, its pixels where `green(u, v)` green, left to right.
    fn green_blobs(
        (w, h): (u32, u32),
        center: DVec2,
        green: impl Fn(u32, u32) -> bool,
    ) -> Vec<super::Blob> {
        let mut data = vec![0u8; (w * h * 3) as usize];
        for v in 0..h {
            for u in 0..w {
                let (du, dv) = (u as f64 - center.x, v as f64 - center.y);
                let i = ((v * w + u) * 3) as usize;
                if du * du + dv * dv < 900.0 {
                    data[i..i + 3].copy_from_slice(if green(u, v) {
                        &[30, 160, 40]
                    } else {
                        &[150, 150, 150]
                    });
                }
            }
        }
        let f = crate::frame::Frame {
            index: 0,
            time_s: 0.0,
            width: w,
            height: h,
            data: crate::frame::Samples::Eight(data),
        };
        let c = Circle::given(center, 30.0);
        let mut blobs = stickers(
            &Image::new(&f),
            &c,
            &Lifter::Orthographic,
            &StickerOptions::default(),
        );
        blobs.sort_by(|a, b| a.mean_px.x.total_cmp(&b.mean_px.x));
        blobs
    }

    #[test]
    fn stickers_cut_by_the_frame_edge_are_flagged() {
        // A grey sphere of radius 30 centred at (10, 25), two thirds out of
        // a 60 x 50 frame, with green 6 x 6 squares: one touching the left
        // edge, one wholly in view.
        let blobs = green_blobs((60, 50), DVec2::new(10.0, 25.0), |u, v| {
            (10..16).contains(&v) && (u < 6 || (18..24).contains(&u))
        });
        assert_eq!(blobs.len(), 2, "{blobs:?}");
        assert!(blobs[0].at_limb && !blobs[0].usable(), "{:?}", blobs[0]);
        assert!(!blobs[1].at_limb && blobs[1].usable(), "{:?}", blobs[1]);
    }

    #[test]
    fn a_sticker_at_the_limb_covers_its_arc_of_it() {
        // A grey sphere of r 30 px at (40, 40) in an 80 x 80 frame with
        // green squares: one cut by the limb on the right (rows 37-43), one
        // wholly inside.
        let blobs = green_blobs((80, 80), DVec2::new(40.0, 40.0), |u, v| {
            (37..44).contains(&v) && (u >= 64 || (30..36).contains(&u))
        });
        assert_eq!(blobs.len(), 2, "{blobs:?}");
        assert_eq!(blobs[0].limb_arc, None, "{:?}", blobs[0]);
        let arc = blobs[1]
            .limb_arc
            .unwrap_or_else(|| panic!("{:?}", blobs[1]));
        // Its pixels at the limb span rows 37-43, 3 px either side of
        // the axis: atan(3 / 30) = 0.10 rad, and 1 px more.
        for a in [0.0, 0.09, -0.09, 0.12, -0.12] {
            assert!(arc.covers(a), "{a} {arc:?}");
        }
        for a in [0.2, -0.2, std::f64::consts::PI] {
            assert!(!arc.covers(a), "{a} {arc:?}");
        }
    }

    #[test]
    fn whole_stickers_near_the_limb_are_told_from_cut_ones() {
        // A grey ball of r 40 px with green caps: 15° about 20° from the
        // view (inside), 15° about 65° (whole, its edge 0.6 px inside the
        // limb) and 25° about 70° (cut: 5° of it past the limb, its visible
        // part's centre 68.7° out, inside the 72° the view test allows).
        let deg = |d: f64| d.to_radians();
        let dir = |x: f64, y: f64, t: f64| {
            format!(
                "[{:.5}, {:.5}, {:.5}]",
                x * deg(t).sin(),
                y * deg(t).sin(),
                deg(t).cos()
            )
        };
        let text = format!(
            "seed = 1\n[camera]\nkind = \"orthographic\"\nwidth = 120\nheight = 120\nmm_per_px = 0.1\n\
             fps = 100\nframes = 1\n[light]\nambient = 0.6\n[[light.directional]]\ndirection = [0, 0, 1]\n\
             intensity = 0.4\n[[spheres]]\ndiameter_mm = 8\n[spheres.material]\nalbedo = 0.6\n\
             [[spheres.stickers]]\ndirections = [{}, {}]\nangular_radius_deg = 15\ncolor = [0.1, 0.7, 0.1]\n\
             [[spheres.stickers]]\ndirections = [{}]\nangular_radius_deg = 25\ncolor = [0.1, 0.7, 0.1]\n\
             [sensor]\nsupersampling = 3\n",
            dir(0.0, 1.0, 20.0),
            dir(-1.0, 0.0, 65.0),
            dir(1.0, 0.0, 70.0),
        );
        let scene = crate::scene::Scene::from_toml(&text, None).unwrap();
        let renderer = crate::render::Renderer::new(&scene);
        let (truth, _) = crate::truth::frame_truth(&scene, &renderer.camera, 0);
        let c = Circle::given(truth[0].projected_center_px.unwrap(), 40.0);
        let opts = StickerOptions {
            kinds: vec![super::StickerKind::Color([25.0, 178.0, 25.0])],
            ..StickerOptions::default()
        };
        let blobs = stickers(
            &Image::new(&renderer.frame(0)),
            &c,
            &Lifter::Orthographic,
            &opts,
        );
        assert_eq!(blobs.len(), 3, "{blobs:?}");
        let side = |x: f64, y: f64| {
            let b = blobs.iter().find(|b| {
                let d = b.surface_dir;
                d.x * x + d.y * y > 0.2
            });
            b.unwrap_or_else(|| panic!("none toward ({x}, {y}): {blobs:?}"))
        };
        let (inside, whole, cut) = (side(0.0, 1.0), side(-1.0, 0.0), side(1.0, 0.0));
        assert!(inside.usable() && !inside.near_limb, "{inside:?}");
        assert!(
            whole.near_limb && !whole.usable() && whole.usable_near_limb(),
            "{whole:?}"
        );
        assert!(cut.at_limb && !cut.usable_near_limb(), "{cut:?}");
    }
}

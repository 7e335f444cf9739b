//! Domain randomisation: what each trial looks like, drawn (seeded) from
//! the ranges of the sweep config's `[look]` table, so that the bench's
//! maps hold for cameras that do not paint stickers in the measurement's
//! favourite colours.
//!
//! Drawn per trial: the marks (a colour of any hue at least 60° from the
//! sphere's, or black dots on a light ball, or white dots on a dark one),
//! the sphere's colour, the light's direction and the ambient level, the
//! background (a plain level, or a grainy wall behind the sphere), the
//! sphere's translation in the image, the exposure (motion blur) and the
//! roughness of its surface (bumps tilting the normal). A
//! config pins any of them by giving a range of one value (`ambient =
//! [0.3, 0.3]`), or turns the whole draw off with `randomise = false`
//! (then every trial is green stickers on a white ball, lit from the
//! camera, on a dark plain background: the old fixed world).

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::measure::stickers::kind::StickerKind;

/// The ranges trials are drawn from (`[look]` in a sweep config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LookRanges {
    /// Draw looks at all (false: the fixed world).
    pub randomise: bool,
    /// Kinds of mark drawn, equally often: `color`, `dark`, `bright`.
    pub marks: Vec<String>,
    /// Saturation of coloured marks (HSV).
    pub mark_saturation: [f64; 2],
    /// Saturation of the sphere's colour.
    pub sphere_saturation: [f64; 2],
    /// Angle of the light from the viewing direction, degrees.
    pub light_tilt_deg: [f64; 2],
    /// Ambient share of the light.
    pub ambient: [f64; 2],
    /// Background level (0–1) of a plain background.
    pub background: [f64; 2],
    /// Share of trials with a grainy wall behind the sphere.
    pub wall_share: f64,
    /// Sphere translation, pixels per frame (direction uniform).
    pub velocity_px: [f64; 2],
    /// Exposure as a share of the frame period (motion blur; 0 = none).
    pub exposure_share: [f64; 2],
    /// Share of trials exposed that long (the rest freeze the motion with
    /// a short shutter, as many high-speed recordings do).
    pub blur_share: f64,
    /// Rms tilt of the surface normal of a bumpy ball, degrees (bumps of
    /// 15°: moulding marks, dimples, wear; 0 = a perfect sphere).
    pub bump_deg: [f64; 2],
    /// Pins the colour of coloured marks (linear RGB 0–1): a user's own
    /// stickers. `None`: any hue.
    pub mark_rgb: Option<[f64; 3]>,
    /// Pins the ball's colour (linear RGB 0–1). `None`: drawn.
    pub sphere_rgb: Option<[f64; 3]>,
    /// Share of trials with other beads beside the measured one (one or
    /// two, touching it or nearly, marked and spinning as it is, cut by
    /// the frame): a granular packing.
    pub clutter_share: f64,
    /// Share of trials filmed through a pinhole lens instead of a
    /// telecentric one (the measurement is told nothing of it: the lens is
    /// estimated or the orthographic lift used, as for a user who does not
    /// know theirs). Default 0.
    pub lens_share: f64,
    /// Such a camera's distance from the ball, ball radii.
    pub distance_radii: [f64; 2],
    /// The ball's angle off the optical axis through such a lens, degrees
    /// (the frame widens to hold it: the principal point stays at the
    /// image centre).
    pub off_axis_deg: [f64; 2],
    /// Share of trials whose camera stores JPEG (webcams, phones, MJPEG
    /// cameras): each frame encoded and decoded at a drawn quality.
    /// Default 0.
    pub jpeg_share: f64,
    /// The quality of such a camera's JPEGs (1-100).
    pub jpeg_quality: [f64; 2],
    /// Share of trials whose marks are drawn with a pen: each mark a line
    /// (an arc through the mark's centre, `pen_width` wide, bent a little
    /// by the hand) instead of a round sticker. Default 0.
    pub pen_share: f64,
    /// The length of such a line, degrees of the ball's great circle.
    pub pen_stroke_deg: [f64; 2],
    /// Its width, a share of the ball's diameter (in place of the cell's
    /// sticker size): a 1-3 mm pen on a 40 mm ball.
    pub pen_width: [f64; 2],
    /// Share of trials filmed through a lens that blurs (focus, depth of
    /// field, the optics' own spread): each frame blurred by a Gaussian
    /// of `defocus_px`. Default 0 (sharp to the pixel).
    pub defocus_share: f64,
    /// The blur's σ, pixels. Default 0.5-1.5: the spread fitted to the
    /// limb of SpinDOE's real 1280 x 1024 frames (a blurred edge of step
    /// and Lambert falloff, 8 sectors of the ball's outline) came out
    /// 0.8-1.7 px.
    pub defocus_px: [f64; 2],
}

impl LookRanges {
    /// The sweep's default ranges narrowed to a user's rig, as `advise`
    /// takes it: their marks (none: any kind and colour), their ball's
    /// colour (linear RGB 0-1; none: drawn), what is behind the ball
    /// (`plain`, `wall` or `any`) and the motion blur (`none` or `any`).
    ///
    /// # Errors
    /// A background or blur word of another kind, or `auto` as the marks.
    pub fn for_rig(
        marks: Option<StickerKind>,
        ball_rgb: Option<[f64; 3]>,
        background: &str,
        blur: &str,
    ) -> Result<LookRanges, String> {
        let mut r = LookRanges::default();
        match marks {
            Some(StickerKind::Dark) => r.marks = vec!["dark".into()],
            Some(StickerKind::Bright) => r.marks = vec!["bright".into()],
            Some(StickerKind::Color(c)) => {
                r.marks = vec!["color".into()];
                r.mark_rgb = Some(c.map(|x| f64::from(x / 255.0)));
            }
            Some(StickerKind::Auto) => {
                return Err("auto is not a colour: name your marks, or leave them out".into());
            }
            None => {}
        }
        r.sphere_rgb = ball_rgb;
        match background {
            "plain" => r.wall_share = 0.0,
            "wall" => r.wall_share = 1.0,
            "any" => {}
            other => {
                return Err(format!(
                    "background must be plain, wall or any, got {other:?}"
                ));
            }
        }
        match blur {
            "none" => r.blur_share = 0.0,
            "any" => {}
            other => return Err(format!("blur must be none or any, got {other:?}")),
        }
        Ok(r)
    }

    /// Whether the pen lines' ranges can be drawn (see
    /// [`LookRanges::pen_share`]).
    ///
    /// # Errors
    /// A length outside (0°, 180°) or a width outside (0, 1), or a range
    /// whose low end is above its high one, named.
    pub fn check(&self) -> Result<(), String> {
        let [lo, hi] = self.pen_stroke_deg;
        if !(lo > 0.0 && lo <= hi && hi < 180.0) {
            return Err(format!(
                "look.pen_stroke_deg must be a range within (0, 180), got [{lo}, {hi}]"
            ));
        }
        let [lo, hi] = self.pen_width;
        if !(lo > 0.0 && lo <= hi && hi < 1.0) {
            return Err(format!(
                "look.pen_width must be a range within (0, 1), got [{lo}, {hi}]"
            ));
        }
        let [lo, hi] = self.defocus_px;
        if !(lo >= 0.0 && lo <= hi && hi <= 10.0) {
            return Err(format!(
                "look.defocus_px must be a range within [0, 10] px, got [{lo}, {hi}]"
            ));
        }
        if !(0.0..=1.0).contains(&self.defocus_share) {
            return Err(format!(
                "look.defocus_share must be within [0, 1], got {}",
                self.defocus_share
            ));
        }
        Ok(())
    }

    /// Every trial's frames stored as JPEG of `quality` (a user's camera
    /// that compresses); `None` leaves the ranges as they are.
    ///
    /// # Errors
    /// A quality outside 1-100.
    pub fn store_as_jpeg(&mut self, quality: Option<u8>) -> Result<(), String> {
        if let Some(q) = quality {
            if !(1..=100).contains(&q) {
                return Err(format!("jpeg_quality must be 1 to 100, got {q}"));
            }
            self.jpeg_share = 1.0;
            self.jpeg_quality = [f64::from(q); 2];
        }
        Ok(())
    }
}

/// A ball's colour word (a colour name, `R,G,B` 0-255, `dark` or
/// `bright`) as linear albedo 0-1.
///
/// # Errors
/// A word that names no colour, or `auto`.
pub fn ball_rgb(word: &str) -> Result<[f64; 3], String> {
    match StickerKind::parse(word)? {
        StickerKind::Color(c) => Ok(c.map(|x| f64::from(x / 255.0))),
        StickerKind::Dark => Ok([0.05; 3]),
        StickerKind::Bright => Ok([0.9; 3]),
        StickerKind::Auto => Err("auto is not a colour".into()),
    }
}

impl Default for LookRanges {
    /// Realistic ranges for a lit bead on a high-speed camera.
    fn default() -> Self {
        LookRanges {
            randomise: true,
            marks: vec!["color".into(), "dark".into(), "bright".into()],
            mark_saturation: [0.6, 1.0],
            sphere_saturation: [0.0, 0.5],
            light_tilt_deg: [0.0, 50.0],
            ambient: [0.15, 0.4],
            background: [0.02, 0.25],
            wall_share: 0.3,
            velocity_px: [0.0, 2.0],
            exposure_share: [0.0, 0.5],
            blur_share: 0.5,
            bump_deg: [0.0, 3.0],
            mark_rgb: None,
            sphere_rgb: None,
            clutter_share: 0.0,
            lens_share: 0.0,
            distance_radii: [8.0, 60.0],
            off_axis_deg: [0.0, 15.0],
            jpeg_share: 0.0,
            jpeg_quality: [50.0, 95.0],
            pen_share: 0.0,
            pen_stroke_deg: [20.0, 60.0],
            pen_width: [0.025, 0.075],
            defocus_share: 0.0,
            defocus_px: [0.5, 1.5],
        }
    }
}

/// One trial's look.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    /// `color`, `dark` or `bright`.
    pub mark: &'static str,
    /// Mark colour, linear RGB 0–1.
    pub mark_rgb: [f64; 3],
    /// Sphere albedo, linear RGB 0–1.
    pub sphere_rgb: [f64; 3],
    /// Light direction toward the light (camera frame, z toward the camera).
    pub light: [f64; 3],
    /// Ambient share.
    pub ambient: f64,
    /// Background level.
    pub background: f64,
    /// A grainy wall behind the sphere.
    pub wall: bool,
    /// Translation, pixels per frame (u, v).
    pub velocity_px: [f64; 2],
    /// Exposure as a share of the frame period.
    pub exposure_share: f64,
    /// Rms normal tilt of the ball's bumps, degrees.
    pub bump_deg: f64,
    /// Other beads beside the measured one (0-2), each at a drawn angle
    /// around it (degrees from the image's +u axis) and gap (a share of
    /// the diameter).
    pub neighbours: Vec<(f64, f64)>,
    /// Through a pinhole lens: the camera's distance in ball radii and the
    /// ball's angle off the optical axis, degrees (`None`: telecentric).
    pub lens: Option<(f64, f64)>,
    /// The quality the camera's JPEGs are stored at (`None`: lossless).
    pub jpeg: Option<u8>,
    /// The pen lines drawn as marks: their length, degrees, and width, a
    /// share of the diameter (`None`: round stickers).
    pub pen: Option<(f64, f64)>,
    /// The lens's blur, σ in pixels (`None`: sharp).
    pub defocus: Option<f64>,
}

impl Look {
    /// The fixed world: green stickers on a white ball, lit from the
    /// camera, dark plain background, no motion.
    pub fn fixed() -> Look {
        Look {
            mark: "color",
            mark_rgb: [0.08, 0.62, 0.12],
            sphere_rgb: [0.9, 0.9, 0.9],
            light: [0.0, 0.0, 1.0],
            ambient: 0.25,
            background: 0.05,
            wall: false,
            velocity_px: [0.0, 0.0],
            exposure_share: 0.0,
            bump_deg: 0.0,
            neighbours: Vec::new(),
            lens: None,
            jpeg: None,
            pen: None,
            defocus: None,
        }
    }

    /// The look of the trial with `seed`, drawn from `r`.
    pub fn draw(r: &LookRanges, seed: u64) -> Look {
        if !r.randomise {
            return Look::fixed();
        }
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x6c6f_6f6b);
        let mut u = |range: [f64; 2]| {
            if range[1] > range[0] {
                rng.gen_range(range[0]..=range[1])
            } else {
                range[0]
            }
        };
        let (mark, sphere_rgb, mark_rgb) = colours(r, &mut u);
        let tilt = u(r.light_tilt_deg).to_radians();
        let azimuth = u([0.0, 360.0]).to_radians();
        let light = [
            tilt.sin() * azimuth.cos(),
            tilt.sin() * azimuth.sin(),
            tilt.cos(),
        ];
        let ambient = u(r.ambient);
        // A rig is set up so that the ball stands out: a dark ball (lit
        // level under 0.5) whose dimmest edge (its ambient-lit albedo) is
        // not clearly above the background is filmed against a light one
        // instead (backlit, 0.2 above its lit level), as experimentalists
        // do; a light ball keeps any dark background (its shadowed limb may
        // then vanish, as on real rigs).
        let lit = sphere_rgb.iter().sum::<f64>() / 3.0;
        let mut background = u(r.background);
        if lit < 0.5 && background > lit * ambient - 0.04 {
            background = (lit + 0.2).min(0.95);
        }
        let wall = u([0.0, 1.0]) < r.wall_share;
        let speed = u(r.velocity_px);
        let heading = u([0.0, 360.0]).to_radians();
        let blurred = u([0.0, 1.0]) < r.blur_share;
        let exposure_share = u(r.exposure_share);
        let bump_deg = u(r.bump_deg);
        // (Drawn last: a config without clutter keeps every other draw.)
        let neighbours = if r.clutter_share > 0.0 && u([0.0, 1.0]) < r.clutter_share {
            let n = if u([0.0, 1.0]) < 0.5 { 1 } else { 2 };
            (0..n).map(|_| (u([0.0, 360.0]), u([0.0, 0.15]))).collect()
        } else {
            Vec::new()
        };
        // (Drawn after the clutter, for the same reason.)
        let lens = (r.lens_share > 0.0 && u([0.0, 1.0]) < r.lens_share)
            .then(|| (u(r.distance_radii), u(r.off_axis_deg)));
        // (Drawn last, for the same reason.)
        let jpeg = (r.jpeg_share > 0.0 && u([0.0, 1.0]) < r.jpeg_share)
            .then(|| u(r.jpeg_quality).round().clamp(1.0, 100.0) as u8);
        // (Drawn last, for the same reason.)
        let pen = (r.pen_share > 0.0 && u([0.0, 1.0]) < r.pen_share)
            .then(|| (u(r.pen_stroke_deg), u(r.pen_width)));
        // (Drawn last, for the same reason.)
        let defocus =
            (r.defocus_share > 0.0 && u([0.0, 1.0]) < r.defocus_share).then(|| u(r.defocus_px));
        Look {
            mark,
            mark_rgb,
            sphere_rgb,
            light,
            ambient,
            background,
            wall,
            velocity_px: [speed * heading.cos(), speed * heading.sin()],
            exposure_share: if blurred { exposure_share } else { 0.0 },
            bump_deg,
            neighbours,
            lens,
            jpeg,
            pen,
            defocus,
        }
    }
}

/// The look's colours, drawn in order with `u` (a uniform draw over a
/// range): the kind of mark (from those `r` allows), the ball's colour and
/// the mark's, pins applied after the draw.
fn colours(
    r: &LookRanges,
    u: &mut impl FnMut([f64; 2]) -> f64,
) -> (&'static str, [f64; 3], [f64; 3]) {
    let kinds: Vec<&'static str> = ["color", "dark", "bright"]
        .into_iter()
        .filter(|k| r.marks.iter().any(|m| m == k))
        .collect();
    let kinds = if kinds.is_empty() {
        vec!["color"]
    } else {
        kinds
    };
    let pick = u([0.0, kinds.len() as f64 - 1e-9]) as usize;
    let mark = kinds[pick.min(kinds.len() - 1)];
    let hue = u([0.0, 360.0]);
    let sat = u(r.sphere_saturation);
    let (drawn_sphere, drawn_mark) = match mark {
        "dark" => (hsv(hue, sat, u([0.6, 0.95])), [0.04, 0.04, 0.04]),
        "bright" => (hsv(hue, sat, u([0.15, 0.35])), [0.95, 0.95, 0.95]),
        _ => (
            hsv(hue, sat, u([0.6, 0.95])),
            hsv(hue + u([60.0, 300.0]), u(r.mark_saturation), u([0.5, 0.95])),
        ),
    };
    // (The pins override after the draw: the other draws stay as they were.)
    let sphere_rgb = r.sphere_rgb.unwrap_or(drawn_sphere);
    let mark_rgb = match (mark, r.mark_rgb) {
        ("color", Some(c)) => c,
        _ => drawn_mark,
    };
    (mark, sphere_rgb, mark_rgb)
}

/// HSV (hue in degrees, saturation and value 0–1) to linear RGB 0–1.
pub fn hsv(h: f64, s: f64, v: f64) -> [f64; 3] {
    let h = h.rem_euclid(360.0) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

#[cfg(test)]
mod tests {
    use super::{Look, LookRanges};

    #[test]
    fn draws_are_seeded_and_stay_in_their_ranges() {
        let r = LookRanges::default();
        assert_eq!(Look::draw(&r, 5), Look::draw(&r, 5));
        let looks: Vec<Look> = (0..300).map(|s| Look::draw(&r, s)).collect();
        for k in ["color", "dark", "bright"] {
            let n = looks.iter().filter(|l| l.mark == k).count();
            assert!((60..=140).contains(&n), "{k}: {n} of 300");
        }
        let walls = looks.iter().filter(|l| l.wall).count();
        assert!((60..=120).contains(&walls), "{walls} walls of 300");
        for l in &looks {
            assert!((0.15..=0.4).contains(&l.ambient));
            assert!(l.light[2] >= 50f64.to_radians().cos() - 1e-9);
            assert!(l.velocity_px[0].hypot(l.velocity_px[1]) <= 2.0 + 1e-9);
        }
        let off = LookRanges {
            randomise: false,
            ..r
        };
        assert_eq!(Look::draw(&off, 9), Look::fixed());
    }

    /// A lens's blur is drawn in its share of trials, within its range,
    /// and leaves every other draw of a trial as it was.
    #[test]
    fn blur_takes_its_share_and_leaves_the_rest_of_the_look() {
        let sharp = LookRanges::default();
        let blurred = LookRanges {
            defocus_share: 0.5,
            ..LookRanges::default()
        };
        let mut drawn = 0;
        for seed in 0..300 {
            let (a, b) = (Look::draw(&sharp, seed), Look::draw(&blurred, seed));
            assert_eq!(a.defocus, None);
            assert_eq!(
                Look {
                    defocus: None,
                    ..b.clone()
                },
                a,
                "{seed}"
            );
            if let Some(s) = b.defocus {
                drawn += 1;
                assert!((0.5..=1.5).contains(&s), "{s}");
            }
        }
        assert!((120..=180).contains(&drawn), "{drawn} of 300");
        assert_eq!(blurred.check(), Ok(()));
        for (range, share) in [([1.0, 0.5], 0.5), ([-0.1, 1.0], 0.5), ([0.5, 1.5], 1.5)] {
            let bad = LookRanges {
                defocus_px: range,
                defocus_share: share,
                ..LookRanges::default()
            };
            assert!(
                bad.check().is_err_and(|e| e.contains("defocus")),
                "{range:?} {share}"
            );
        }
    }

    /// Pen lines are drawn in their share of trials, within their ranges,
    /// and leave every other draw of a trial as it was.
    #[test]
    fn pen_lines_take_their_share_and_leave_the_rest_of_the_look() {
        let plain = LookRanges::default();
        let pens = LookRanges {
            pen_share: 0.5,
            ..LookRanges::default()
        };
        let mut drawn = 0;
        for seed in 0..300 {
            let (a, b) = (Look::draw(&plain, seed), Look::draw(&pens, seed));
            assert_eq!(a.pen, None);
            assert_eq!(
                Look {
                    pen: None,
                    ..b.clone()
                },
                a,
                "{seed}"
            );
            if let Some((len, width)) = b.pen {
                drawn += 1;
                assert!((20.0..=60.0).contains(&len) && (0.025..=0.075).contains(&width));
            }
        }
        assert!((120..=180).contains(&drawn), "{drawn} of 300");
        assert_eq!(pens.check(), Ok(()));
        for (len, width, key) in [
            ([10.0, 200.0], [0.03, 0.05], "pen_stroke_deg"),
            ([0.0, 20.0], [0.03, 0.05], "pen_stroke_deg"),
            ([10.0, 20.0], [0.05, 0.03], "pen_width"),
        ] {
            let bad = LookRanges {
                pen_stroke_deg: len,
                pen_width: width,
                ..LookRanges::default()
            };
            assert!(
                bad.check().is_err_and(|e| e.contains(key)),
                "{len:?} {width:?}"
            );
        }
    }
}

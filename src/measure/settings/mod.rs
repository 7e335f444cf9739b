//! What a user sets for a measurement, in the words of `spinbench
//! measure`'s flags, turned into [`MeasureOptions`] and a planned
//! [`Recording`]: the one path the CLI, a Rust program and the Python
//! package take from "these files at this rate, these marks" to a run.
//!
//! Every check names the setting it refuses ([`SettingError::setting`],
//! the flag's name with `_` for `-`), so each front end can say it in its
//! own words: the CLI as `--max-window`, Python as `max_window`.

use std::path::PathBuf;

use crate::input::{Recording, RecordingError, Timing};

use super::known_layout::Layout;
use super::sphere::HoughMethod;
use super::stickers::ColorRule;
use super::stickers::kind::StickerKind;
use super::{MeasureOptions, Method};

mod text;

pub use text::{parse_point, parse_radius_range, parse_tolerance};

/// How sticker pixels are told from the ball (`--rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelRule {
    /// Departure from the sphere's own surface, learned from the frames.
    Surface,
    /// A fixed tolerance about the named colour.
    Chroma,
    /// The paper's R > G + C, R > B + C.
    Index,
}

impl PixelRule {
    /// Its name: `surface`, `chroma` or `index`.
    pub fn name(self) -> &'static str {
        match self {
            PixelRule::Surface => "surface",
            PixelRule::Chroma => "chroma",
            PixelRule::Index => "index",
        }
    }

    /// Parses [`PixelRule::name`].
    pub fn parse(s: &str) -> Option<PixelRule> {
        [PixelRule::Surface, PixelRule::Chroma, PixelRule::Index]
            .into_iter()
            .find(|r| r.name() == s)
    }
}

/// A setting refused: which one and why. Displayed as the CLI says it
/// (`--window must be >= 2, got 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct SettingError {
    /// The setting's name, `_` between words (`max_window`).
    pub setting: &'static str,
    /// Why, naming settings as `--flag-name`.
    pub message: String,
}

impl std::fmt::Display for SettingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SettingError {}

fn refuse(setting: &'static str, message: impl Into<String>) -> SettingError {
    SettingError {
        setting,
        message: message.into(),
    }
}

/// Why a recording could not be prepared.
#[derive(Debug)]
pub enum PrepareError {
    /// A setting was refused.
    Setting(SettingError),
    /// The frames could not be planned (missing files, no images, timing).
    Recording(RecordingError),
    /// The sticker layout file could not be read.
    Layout(String),
}

impl std::fmt::Display for PrepareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PrepareError::Setting(e) => e.fmt(f),
            PrepareError::Recording(e) => e.fmt(f),
            PrepareError::Layout(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for PrepareError {}

impl From<SettingError> for PrepareError {
    fn from(e: SettingError) -> Self {
        PrepareError::Setting(e)
    }
}

/// Everything `spinbench measure` can be told, with its defaults
/// ([`Settings::new`]). Fields are the flags' names.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Frame rate, frames per second.
    pub fps: f64,
    /// What the marks look like (`auto`, `dark`, `bright`, a colour name
    /// or `R,G,B`); several for several kinds on one ball.
    pub markers: Vec<String>,
    /// The estimator.
    pub method: Method,
    /// Frames per window.
    pub window: usize,
    /// The longest a window may grow to (default 3 × `window`).
    pub max_window: Option<usize>,
    /// `P%,Ddeg` or `none`.
    pub tolerance: String,
    /// The sticker pixel rule.
    pub rule: PixelRule,
    /// Threshold C of the paper's index rule, 8-bit units.
    pub index_c: f32,
    /// Sphere radius range, pixels.
    pub radius_px: Option<(f64, f64)>,
    /// Pinhole focal length, pixels.
    pub focal_px: Option<f64>,
    /// Where the lens's axis meets the full frame, pixels (with a focal
    /// length given; default the first frame's centre).
    pub principal_px: Option<(f64, f64)>,
    /// The lens's focal length, mm (with `pixel_um`).
    pub lens_mm: Option<f64>,
    /// The sensor's pixel pitch, µm (with `lens_mm`).
    pub pixel_um: Option<f64>,
    /// A telecentric lens: the orthographic lift, no focal estimate.
    pub telecentric: bool,
    /// The circle detector.
    pub hough: HoughMethod,
    /// A timestamps CSV (`file,time_s` or `frame,time_s`).
    pub timestamps: Option<PathBuf>,
    /// The numbers in the file names are nanosecond timestamps.
    pub ns_names: bool,
    /// Bits the camera records (8-16).
    pub bit_depth: Option<u8>,
    /// The frames are crops of a larger frame.
    pub crops: bool,
    /// Each frame is a crop that one ball fills (implies `crops`).
    pub ball_fills_crop: bool,
    /// Only frames numbered from this on.
    pub start: Option<u32>,
    /// Only frames numbered up to this (inclusive).
    pub end: Option<u32>,
    /// Every K-th of the frames selected.
    pub every: u32,
    /// The ball's sticker layout CSV.
    pub layout: Option<PathBuf>,
    /// With `layout`: the fastest spin to consider, rpm.
    pub max_rpm: Option<f64>,
}

impl Settings {
    /// `spinbench measure`'s defaults at `fps`.
    pub fn new(fps: f64) -> Settings {
        Settings {
            fps,
            markers: vec!["auto".into()],
            method: Method::Auto,
            window: 5,
            max_window: None,
            tolerance: "10%,10deg".into(),
            rule: PixelRule::Surface,
            index_c: 40.0,
            radius_px: None,
            focal_px: None,
            principal_px: None,
            lens_mm: None,
            pixel_um: None,
            telecentric: false,
            hough: HoughMethod::Gradient,
            timestamps: None,
            ns_names: false,
            bit_depth: None,
            crops: false,
            ball_fills_crop: false,
            start: None,
            end: None,
            every: 1,
            layout: None,
            max_rpm: None,
        }
    }

    /// The marks as sticker kinds.
    ///
    /// # Errors
    /// The first word that names no sticker.
    pub fn sticker_kinds(&self) -> Result<Vec<StickerKind>, SettingError> {
        self.markers
            .iter()
            .map(|w| StickerKind::parse(w).map_err(|e| refuse("markers", e)))
            .collect()
    }

    /// The focal length in pixels given (`focal_px`, or `lens_mm` /
    /// `pixel_um` × 1000), checked.
    ///
    /// # Errors
    /// A length that is not > 0, or `lens_mm` without `pixel_um`.
    pub fn focal(&self) -> Result<Option<f64>, SettingError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(refuse(
                    name,
                    format!("--{} must be > 0, got {v}", flag(name)),
                ))
            }
        };
        if let Some(f) = self.focal_px {
            if self.lens_mm.is_some() || self.telecentric {
                return Err(refuse(
                    "focal_px",
                    "--focal-px cannot go with --lens-mm or --telecentric",
                ));
            }
            return positive("focal_px", f).map(Some);
        }
        match (self.lens_mm, self.pixel_um) {
            (Some(_), _) if self.telecentric => {
                Err(refuse("lens_mm", "--lens-mm cannot go with --telecentric"))
            }
            (Some(l), Some(p)) => Ok(Some(
                positive("lens_mm", l)? / positive("pixel_um", p)? * 1000.0,
            )),
            (Some(_), None) => Err(refuse("lens_mm", "--lens-mm needs --pixel-um")),
            (None, Some(_)) => Err(refuse("pixel_um", "--pixel-um needs --lens-mm")),
            (None, None) => Ok(None),
        }
    }

    /// Where a given focal length's axis meets the full frame, checked
    /// (with the focal length itself).
    ///
    /// # Errors
    /// A focal length refused, a point without one, or not a point.
    fn principal(&self) -> Result<Option<glam::DVec2>, SettingError> {
        let focal = self.focal()?;
        let Some((x, y)) = self.principal_px else {
            return Ok(None);
        };
        if focal.is_none() {
            return Err(refuse(
                "principal_px",
                "--principal-px needs --focal-px (or --lens-mm with --pixel-um)",
            ));
        }
        if !(x.is_finite() && y.is_finite()) {
            return Err(refuse(
                "principal_px",
                format!("--principal-px {x},{y} is not a point"),
            ));
        }
        Ok(Some(glam::DVec2::new(x, y)))
    }

    /// The measurement's options with the marks given (`kinds`: the
    /// parsed [`Settings::markers`], or a scene's own colours). The lens
    /// stays the orthographic lift: a given focal length needs the
    /// frames' size ([`super::recording::options_for_frame`]).
    ///
    /// # Errors
    /// The first setting refused.
    pub fn options_with(&self, kinds: Vec<StickerKind>) -> Result<MeasureOptions, SettingError> {
        let fps = self.fps;
        if !(fps.is_finite() && fps > 0.0) {
            return Err(refuse("fps", format!("--fps must be > 0, got {fps}")));
        }
        if self.window < 2 {
            return Err(refuse(
                "window",
                format!("--window must be >= 2, got {}", self.window),
            ));
        }
        let mut o = MeasureOptions::new(fps);
        o.window = self.window;
        if let Some(n) = self.max_window {
            if n < self.window {
                return Err(refuse(
                    "max_window",
                    format!(
                        "--max-window must be >= --window ({}), got {n}",
                        self.window
                    ),
                ));
            }
            o.max_window = Some(n);
        }
        o.tolerance = parse_tolerance(&self.tolerance).map_err(|e| refuse("tolerance", e))?;
        o.method = self.method;
        if self.rule != PixelRule::Surface
            && !kinds.iter().any(|k| matches!(k, StickerKind::Color(_)))
        {
            return Err(refuse(
                "rule",
                format!(
                    "--rule {} needs a sticker colour (red, ..., or R,G,B); dark, bright and auto need --rule surface",
                    self.rule.name()
                ),
            ));
        }
        o.stickers.kinds = kinds;
        match self.rule {
            PixelRule::Index => o.stickers.rule = ColorRule::Index { c: self.index_c },
            PixelRule::Chroma => {
                o.stickers.rule = ColorRule::Chroma {
                    tolerance: 0.12,
                    min_sum: 30.0,
                }
            }
            PixelRule::Surface => {}
        }
        if let Some((lo, hi)) = self.radius_px {
            if !(lo > 0.0 && hi >= lo) {
                return Err(refuse(
                    "radius_px",
                    format!("--radius-px {lo}:{hi}: expected 0 < MIN <= MAX"),
                ));
            }
            o.sphere.radius_px = Some((lo, hi));
        }
        o.sphere.method = self.hough;
        o.principal_px = self.principal()?;
        o.estimate_focal = !self.telecentric;
        // Stickers are linked across up to `max_gap_frames` missing frames:
        // of the frames read, so across the ones `every` skips too.
        if self.every == 0 {
            return Err(refuse("every", "--every must be at least 1"));
        }
        o.max_gap_frames = (o.max_gap_frames + 1) * self.every - 1;
        o.crops = self.crops || self.ball_fills_crop;
        o.ball_fills_frame = self.ball_fills_crop;
        if let Some(b) = self.bit_depth {
            if !(8..=16).contains(&b) {
                return Err(refuse(
                    "bit_depth",
                    format!("--bit-depth must be 8 to 16, got {b}"),
                ));
            }
            o.white_level = Some(((1u32 << b) - 1) as u16);
        }
        Ok(o)
    }

    /// The measurement's options ([`Settings::options_with`] the marks
    /// named) with the sticker layout read, when one is given.
    ///
    /// # Errors
    /// A setting refused, or a layout file that cannot be read.
    pub fn options(&self) -> Result<MeasureOptions, PrepareError> {
        let mut o = self.options_with(self.sticker_kinds()?)?;
        let layout_named = self.method == Method::Layout;
        match &self.layout {
            None if layout_named => {
                return Err(refuse(
                    "layout",
                    "--method layout needs --layout FILE.csv, the ball's marker layout",
                )
                .into());
            }
            None if self.max_rpm.is_some() => {
                return Err(refuse("max_rpm", "--max-rpm needs --layout").into());
            }
            None => {}
            Some(path) => {
                let parsed =
                    Layout::from_file(path).map_err(|e| PrepareError::Layout(e.to_string()))?;
                o.layout = Some(parsed.shared());
                if let Some(rpm) = self.max_rpm {
                    if !(rpm.is_finite() && rpm > 0.0) {
                        return Err(
                            refuse("max_rpm", format!("--max-rpm must be > 0, got {rpm}")).into(),
                        );
                    }
                    o.max_speed_rad_s = Some(rpm * std::f64::consts::TAU / 60.0);
                }
            }
        }
        Ok(o)
    }

    /// The frames of `paths` planned with these settings' timing and
    /// selection.
    ///
    /// # Errors
    /// Frames that cannot be planned, or a selection that leaves none.
    pub fn recording(&self, paths: &[PathBuf]) -> Result<Recording, PrepareError> {
        let timing = Timing {
            timestamps: self.timestamps.clone(),
            ns_names: self.ns_names,
        };
        let mut r = Recording::open(paths, self.fps, &timing).map_err(PrepareError::Recording)?;
        r.select(self.start, self.end, self.every)
            .map_err(|e| refuse("start", e))?;
        let cropped = self.crops || self.ball_fills_crop || r.has_origins();
        if cropped && self.principal_px.is_none() && matches!(self.focal(), Ok(Some(_))) {
            r.notes.push(
                "lens: crops through a given focal length, and no --principal-px: the ball is taken \
                 to lie on the lens's axis; say where the axis meets the full frame (--principal-px X,Y, \
                 the sensor's centre for most cameras, with the crops' origins), or the axis may be \
                 off by the ball's angle off it, and |omega| by a few %"
                    .to_string(),
            );
        }
        Ok(r)
    }
}

/// A setting's flag: `max_window` as `max-window`.
fn flag(setting: &str) -> String {
    setting.replace('_', "-")
}

#[cfg(test)]
mod tests {
    use super::{PixelRule, Settings, parse_tolerance};

    #[test]
    fn defaults_are_the_cli_defaults_and_refusals_name_their_setting() {
        let s = Settings::new(1000.0);
        let o = s.options().unwrap();
        assert_eq!((o.window, o.max_window), (5, None));
        let t = o.tolerance.unwrap();
        assert_eq!((t.omega_rel, t.axis_deg), (0.10, 10.0));
        assert!(o.estimate_focal);
        let cases: Vec<(Settings, &str)> = vec![
            (
                Settings {
                    window: 1,
                    ..s.clone()
                },
                "window",
            ),
            (
                Settings {
                    max_window: Some(3),
                    ..s.clone()
                },
                "max_window",
            ),
            (
                Settings {
                    fps: 0.0,
                    ..s.clone()
                },
                "fps",
            ),
            (
                Settings {
                    tolerance: "5".into(),
                    ..s.clone()
                },
                "tolerance",
            ),
            (
                Settings {
                    markers: vec!["teal-ish".into()],
                    ..s.clone()
                },
                "markers",
            ),
            (
                Settings {
                    rule: PixelRule::Index,
                    ..s.clone()
                },
                "rule",
            ),
            (
                Settings {
                    focal_px: Some(-1.0),
                    ..s.clone()
                },
                "focal_px",
            ),
            (
                Settings {
                    lens_mm: Some(50.0),
                    ..s.clone()
                },
                "lens_mm",
            ),
            (
                Settings {
                    principal_px: Some((640.0, 512.0)),
                    ..s.clone()
                },
                "principal_px",
            ),
            (
                Settings {
                    focal_px: Some(1100.0),
                    principal_px: Some((f64::NAN, 512.0)),
                    ..s.clone()
                },
                "principal_px",
            ),
            (
                Settings {
                    every: 0,
                    ..s.clone()
                },
                "every",
            ),
            (
                Settings {
                    bit_depth: Some(20),
                    ..s.clone()
                },
                "bit_depth",
            ),
            (
                Settings {
                    radius_px: Some((9.0, 3.0)),
                    ..s.clone()
                },
                "radius_px",
            ),
            (
                Settings {
                    method: super::Method::Layout,
                    ..s.clone()
                },
                "layout",
            ),
        ];
        for (bad, name) in cases {
            match bad.options() {
                Err(super::PrepareError::Setting(e)) => assert_eq!(e.setting, name, "{e}"),
                other => panic!("{name}: {other:?}"),
            }
        }
    }

    #[test]
    fn focal_from_the_lens_and_pitch() {
        let s = Settings {
            lens_mm: Some(50.0),
            pixel_um: Some(20.0),
            ..Settings::new(300.0)
        };
        assert_eq!(s.focal().unwrap(), Some(2500.0));
        assert_eq!(parse_tolerance("none").unwrap(), None);
        let t = parse_tolerance(" 2% , 3deg").unwrap().unwrap();
        assert_eq!((t.omega_rel, t.axis_deg), (0.02, 3.0));
    }
}

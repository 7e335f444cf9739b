//! The sweep's parameter grid: which rigs to try.
//!
//! Takes a sweep config (TOML; the default is embedded in the binary), gives
//! the list of cells, each one combination of axis angle, speed, sticker
//! count and size, noise, sphere radius and window length. Every cell is
//! run with every method.

use serde::{Deserialize, Serialize};

use crate::measure::Method;

/// List values of a sweep key, written either as a list (`[0, 30, 60]`) or
/// as an inclusive range: `{ from = 0, to = 90, steps = 7 }` (evenly
/// spaced, `steps` values) or `{ from = 4, to = 20, step = 4 }`.
mod values {
    use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};

    struct Floats;

    impl<'de> Visitor<'de> for Floats {
        type Value = Vec<f64>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a list of numbers or a range { from, to, steps | step }")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
            let mut out = Vec::new();
            while let Some(x) = seq.next_element::<f64>()? {
                out.push(x);
            }
            Ok(out)
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<f64>, A::Error> {
            let (mut from, mut to, mut steps, mut step) = (None, None, None, None);
            while let Some(k) = map.next_key::<String>()? {
                match k.as_str() {
                    "from" => from = Some(map.next_value::<f64>()?),
                    "to" => to = Some(map.next_value::<f64>()?),
                    "steps" => steps = Some(map.next_value::<u32>()?),
                    "step" => step = Some(map.next_value::<f64>()?),
                    other => {
                        return Err(de::Error::custom(format!(
                            "unknown range key `{other}` (use from, to, steps or step)"
                        )));
                    }
                }
            }
            let (Some(from), Some(to)) = (from, to) else {
                return Err(de::Error::custom("a range needs both `from` and `to`"));
            };
            range(from, to, steps, step).map_err(de::Error::custom)
        }
    }

    /// Expands an inclusive range.
    pub fn range(
        from: f64,
        to: f64,
        steps: Option<u32>,
        step: Option<f64>,
    ) -> Result<Vec<f64>, String> {
        if !(from.is_finite() && to.is_finite()) {
            return Err(format!("range ends must be finite, got {from} to {to}"));
        }
        match (steps, step) {
            (Some(n), None) => match n {
                0 => Err("steps must be >= 1".into()),
                1 if from != to => Err("steps = 1 needs from = to".into()),
                1 => Ok(vec![from]),
                n if n > 10_000 => Err(format!("steps must be <= 10000, got {n}")),
                n => Ok((0..n)
                    .map(|i| from + (to - from) * i as f64 / (n - 1) as f64)
                    .collect()),
            },
            (None, Some(d)) => {
                if !(d.is_finite() && d > 0.0) || to < from {
                    return Err(format!(
                        "step must be > 0 with to >= from, got {from} to {to} step {d}"
                    ));
                }
                let n = ((to - from) / d + 1e-9).floor() as u64 + 1;
                if n > 10_000 {
                    return Err(format!("the range gives {n} values (at most 10000)"));
                }
                Ok((0..n).map(|i| from + d * i as f64).collect())
            }
            _ => Err("a range needs exactly one of `steps` and `step`".into()),
        }
    }

    pub fn floats<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_any(Floats)
    }

    fn integers<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u64>, D::Error> {
        let v = d.deserialize_any(Floats)?;
        v.iter()
            .map(|&x| {
                if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
                    Ok(x as u64)
                } else {
                    Err(de::Error::custom(format!(
                        "values must be whole numbers >= 0, got {x}"
                    )))
                }
            })
            .collect()
    }

    pub fn counts<'de, D: Deserializer<'de>, T: TryFrom<u64>>(d: D) -> Result<Vec<T>, D::Error> {
        integers(d)?
            .into_iter()
            .map(|x| T::try_from(x).map_err(|_| de::Error::custom(format!("{x} is too large"))))
            .collect()
    }
}

/// The embedded default sweep.
pub const DEFAULT_SWEEP: &str = include_str!("../../scenes/sweeps/default.toml");

/// A sweep config as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Seed of every trial's random orientation and sticker placement.
    pub seed: u64,
    /// Trials per cell.
    pub trials: u32,
    /// Camera frame rate, frames per second.
    pub fps: f64,
    /// Rotation axis angles from the optical axis, degrees (0–90).
    #[serde(deserialize_with = "values::floats")]
    pub polar_deg: Vec<f64>,
    /// Rotation axis azimuths, degrees.
    #[serde(deserialize_with = "values::floats")]
    pub azimuth_deg: Vec<f64>,
    /// Rotation speeds, degrees per frame.
    #[serde(deserialize_with = "values::floats")]
    pub deg_per_frame: Vec<f64>,
    /// Stickers per sphere.
    #[serde(deserialize_with = "values::counts")]
    pub sticker_count: Vec<u32>,
    /// Sticker diameters as a fraction of the sphere diameter.
    #[serde(deserialize_with = "values::floats")]
    pub sticker_size: Vec<f64>,
    /// Read noise σ, 8-bit DN.
    #[serde(deserialize_with = "values::floats")]
    pub noise_dn: Vec<f64>,
    /// Sphere radius in pixels.
    #[serde(deserialize_with = "values::floats")]
    pub radius_px: Vec<f64>,
    /// Window lengths k, frames.
    #[serde(deserialize_with = "values::counts")]
    pub window: Vec<usize>,
    /// Methods: `paper`, `tls`, `rigid`, `auto` (frame-to-frame tracking),
    /// `layout` (absolute orientation against the ball's known layout),
    /// `learned` (the same with a layout learned from a slow take).
    pub methods: Vec<String>,
    /// With `learned`: frames of the slow take the layout is learned from.
    #[serde(default = "default_learn_frames")]
    pub learn_frames: u32,
    /// Frames rendered and measured per trial (default: the longest window
    /// plus one; never fewer). A take of a full turn or more lets the
    /// measurement estimate an unknown lens from the trial's own frames.
    #[serde(default)]
    pub take_frames: Option<u32>,
    /// With `learned`: the slow take's speed, degrees per frame (about the
    /// same axis as the cell's: a spin that decays).
    #[serde(default = "default_learn_speed")]
    pub learn_deg_per_frame: f64,
    /// With `layout`: the top speed the user states (`--max-rpm`), as a
    /// multiple of each cell's true speed. Default 1.25: a rig's top speed
    /// known within 25 %. (Under it the next alias of θ per frame, 360° − θ,
    /// must lie above it: 1.25 bounds θ <= 160° unambiguously.)
    #[serde(default = "default_top_speed")]
    pub layout_top_speed: f64,
    /// Where the trials' stickers are glued: `spread` (default: random but
    /// never closer than 0.6 × the even spacing, as stickers glued with
    /// care are and a layout needs, see `spinbench layout --design`),
    /// `random` (independent: free to touch and overlap, as painted or
    /// sprayed dots may) or `fibonacci`.
    #[serde(default = "default_placement")]
    pub sticker_layout: String,
    /// What trials look like (domain randomisation; default: drawn over
    /// realistic ranges, see [`super::look`]).
    #[serde(default)]
    pub look: super::look::LookRanges,
    /// The error within which an answer counts as correct.
    #[serde(default)]
    pub correct: Tolerance,
}

/// How a sweep measures its trials: with one of the measurement's methods,
/// or (`learned`) with a layout learned first from a slow take of the same
/// ball ([`SweepConfig::learn_frames`] frames at
/// [`SweepConfig::learn_deg_per_frame`]), as a user with a recording that
/// starts slow would (`spinbench layout`, then `measure --layout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SweepMethod {
    /// A measurement method.
    Method(Method),
    /// The layout mode with a learned layout.
    Learned,
}

impl SweepMethod {
    /// Its name in configs and tables.
    pub fn name(&self) -> &'static str {
        match self {
            SweepMethod::Method(m) => m.name(),
            SweepMethod::Learned => "learned",
        }
    }

    /// Whether it measures by tracking stickers from frame to frame (not
    /// against a layout).
    pub fn tracks(&self) -> bool {
        !matches!(
            self,
            SweepMethod::Method(Method::Layout) | SweepMethod::Learned
        )
    }

    /// A sweep method by name.
    pub fn parse(s: &str) -> Option<SweepMethod> {
        match s {
            "learned" => Some(SweepMethod::Learned),
            _ => Method::parse(s).map(SweepMethod::Method),
        }
    }
}

/// A sweep method is the measurement method it measures with.
impl PartialEq<Method> for SweepMethod {
    fn eq(&self, m: &Method) -> bool {
        *self == SweepMethod::Method(*m)
    }
}

fn default_placement() -> String {
    "spread".into()
}

/// 30 frames at 10°/frame: a slow take that turns the ball 290° (what
/// `spinbench layout` learns within 0.3° rms from).
pub(crate) fn default_learn_frames() -> u32 {
    30
}

pub(crate) fn default_learn_speed() -> f64 {
    10.0
}

fn default_top_speed() -> f64 {
    1.25
}

pub use crate::measure::Tolerance;

/// One combination of parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Index in the grid (stable for a given config).
    pub index: usize,
    /// The scene group: cells that differ only in noise and window share
    /// their trials' scenes (seeds, looks, traced radiance): each trial is
    /// traced once and exposed at every noise level, and each window
    /// measures the first frames of it. The comparison across noise and
    /// window is then paired, and the sweep traces a quarter as much.
    pub scene: usize,
    /// Axis angle from the optical axis, degrees.
    pub polar_deg: f64,
    /// Axis azimuth, degrees.
    pub azimuth_deg: f64,
    /// Speed, degrees per frame.
    pub deg_per_frame: f64,
    /// Stickers per sphere.
    pub sticker_count: u32,
    /// Sticker diameter / sphere diameter.
    pub sticker_size: f64,
    /// Read noise σ, 8-bit DN.
    pub noise_dn: f64,
    /// Sphere radius, pixels.
    pub radius_px: f64,
    /// Window length, frames.
    pub window: usize,
}

impl SweepConfig {
    /// Parses a config.
    ///
    /// # Errors
    /// A message naming the bad key.
    pub fn from_toml(text: &str) -> Result<SweepConfig, String> {
        let c: SweepConfig = toml::from_str(text).map_err(|e| e.to_string())?;
        c.validate()?;
        Ok(c)
    }

    fn validate(&self) -> Result<(), String> {
        let nonempty = |k: &str, n: usize| {
            if n == 0 {
                Err(format!("{k} must list at least one value"))
            } else {
                Ok(())
            }
        };
        nonempty("polar_deg", self.polar_deg.len())?;
        nonempty("azimuth_deg", self.azimuth_deg.len())?;
        nonempty("deg_per_frame", self.deg_per_frame.len())?;
        nonempty("sticker_count", self.sticker_count.len())?;
        nonempty("sticker_size", self.sticker_size.len())?;
        nonempty("noise_dn", self.noise_dn.len())?;
        nonempty("radius_px", self.radius_px.len())?;
        nonempty("window", self.window.len())?;
        nonempty("methods", self.methods.len())?;
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(format!("fps must be > 0, got {}", self.fps));
        }
        if self.trials == 0 {
            return Err("trials must be >= 1".into());
        }
        for m in &self.methods {
            SweepMethod::parse(m).ok_or_else(|| format!("methods: unknown method \"{m}\""))?;
        }
        if !["random", "spread", "fibonacci"].contains(&self.sticker_layout.as_str()) {
            return Err(format!(
                "sticker_layout must be \"random\", \"spread\" or \"fibonacci\", got \"{}\"",
                self.sticker_layout
            ));
        }
        if !(self.layout_top_speed.is_finite() && self.layout_top_speed >= 1.0) {
            return Err(format!(
                "layout_top_speed must be >= 1 (a top speed at or above the truth), got {}",
                self.layout_top_speed
            ));
        }
        if !(5..=200).contains(&self.learn_frames) {
            return Err(format!(
                "learn_frames must be in 5..=200, got {}",
                self.learn_frames
            ));
        }
        // (Tracking links stickers up to about 20-40°/frame; past that a
        // slow take is not slow.)
        if !(self.learn_deg_per_frame > 0.0 && self.learn_deg_per_frame <= 30.0) {
            return Err(format!(
                "learn_deg_per_frame must be in (0, 30], got {}",
                self.learn_deg_per_frame
            ));
        }
        if let Some(p) = self.polar_deg.iter().find(|p| !(0.0..=180.0).contains(*p)) {
            return Err(format!("polar_deg must be in 0..=180, got {p}"));
        }
        if let Some(s) = self.sticker_size.iter().find(|s| !(*s > &0.0 && *s < &1.0)) {
            return Err(format!("sticker_size must be in (0, 1), got {s}"));
        }
        if let Some(r) = self
            .radius_px
            .iter()
            .find(|r| !(**r >= 8.0 && **r <= 400.0))
        {
            return Err(format!("radius_px must be in 8..=400, got {r}"));
        }
        self.look.check()?;
        if let Some(w) = self.window.iter().find(|w| **w < 2 || **w > 50) {
            return Err(format!("window must be in 2..=50, got {w}"));
        }
        if let Some(n) = self
            .noise_dn
            .iter()
            .find(|n| !(**n >= 0.0 && n.is_finite()))
        {
            return Err(format!("noise_dn must be >= 0, got {n}"));
        }
        Ok(())
    }

    /// The methods, parsed.
    pub fn methods(&self) -> Vec<SweepMethod> {
        self.methods
            .iter()
            .filter_map(|m| SweepMethod::parse(m))
            .collect()
    }

    /// Every cell, in a fixed order: noise and window vary fastest, so the
    /// cells that share their trials' scenes (see [`Cell::scene`]) are
    /// consecutive.
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        let mut scene = 0;
        for &polar_deg in &self.polar_deg {
            for &azimuth_deg in &self.azimuth_deg {
                for &deg_per_frame in &self.deg_per_frame {
                    for &sticker_count in &self.sticker_count {
                        for &sticker_size in &self.sticker_size {
                            for &radius_px in &self.radius_px {
                                for &noise_dn in &self.noise_dn {
                                    for &window in &self.window {
                                        out.push(Cell {
                                            index: out.len(),
                                            scene,
                                            polar_deg,
                                            azimuth_deg,
                                            deg_per_frame,
                                            sticker_count,
                                            sticker_size,
                                            noise_dn,
                                            radius_px,
                                            window,
                                        });
                                    }
                                }
                                scene += 1;
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// The longest window of the config: every trial renders that many
    /// frames plus one, and shorter windows measure their first frames.
    pub(crate) fn max_window(&self) -> usize {
        self.window.iter().copied().max().unwrap_or(1)
    }

    /// Frames per trial: [`take_frames`](Self::take_frames), at least the
    /// longest window plus one.
    pub(crate) fn trial_frames(&self) -> u32 {
        let least = self.max_window() as u32 + 1;
        self.take_frames.map_or(least, |f| f.max(least))
    }
}

#[cfg(test)]
mod tests {
    use super::{DEFAULT_SWEEP, SweepConfig};

    #[test]
    fn default_config_parses_and_is_large_enough() {
        let c = SweepConfig::from_toml(DEFAULT_SWEEP).unwrap();
        assert!(c.cells().len() >= 1000, "{} cells", c.cells().len());
        assert!(c.trials >= 20);
        assert_eq!(c.cells()[7].index, 7);
    }

    #[test]
    fn bad_values_name_their_key() {
        let bad = DEFAULT_SWEEP.replace("methods = [", "methods = [\"magic\", ");
        assert!(SweepConfig::from_toml(&bad).unwrap_err().contains("magic"));
        for (from, to, key) in [
            (
                "polar_deg = [0, 30, 45, 60, 85]",
                "polar_deg = { from = 0 }",
                "polar_deg",
            ),
            ("window = [3, 5]", "window = [3.5]", "window"),
            (
                "sticker_count = [4, 10, 20]",
                "sticker_count = { from = 4, to = 20, steps = 3, step = 2 }",
                "sticker_count",
            ),
            (
                "noise_dn = [2, 6]",
                "noise_dn = { from = 0, to = 6, sep = 1 }",
                "noise_dn",
            ),
        ] {
            assert!(DEFAULT_SWEEP.contains(from), "{from}");
            let e = SweepConfig::from_toml(&DEFAULT_SWEEP.replace(from, to)).unwrap_err();
            assert!(e.contains(key), "{to}: {e}");
        }
    }

    #[test]
    fn ranges_expand_inclusively() {
        let text = DEFAULT_SWEEP
            .replace(
                "polar_deg = [0, 30, 45, 60, 85]",
                "polar_deg = { from = 0, to = 90, steps = 7 }",
            )
            .replace(
                "sticker_count = [4, 10, 20]",
                "sticker_count = { from = 4, to = 20, step = 8 }",
            )
            .replace(
                "noise_dn = [2, 6]",
                "noise_dn = { from = 0.5, to = 1.0, step = 0.25 }",
            );
        let c = SweepConfig::from_toml(&text).unwrap();
        assert_eq!(c.polar_deg, vec![0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0]);
        assert_eq!(c.sticker_count, vec![4, 12, 20]);
        assert_eq!(c.noise_dn, vec![0.5, 0.75, 1.0]);
        // Written back (sweep.toml in the output folder), ranges are lists.
        let back = toml::to_string(&c).unwrap();
        assert_eq!(SweepConfig::from_toml(&back).unwrap(), c);
    }
}

//! The sweep's parameter grid: which rigs to try.
//!
//! Takes a sweep config (TOML; the default is embedded in the binary), gives
//! the list of cells, each one combination of axis angle, speed, sticker
//! count and size, noise, sphere radius and window length. Every cell is
//! run with every method.

use serde::{Deserialize, Serialize};

use crate::measure::Method;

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
    pub polar_deg: Vec<f64>,
    /// Rotation axis azimuths, degrees.
    pub azimuth_deg: Vec<f64>,
    /// Rotation speeds, degrees per frame.
    pub deg_per_frame: Vec<f64>,
    /// Stickers per sphere.
    pub sticker_count: Vec<u32>,
    /// Sticker diameters as a fraction of the sphere diameter.
    pub sticker_size: Vec<f64>,
    /// Read noise σ, 8-bit DN.
    pub noise_dn: Vec<f64>,
    /// Sphere radius in pixels.
    pub radius_px: Vec<f64>,
    /// Window lengths k, frames.
    pub window: Vec<usize>,
    /// Methods: `paper`, `tls`, `rigid`, `auto`.
    pub methods: Vec<String>,
}

/// One combination of parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Index in the grid (stable for a given config).
    pub index: usize,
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

/// CSV columns describing a cell.
pub const CELL_COLUMNS: &str = "cell,polar_deg,azimuth_deg,deg_per_frame,omega_rad_s,sticker_count,sticker_size,noise_dn,radius_px,window";

impl Cell {
    /// The cell's columns (see [`CELL_COLUMNS`]); `fps` converts speed to rad/s.
    pub fn csv(&self, fps: f64) -> String {
        format!(
            "{},{},{},{},{:.6},{},{},{},{},{}",
            self.index,
            self.polar_deg,
            self.azimuth_deg,
            self.deg_per_frame,
            self.deg_per_frame.to_radians() * fps,
            self.sticker_count,
            self.sticker_size,
            self.noise_dn,
            self.radius_px,
            self.window
        )
    }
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
            Method::parse(m).ok_or_else(|| format!("methods: unknown method \"{m}\""))?;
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
    pub fn methods(&self) -> Vec<Method> {
        self.methods
            .iter()
            .filter_map(|m| Method::parse(m))
            .collect()
    }

    /// Every cell, in a fixed order.
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for &polar_deg in &self.polar_deg {
            for &azimuth_deg in &self.azimuth_deg {
                for &deg_per_frame in &self.deg_per_frame {
                    for &sticker_count in &self.sticker_count {
                        for &sticker_size in &self.sticker_size {
                            for &noise_dn in &self.noise_dn {
                                for &radius_px in &self.radius_px {
                                    for &window in &self.window {
                                        out.push(Cell {
                                            index: out.len(),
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
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}

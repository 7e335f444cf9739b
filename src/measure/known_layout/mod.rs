//! Fast spin from a known sticker layout (our addition; beyond Lin & Yang,
//! whose frame-to-frame method stops where stickers move about as far per
//! frame as they are apart).
//!
//! Takes a layout file (the body-frame directions of a ball's stickers,
//! `marker,x,y,z[,diameter_deg][,color]`) and, per frame, the directions
//! of the whole stickers seen on the sphere; gives each frame's absolute
//! orientation ([`orient()`]: matched without known correspondences, refined
//! by Kabsch), and a window's ω from its orientations through aliasing
//! ([`spin()`]: the relative rotations unwrapped, aliases chosen by a stated
//! top speed and by uneven frame times).

pub mod learn;
pub mod orient;
pub mod refine;
pub mod spin;
pub mod symmetry;

use std::sync::Arc;

use glam::DVec3;

pub use orient::{Orientation, orient, orient_among, orient_near};
pub use spin::{SpinError, spin};

/// The whole stickers seen on one sphere in one frame, with the ids of the
/// tracks that link them between frames (see
/// [`MeasureOptions::sightings`](crate::measure::MeasureOptions::sightings)).
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    /// Frame number.
    pub frame: u32,
    /// Sphere id.
    pub sphere: usize,
    /// Frame time, s.
    pub time_s: f64,
    /// (track id, camera-frame unit direction from the sphere's centre).
    pub stickers: Vec<(usize, DVec3)>,
}

pub use crate::layout_file::LayoutSticker;

/// A ball's sticker layout with its pair angles, ready for matching.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The rows as read.
    pub stickers: Vec<LayoutSticker>,
    /// Unit directions, body frame.
    pub dirs: Vec<DVec3>,
    /// Every pair's angle (rad) with its two stickers, sorted by angle.
    pub pairs: Vec<(f64, usize, usize)>,
}

impl Layout {
    /// A layout from body-frame directions (normalised).
    ///
    /// # Errors
    /// A message for fewer than 3 stickers or a zero or non-finite direction.
    pub fn new(stickers: Vec<LayoutSticker>) -> Result<Layout, String> {
        if stickers.len() < 3 {
            return Err(format!(
                "a layout needs at least 3 markers, got {}",
                stickers.len()
            ));
        }
        let mut dirs = Vec::with_capacity(stickers.len());
        for m in &stickers {
            let d = DVec3::new(m.x, m.y, m.z);
            if !d.is_finite() || d.length() < 1e-9 {
                return Err(format!(
                    "marker {}: direction ({}, {}, {}) is not a direction",
                    m.sticker, m.x, m.y, m.z
                ));
            }
            dirs.push(d.normalize());
        }
        let mut pairs = Vec::new();
        for i in 0..dirs.len() {
            for k in i + 1..dirs.len() {
                pairs.push((dirs[i].dot(dirs[k]).clamp(-1.0, 1.0).acos(), i, k));
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Layout {
            stickers,
            dirs,
            pairs,
        })
    }

    /// A layout of bare directions (stickers numbered in order, no size or
    /// colour).
    ///
    /// # Errors
    /// See [`Layout::new`].
    pub fn from_dirs(dirs: &[DVec3]) -> Result<Layout, String> {
        Layout::new(
            dirs.iter()
                .enumerate()
                .map(|(i, d)| LayoutSticker {
                    sticker: i,
                    x: d.x,
                    y: d.y,
                    z: d.z,
                    diameter_deg: None,
                    color: None,
                })
                .collect(),
        )
    }

    /// Reads a layout CSV.
    ///
    /// # Errors
    /// A message naming the line that does not parse, or see [`Layout::new`].
    pub fn from_csv(text: &str) -> Result<Layout, String> {
        Layout::new(crate::layout_file::from_csv(text)?)
    }

    /// Reads a layout CSV file.
    ///
    /// # Errors
    /// A message naming the file: it cannot be read, a line does not
    /// parse, or see [`Layout::new`].
    pub fn from_file(path: &std::path::Path) -> Result<Layout, String> {
        std::fs::read_to_string(path)
            .map_err(|e| e.to_string())
            .and_then(|t| Layout::from_csv(&t))
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The layout as CSV text.
    pub fn to_csv(&self) -> String {
        crate::layout_file::to_csv(&self.stickers)
    }

    /// The smallest angle between two stickers, rad.
    pub fn min_separation(&self) -> f64 {
        self.pairs
            .first()
            .map(|p| p.0)
            .unwrap_or(std::f64::consts::PI)
    }

    /// Shared, for [`crate::measure::MeasureOptions::layout`].
    pub fn shared(self) -> Arc<Layout> {
        Arc::new(self)
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::Layout;

    #[test]
    fn layout_files_round_trip_and_bad_ones_are_refused() {
        let text = "marker,x,y,z,diameter_deg,color\n0,1,0,0,10,red\n1,0,2,0,,\n2,0,0,1,,\n";
        let l = Layout::from_csv(text).unwrap();
        assert_eq!(l.dirs[1], DVec3::Y);
        assert_eq!(l.pairs.len(), 3);
        assert!((l.min_separation() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(Layout::from_csv(&l.to_csv()).unwrap().stickers, l.stickers);
        assert!(Layout::from_csv("marker,x,y,z\n0,1,0,0\n1,0,1,0\n").is_err());
        assert!(Layout::from_csv("marker,x,y,z\n0,1,0,0\n1,0,1,0\n2,0,0,0\n").is_err());
        assert!(Layout::from_csv("marker,x,y,z\n0,1,0,zero\n").is_err());
    }
}

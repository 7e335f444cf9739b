//! Finding each sphere in a frame: known spheres tracked from their last
//! circle, full detection when one is lost (or every `redetect_every`
//! frames), new spheres taken in.

use std::collections::VecDeque;

use glam::DVec2;

use super::{FrameObs, Measurer, SphereState};
use crate::measure::image::{Image, Luma};
use crate::measure::sphere::{self, Circle, SphereError};
use crate::stats::middle;

/// Each sphere's circle this frame, when found: (circle, its free-fit radius).
type Found = Vec<Option<(Circle, f64)>>;

/// Why nothing was found: the best support reached and the best candidate
/// refused.
type NotFound = (f64, Option<Box<sphere::Refused>>);

impl Measurer {
    /// Tracks known spheres, runs full detection when needed, and records
    /// each sphere's circle for this frame in its pending state. Returns the
    /// best support reached when nothing at all was found.
    pub(super) fn locate(
        &mut self,
        image: &Image,
        index: u32,
        time_s: f64,
    ) -> Result<(), NotFound> {
        let filled = self.opts.ball_fills_frame.then(|| self.fill_frame(image));
        let mut tracked = filled.clone().unwrap_or_else(|| self.track_known(image));
        let need_full = filled.is_none()
            && (self.spheres.is_empty()
                || tracked.iter().any(Option::is_none)
                || self
                    .frames_seen
                    .is_multiple_of(self.opts.redetect_every.max(1)));
        let (best_support, refused) = if need_full {
            self.detect_all(image, &mut tracked)
        } else {
            (0.0, None)
        };
        for (s, c) in self.spheres.iter_mut().zip(tracked) {
            let circle = match c {
                Some((c, free)) => {
                    s.radii.push_back(free);
                    while s.radii.len() > 2 * self.opts.window {
                        s.radii.pop_front();
                    }
                    if s.missing == 0 && !s.history.is_empty() {
                        s.velocity = c.center - s.last.center;
                    }
                    s.last = c;
                    s.missing = 0;
                    Ok(c)
                }
                None => {
                    s.missing += 1;
                    Err(best_support)
                }
            };
            s.history.push_back(FrameObs {
                index,
                time_s,
                circle,
                blobs: Vec::new(),
                largest_blob: 0,
                ambiguous: 0,
                no_markers: false,
                orientation: None,
                refused: if circle.is_err() {
                    refused.clone()
                } else {
                    None
                },
            });
            while s.history.len() > self.opts.longest_window() {
                s.history.pop_front();
            }
        }
        // Forget spheres lost for a whole window.
        let window = self.opts.window as u32;
        self.spheres.retain(|s| s.missing <= window);
        if self.spheres.is_empty() {
            Err((best_support, refused))
        } else {
            Ok(())
        }
    }

    /// A new sphere seen as `c`, with the next id.
    fn add_sphere(&mut self, c: Circle) {
        self.spheres.push(SphereState {
            id: self.next_id,
            last: c,
            velocity: DVec2::ZERO,
            history: VecDeque::new(),
            omega: None,
            next_track: 0,
            missing: 0,
            model: None,
            radii: VecDeque::new(),
        });
        self.next_id += 1;
    }

    /// With [`MeasureOptions::ball_fills_frame`](crate::measure::MeasureOptions::ball_fills_frame):
    /// the one sphere is the circle inscribed in the frame (a ball
    /// detector's crop), whatever its limb shows.
    fn fill_frame(&mut self, image: &Image) -> Found {
        let (w, h) = image.dims();
        let c = Circle {
            center: DVec2::new((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0),
            radius: 0.5 * w.min(h) as f64,
            support: 1.0,
            rms: 0.0,
            edge_sigma: 0.0,
            elongation: 0.0,
            axes: None,
        };
        if self.spheres.is_empty() {
            self.add_sphere(c);
        }
        // The limb where the crop shows it (the corners, a side the ball
        // does not reach): fitted from the inscribed circle, kept when it
        // stays near it (a ball detector's crop is centred on the ball
        // within a few pixels).
        let fitted = sphere::track(image, &c, &self.opts.sphere)
            .filter(|f| (f.center - c.center).length() < 0.15 * c.radius)
            .filter(|f| (f.radius / c.radius - 1.0).abs() < 0.15);
        let c = fitted.unwrap_or(c);
        vec![Some((c, c.radius))]
    }

    /// Each known sphere tracked from its last circle moved by its velocity
    /// (sized by the median of its latest free-fit radii: a frame whose fit
    /// a sticker at the limb pulled does not shift the size of the next).
    fn track_known(&self, image: &Image) -> Found {
        self.spheres
            .iter()
            .map(|s| {
                let predicted = Circle {
                    center: s.last.center + s.velocity,
                    ..s.last
                };
                let size = middle(&mut s.radii.iter().copied().collect::<Vec<f64>>());
                sphere::track_sized(image, &predicted, size, &self.opts.sphere)
            })
            .collect()
    }

    /// Full detection: a circle near a known sphere's prediction fills it
    /// where tracking lost it; any other is a new sphere. Returns why
    /// nothing was found, if so.
    fn detect_all(&mut self, image: &Image, tracked: &mut Found) -> NotFound {
        let found = match sphere::detect(image, &self.opts.sphere) {
            Ok(found) => found,
            Err(SphereError::NotFound {
                best_support, best, ..
            }) => return (best_support, best),
            Err(_) => return (0.0, None),
        };
        for c in found {
            // Same sphere as a known one (tracked or lost)?
            let near = self.spheres.iter().position(|s| {
                (s.last.center + s.velocity - c.center).length() < 0.5 * s.last.radius
            });
            match near {
                Some(k) if tracked[k].is_none() => tracked[k] = Some((c, c.radius)),
                Some(_) => {}
                None => {
                    self.add_sphere(c);
                    tracked.push(Some((c, c.radius)));
                }
            }
        }
        (0.0, None)
    }
}

//! Finding each sphere in a frame: known spheres tracked from their last
//! circle, full detection when one is lost (or every `redetect_every`
//! frames), new spheres taken in.

use std::collections::VecDeque;

use glam::DVec2;

use super::{FrameObs, Measurer, SphereState};
use crate::measure::image::{self, Image, Luma, Plane};
use crate::measure::sphere::{self, Circle, SphereError};
use crate::stats::middle;

/// Full detections between searches of the frame's chroma (see
/// `detect_all`).
const CHROMA_EVERY: u32 = 4;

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
        // The frame's chroma, made when a sphere was found in it (or when
        // luminance finds none).
        let mut chroma = self
            .spheres
            .iter()
            .any(|s| s.chroma)
            .then(|| image::chroma(image));
        let mut tracked = filled
            .clone()
            .unwrap_or_else(|| self.track_known(image, chroma.as_ref()));
        let need_full = filled.is_none()
            && (self.spheres.is_empty()
                || tracked.iter().any(Option::is_none)
                || self
                    .frames_seen
                    .is_multiple_of(self.opts.redetect_every.max(1)));
        let (best_support, refused) = if need_full {
            self.detect_all(image, &mut tracked, &mut chroma)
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
    fn add_sphere(&mut self, c: Circle, chroma: bool) {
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
            chroma,
        });
        self.next_id += 1;
    }

    /// With [`MeasureOptions::ball_fills_frame`](crate::measure::MeasureOptions::ball_fills_frame):
    /// the one sphere is the circle inscribed in the frame (a ball
    /// detector's crop), whatever its limb shows.
    fn fill_frame(&mut self, image: &Image) -> Found {
        let (w, h) = image.dims();
        let c = Circle::given(
            DVec2::new((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0),
            0.5 * w.min(h) as f64,
        );
        if self.spheres.is_empty() {
            self.add_sphere(c, false);
        }
        // The limb where the crop shows it (the corners, a side the ball
        // does not reach): fitted from the inscribed circle, kept when it
        // stays near it (a ball detector's crop is centred on the ball
        // within a few pixels).
        let fitted = sphere::fit_in_crop(image, &c, &self.opts.sphere)
            .filter(|f| (f.center - c.center).length() < 0.15 * c.radius)
            .filter(|f| (f.radius / c.radius - 1.0).abs() < 0.15);
        let c = fitted.unwrap_or(c);
        vec![Some((c, c.radius))]
    }

    /// Each known sphere tracked from its last circle moved by its velocity
    /// (sized by the median of its latest free-fit radii: a frame whose fit
    /// a sticker at the limb pulled does not shift the size of the next).
    fn track_known(&self, image: &Image, chroma: Option<&Plane>) -> Found {
        self.spheres
            .iter()
            .map(|s| {
                let predicted = Circle {
                    center: s.last.center + s.velocity,
                    ..s.last
                };
                let size = middle(&mut s.radii.iter().copied().collect::<Vec<f64>>());
                match chroma.filter(|_| s.chroma) {
                    Some(plane) => sphere::track_sized(plane, &predicted, size, &self.opts.sphere),
                    None => sphere::track_sized(image, &predicted, size, &self.opts.sphere),
                }
            })
            .collect()
    }

    /// Full detection: a circle near a known sphere's prediction fills it
    /// where tracking lost it; any other is a new sphere. Returns why
    /// nothing was found, if so.
    ///
    /// In a colour frame the chroma is searched too (a coloured bead as
    /// bright as a grey wall shows no limb in luminance): a sphere found
    /// only there is taken in and tracked in chroma from then on, and what
    /// luminance found on it (its dark marks) is dropped.
    fn detect_all(
        &mut self,
        image: &Image,
        tracked: &mut Found,
        chroma: &mut Option<Plane>,
    ) -> NotFound {
        let luma = sphere::detect(image, &self.opts.sphere);
        // The chroma is searched at the first full detection and every
        // fourth after (a coloured bead that enters is found within 4
        // redetections, 100 frames by default), and whenever luminance
        // finds nothing: searching it at every one cost a single bead's
        // stream about 10 % of its time (criterion, 640 x 480).
        self.full_detections += 1;
        let due = (self.full_detections - 1).is_multiple_of(CHROMA_EVERY) || luma.is_err();
        let in_chroma = if due && image::has_colour(image) {
            let plane = chroma.get_or_insert_with(|| image::chroma(image));
            sphere::detect(plane, &self.opts.sphere).unwrap_or_default()
        } else {
            Vec::new()
        };
        let luma = match luma {
            Ok(found) => found,
            Err(SphereError::NotFound {
                best_support, best, ..
            }) if in_chroma.is_empty() => return (best_support, best),
            Err(SphereError::NotFound { .. }) => Vec::new(),
            Err(_) => return (0.0, None),
        };
        let found = merge_chroma(luma, in_chroma);
        for (c, in_chroma) in found {
            // Same sphere as a known one (tracked or lost)?
            let near = self.spheres.iter().position(|s| {
                (s.last.center + s.velocity - c.center).length() < 0.5 * s.last.radius
            });
            match near {
                Some(k) if tracked[k].is_none() => tracked[k] = Some((c, c.radius)),
                Some(_) => {}
                None => {
                    self.add_sphere(c, in_chroma);
                    tracked.push(Some((c, c.radius)));
                }
            }
        }
        (0.0, None)
    }
}

/// The spheres of a frame from its luminance and its chroma, each with
/// whether it came from the chroma. A chroma circle is taken only where
/// every luminance circle it overlaps is a mark on it (less than half its
/// radius, centred within its limb and half the mark's radius): elsewhere
/// luminance saw a sphere there (the same one, or the chroma circle is a
/// coloured mark on it) and is kept. The marks on a chroma sphere are not
/// spheres (dark stickers on a coloured bead are circles in luminance).
fn merge_chroma(luma: Vec<Circle>, chroma: Vec<Circle>) -> Vec<(Circle, bool)> {
    let overlap = |a: &Circle, b: &Circle| (a.center - b.center).length() < a.radius + b.radius;
    let on = |small: &Circle, big: &Circle| {
        small.radius < 0.5 * big.radius
            && (small.center - big.center).length() < big.radius + 0.5 * small.radius
    };
    let new: Vec<Circle> = chroma
        .into_iter()
        .filter(|c| luma.iter().all(|l| !overlap(c, l) || on(l, c)))
        .collect();
    let kept: Vec<(Circle, bool)> = luma
        .into_iter()
        .filter(|l| !new.iter().any(|c| on(l, c)))
        .map(|l| (l, false))
        .collect();
    kept.into_iter()
        .chain(new.into_iter().map(|c| (c, true)))
        .collect()
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::{Circle, merge_chroma};

    fn circle(x: f64, y: f64, r: f64) -> Circle {
        Circle::given(DVec2::new(x, y), r)
    }

    #[test]
    fn chroma_adds_a_bead_luminance_missed_and_drops_the_marks_found_on_it() {
        // Luminance saw two dark marks of a coloured bead (one cut by its
        // limb) and another bead; the chroma saw the coloured bead, the other
        // bead again (slightly off) and a coloured mark on it.
        let luma = vec![
            circle(100.0, 100.0, 6.0),
            circle(100.0, 139.0, 8.0),
            circle(300.0, 100.0, 40.0),
        ];
        let chroma = vec![
            circle(100.0, 110.0, 40.0),
            circle(302.0, 101.0, 38.0),
            circle(310.0, 90.0, 7.0),
        ];
        let merged = merge_chroma(luma, chroma);
        let got: Vec<(f64, f64, bool)> = merged
            .iter()
            .map(|(c, ch)| (c.center.x, c.radius, *ch))
            .collect();
        assert_eq!(got, vec![(300.0, 40.0, false), (100.0, 40.0, true)]);
        // Without a chroma circle luminance's stand as they are.
        assert_eq!(merge_chroma(vec![circle(1.0, 1.0, 9.0)], vec![]).len(), 1);
    }
}

//! One sphere in one frame: its marks segmented, lifted onto the sphere and
//! linked to the previous frame's (or oriented against the layout).

use glam::{DQuat, DVec3};

use super::{FrameObs, Measurer, OrientationRow, SphereState};
use crate::measure::image::Image;
use crate::measure::known_layout::orient;
use crate::measure::lift::{self, Lifter, SphereLift};
use crate::measure::sphere::Circle;
use crate::measure::stickers::{self, Blob};
use crate::measure::{MeasureOptions, estimate, link, recurrence, sphere};
use crate::stats::middle;

/// The previous observation's stickers: (track id, direction, class).
type Previous = Vec<(usize, DVec3, u8)>;

/// What observing one sphere in one frame gives beyond its own state:
/// merged into the measurer in sphere order, so that the result does not
/// depend on which thread observed which sphere.
#[derive(Default)]
pub(super) struct Observed {
    /// Its sticker classes, the frame they were learned.
    learned: Option<(usize, String)>,
    /// Stickers found (when it has a surface model or a fixed rule).
    blobs: Option<usize>,
    /// Its whole stickers (with `opts.sightings`).
    sighting: Option<crate::measure::known_layout::Sighting>,
    /// Its orientation against the layout (with one).
    orientation: Option<OrientationRow>,
}

impl Measurer {
    /// Observes every sphere in this frame (in parallel when there are
    /// several: each sphere's segmentation, lift and links are its own),
    /// then merges what they found in sphere order.
    pub(super) fn observe_all(&mut self, image: &Image, index: u32, lifter: &Lifter) {
        use rayon::prelude::{IntoParallelRefMutIterator, ParallelIterator};
        let opts = &self.opts;
        let mut seen: Vec<Vec<recurrence::Appearance>> = (self.spheres.iter())
            .map(|s| std::mem::take(self.appearances.entry(s.id).or_default()))
            .collect();
        let mut work: Vec<(&mut SphereState, &mut Vec<recurrence::Appearance>)> =
            self.spheres.iter_mut().zip(seen.iter_mut()).collect();
        let one = |(st, seen): &mut (&mut SphereState, &mut Vec<recurrence::Appearance>)| {
            observe(st, seen, opts, image, index, lifter)
        };
        // (Below a few spheres the threads cost more than they save.)
        let observed: Vec<Observed> = if work.len() >= PARALLEL_SPHERES {
            work.par_iter_mut().map(one).collect()
        } else {
            work.iter_mut().map(one).collect()
        };
        for (s, seen) in self.spheres.iter().zip(seen) {
            self.appearances.insert(s.id, seen);
        }
        for o in observed {
            self.learned.extend(o.learned);
            if let Some(n) = o.blobs {
                let (lo, hi) = self.blob_range.unwrap_or((usize::MAX, 0));
                self.blob_range = Some((lo.min(n), hi.max(n)));
            }
            self.sightings.extend(o.sighting);
            self.orientations.extend(o.orientation);
        }
    }
}

/// Fewest spheres in view for them to be observed on several threads.
pub(super) const PARALLEL_SPHERES: usize = 4;

/// Segments sphere `st`'s stickers in this frame and links them to the
/// previous frame's; keeps its first frames' appearance in `seen` (for the
/// turns).
fn observe(
    st: &mut SphereState,
    seen: &mut Vec<recurrence::Appearance>,
    opts: &MeasureOptions,
    image: &Image,
    index: u32,
    lifter: &Lifter,
) -> Observed {
    let mut out = Observed::default();
    let Some(cur) = st.history.back() else {
        return out;
    };
    let Ok(circle) = cur.circle else { return out };
    debug_assert_eq!(cur.index, index);
    let lift = lift_for(image, &circle, lifter, opts);

    // The surface model is learned once per sphere, on the first frame
    // where a sticker class is found (the fixed-colour rules need none).
    let surface_rule = opts.stickers.rule == stickers::ColorRule::Surface;
    if st.model.is_none() && surface_rule {
        st.model = stickers::learn(image, &circle, &lift, &opts.stickers)
            .filter(|m| !m.classes.is_empty());
        out.learned = st.model.as_ref().map(|m| (st.id, m.describe()));
    }
    let mut all =
        stickers::stickers_lifted(image, &circle, &lift, st.model.as_ref(), &opts.stickers);
    let circle = match uncovered(st, image, &circle, &all, opts) {
        Some(refit) => {
            let to = lift_for(image, &refit, lifter, opts);
            all.iter_mut().for_each(|b| b.relift(&lift, &to));
            refit
        }
        None => circle,
    };
    let no_markers = surface_rule && st.model.is_none();
    if !no_markers {
        out.blobs = Some(all.len());
    }
    let (ids, ambiguous) = link(st, &all, opts);
    let Some(cur) = st.history.back_mut() else {
        return out;
    };
    cur.largest_blob = all.iter().map(|b| b.area_px).max().unwrap_or(0);
    cur.no_markers = no_markers;
    cur.blobs = ids.into_iter().zip(all).collect();
    cur.ambiguous = ambiguous;
    let usable = |cur: &FrameObs| -> Vec<(usize, DVec3)> {
        (cur.blobs.iter())
            .filter(|(_, b)| b.usable())
            .map(|(id, b)| (*id, b.surface_dir))
            .collect()
    };
    if seen.len() < super::RECURRENCE_FRAMES
        && let Some(values) = recurrence::appearance(image, &circle)
    {
        seen.push(recurrence::Appearance {
            index,
            time_s: cur.time_s,
            values,
            marks: usable(cur),
        });
    }
    if opts.sightings {
        out.sighting = Some(crate::measure::known_layout::Sighting {
            frame: index,
            sphere: st.id,
            time_s: cur.time_s,
            stickers: usable(cur),
        });
    }
    if let Some(layout) = &opts.layout {
        out.orientation = orient_against(st, layout, index, opts);
    }
    out
}

/// Sphere `st`'s latest frame oriented against `layout`, from its whole
/// stickers and the orientation its previous frames predict.
fn orient_against(
    st: &mut SphereState,
    layout: &crate::measure::known_layout::Layout,
    index: u32,
    opts: &MeasureOptions,
) -> Option<OrientationRow> {
    let time_s = st.history.back()?.time_s;
    let before = st.history.iter().take(st.history.len().saturating_sub(1));
    let prior = prior_orientations(before, index, opts.max_gap_frames);
    let predicted = orient::carried(&prior, time_s);
    let cur = st.history.back_mut()?;
    let orientation = estimate::frame_orientation(cur, layout, predicted);
    cur.orientation = orientation.clone();
    Some(OrientationRow {
        frame: index,
        sphere: st.id,
        time_s,
        orientation,
        seen: cur.blobs.iter().filter(|(_, b)| b.usable()).count(),
    })
}

/// The two latest oriented observations of `before` (in frame order, all
/// before frame `index`), as (time s, camera_from_body), when each is at
/// most `max_gap` frames (plus one) before the next.
pub(super) fn prior_orientations<'a>(
    before: impl DoubleEndedIterator<Item = &'a FrameObs>,
    index: u32,
    max_gap: u32,
) -> Vec<(f64, DQuat)> {
    let mut out = Vec::new();
    let mut next = index;
    for o in before.rev() {
        if o.index >= next || next - o.index > 1 + max_gap {
            break;
        }
        let Some(q) = o.orientation.as_ref().map(|x| x.camera_from_body) else {
            break;
        };
        out.push((o.time_s, q));
        next = o.index;
        if out.len() == 2 {
            break;
        }
    }
    out.reverse();
    out
}

/// Sphere `st`'s circle this frame refitted without the limb rays that
/// cross its marks `all` ([`sphere::refit_uncovered`]), and recorded as
/// its circle, when the refit takes. Not in the chroma plane (whose marks
/// are not those the luminance misreads) nor where the ball fills the
/// frame (its circle is the crop's). Measured on the small-bead map's
/// best rig at r 20 px (2700 trials, `small_beads.toml` at seeds 12-14,
/// 12 deg/frame, 20 stickers of 0.15 D): 83.5 -> 84.5 % within 2 % and
/// 2 deg (r 15 px: 65.5 -> 66.4 %), for 12 % more of the measurer's
/// instructions on the pipeline bench's partly seen, marked bead (a read
/// of the covered rays alone in each frame with marks on its limb, and a
/// precise pass more where they read it inside). The marks near the limb
/// count as well as those cut by it (with the cut ones alone 85.4 %
/// against 86.3 %, measured before the refit was kept to partly seen
/// limbs and to rays read inside).
fn uncovered(
    st: &mut SphereState,
    image: &Image,
    circle: &Circle,
    all: &[stickers::Blob],
    opts: &MeasureOptions,
) -> Option<Circle> {
    if st.chroma || opts.ball_fills_frame {
        return None;
    }
    let covered: Vec<sphere::CoveredArc> = all.iter().filter_map(|b| b.limb_arc).collect();
    if covered.is_empty() {
        return None;
    }
    let held = middle(&mut st.radii.iter().copied().collect::<Vec<f64>>());
    let (refit, free) = sphere::refit_uncovered(image, circle, held, &covered, &opts.sphere)?;
    // The refit replaces the tracked circle where it was kept: the frame's
    // observation, the circle the next frame is tracked from and the
    // radius the next frames hold. The velocity stays the tracked
    // circles' (moved by the refit too, the rig above read 0.6 points
    // fewer).
    let cur = st.history.back_mut()?;
    cur.circle = Ok(refit);
    st.last = refit;
    if let Some(r) = st.radii.back_mut() {
        *r = free;
    }
    Some(refit)
}

/// The lift for this frame: with pinhole intrinsics from a cone fitted to
/// the limb rays (a circle is not a perspective outline, least of all part
/// of one cut by the frame edge); else from the circle. (In a crop the
/// ball fills, the limb the crop shows: its edges continued, see
/// `sphere::fit_in_crop`.)
fn lift_for(image: &Image, circle: &Circle, lifter: &Lifter, opts: &MeasureOptions) -> SphereLift {
    let pinhole = matches!(lifter, Lifter::Pinhole(_));
    let limb = |i: &Image| match opts.ball_fills_frame {
        true => sphere::limb_points_in_crop(i, circle, &opts.sphere),
        false => sphere::limb_points(i, circle, &opts.sphere),
    };
    pinhole
        .then(|| limb(image))
        .flatten()
        .and_then(|limb| lift::fit_cone_to_limb(lifter, circle, &limb))
        .and_then(|cone| lifter.for_cone(&cone))
        .unwrap_or_else(|| lifter.for_circle(circle))
}

/// Track ids for this frame's stickers `all` (sphere `st`'s latest
/// observation): linked to the previous observation's when it is at most
/// `max_gap_frames` frames before (a dropped frame), the rotation predicted
/// over the real interval; new ids otherwise. Also the ambiguous links.
fn link(st: &mut SphereState, all: &[Blob], opts: &MeasureOptions) -> (Vec<usize>, usize) {
    let n = st.history.len();
    let cur = &st.history[n - 1];
    let (index, cur_time) = (cur.index, cur.time_s);
    let mut dt = 0.0;
    let prev: Option<Previous> = if n >= 2 {
        let p = &st.history[n - 2];
        dt = cur_time - p.time_s;
        let near = p.index < index && index - p.index <= 1 + opts.max_gap_frames;
        (near && p.circle.is_ok() && dt > 0.0).then(|| {
            p.blobs
                .iter()
                .map(|(id, b)| (*id, b.surface_dir, b.class))
                .collect()
        })
    } else {
        None
    };
    let mut fresh = || {
        st.next_track += 1;
        st.next_track - 1
    };
    let Some(prev) = prev else {
        return ((0..all.len()).map(|_| fresh()).collect(), 0);
    };
    let dirs: Vec<DVec3> = all.iter().map(|b| b.surface_dir).collect();
    let classes: Vec<u8> = all.iter().map(|b| b.class).collect();
    let rotation = st
        .omega
        .map(|w| DQuat::from_scaled_axis(w * dt))
        .unwrap_or(DQuat::IDENTITY);
    let pdirs: Vec<DVec3> = prev.iter().map(|(_, d, _)| *d).collect();
    let pclasses: Vec<u8> = prev.iter().map(|(_, _, c)| *c).collect();
    let links = link::link(
        (&pdirs, &pclasses),
        (&dirs, &classes),
        rotation,
        &opts.track,
    );
    let ids = links
        .from
        .iter()
        .map(|f| match f {
            Some(i) => prev[*i].0,
            None => fresh(),
        })
        .collect();
    (ids, links.ambiguous)
}

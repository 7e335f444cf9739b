//! A ball's sticker layout learned from a recording of it (our addition):
//! from frames slow enough for frame-to-frame tracking, the tracked whole
//! stickers are carried into one body frame and averaged.
//!
//! 1. Chain: the rotation between consecutive frames from the stickers
//!    tracked in both (Kabsch); the body frame is the camera frame of the
//!    first frame.
//! 2. Alternate until still: each track's body direction is the mean of its
//!    sightings carried back by their frames' orientations, and each frame's
//!    orientation is the Kabsch rotation of the body directions onto its
//!    sightings (a small bundle adjustment on the sphere).
//! 3. Close loops: a sticker that leaves the view and comes back is a new
//!    track; two tracks never seen in the same frame whose body directions
//!    lie closer than half the closest pair seen together (the layout's own
//!    spacing, measured from the data) are one sticker. Merge, then step 2
//!    again, which spreads the drift of the chain over the loop.
//! 4. Sightings off their sticker by more than 4 × the rms misfit (at least
//!    1°) are dropped once (a tracker swap, a merged blob); stickers seen in
//!    fewer than 3 frames are left out.

use glam::{DMat3, DQuat, DVec3};

use crate::measure::estimators::kabsch;

use super::{Layout, Sighting};

/// A learned layout and how well the recording fixed it.
#[derive(Debug, Clone)]
pub struct Learned {
    /// The layout, in the body frame of the first oriented frame (the
    /// camera's axes at that frame).
    pub layout: Layout,
    /// Frames seen on each sticker, in layout order.
    pub sightings_per_sticker: Vec<usize>,
    /// RMS angle between a sighting and its sticker's learned direction,
    /// rad: the scatter of the centroids plus what the fit left.
    pub rms_rad: f64,
    /// Frames that saw at least 2 of the learned stickers, of those given.
    pub frames_used: usize,
    /// Frames given.
    pub frames: usize,
    /// Tracks joined into another when the sticker came back into view.
    pub merged: usize,
    /// The per-frame orientations (`camera_from_body`), for the frames used.
    pub orientations: Vec<(u32, DQuat)>,
}

/// Fewest sightings for a sticker to enter the layout.
const MIN_SIGHTINGS: usize = 3;

/// Learns the layout of one sphere from its sightings (in frame order; pass
/// one sphere's rows of [`Measurer::take_sightings`]).
///
/// # Errors
/// A message when fewer than 3 stickers were seen in at least 3 frames each,
/// the frames could not be chained (fewer than 2 stickers tracked from one
/// frame to the next throughout), or the sightings scatter about their
/// stickers by more than half the layout's matching tolerance (the tracker
/// confused stickers).
///
/// [`Measurer::take_sightings`]: crate::measure::Measurer::take_sightings
pub fn learn(sightings: &[Sighting]) -> Result<Learned, String> {
    if sightings.iter().all(|s| s.stickers.is_empty()) {
        return Err("no whole marker was seen in any frame".into());
    }
    let mut obs = Observations::new(sightings);
    let (mut rot, linked) = chain(sightings);
    if linked < 2 {
        return Err("fewer than 2 markers were tracked between any two frames: \
                    the frames are too fast or too sparse to learn a layout from"
            .into());
    }
    let mut dirs = adjust(&obs, &mut rot);
    let mut merged = 0;
    for _ in 0..8 {
        let n = obs.merge(&dirs);
        if n == 0 {
            break;
        }
        merged += n;
        dirs = adjust(&obs, &mut rot);
    }
    let rms = obs.rms(&dirs, &rot);
    let limit = (4.0 * rms).max(1f64.to_radians());
    if obs.drop_outliers(&dirs, &rot, limit) > 0 {
        dirs = adjust(&obs, &mut rot);
    }
    let learned = finish(&obs, &dirs, &rot, sightings, merged)?;
    // A layout whose sightings scatter by more than half the tolerance it
    // will be matched with cannot orient a frame later: the tracker linked
    // different stickers (frames too fast), or the blobs are not stickers.
    let tol = super::orient::tolerance(&learned.layout);
    if learned.rms_rad > 0.5 * tol {
        return Err(format!(
            "the sightings scatter {:.1} deg about their markers, more than half the {:.1} deg \
             matching tolerance: the markers were not tracked from frame to frame (too fast?); \
             learn from slower frames",
            learned.rms_rad.to_degrees(),
            tol.to_degrees()
        ));
    }
    Ok(learned)
}

/// The sphere a slow take is of: the one seen with the most whole stickers.
#[derive(Debug, Clone, PartialEq)]
pub struct MostSeen {
    /// Its id.
    pub sphere: usize,
    /// Its sightings.
    pub sightings: Vec<Sighting>,
    /// How many spheres were seen in all.
    pub spheres: usize,
}

/// The sphere seen with the most whole stickers (the ball a slow take is
/// of); `None` if no sphere was.
pub fn most_seen(sightings: Vec<Sighting>) -> Option<MostSeen> {
    let mut per_sphere: std::collections::BTreeMap<usize, Vec<Sighting>> = Default::default();
    for s in sightings {
        per_sphere.entry(s.sphere).or_default().push(s);
    }
    let spheres = per_sphere.len();
    let seen = |v: &Vec<Sighting>| v.iter().map(|s| s.stickers.len()).sum::<usize>();
    let (&sphere, _) = per_sphere.iter().max_by_key(|(_, v)| seen(v))?;
    let sightings = per_sphere.remove(&sphere)?;
    Some(MostSeen {
        sphere,
        sightings,
        spheres,
    })
}

/// How well a learned layout recovers a known one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    /// Learned stickers on known ones.
    pub matched: usize,
    /// Their rms angle from the known ones, rad.
    pub rms_rad: f64,
}

/// How well `learned` recovers `truth` (both any body frame), under the
/// rotation carrying `truth` onto `learned` as [`orient`](super::orient())
/// finds it; `None` when no rotation matches at least half of them.
pub fn recovery(learned: &Layout, truth: &Layout) -> Option<Recovery> {
    let fit = super::orient(&learned.dirs, truth)?;
    Some(Recovery {
        matched: fit.matched,
        rms_rad: fit.rms_rad,
    })
}

/// Every sighting as (frame slot, sticker label, direction); labels start as
/// track ids (made dense) and are merged by loop closure.
struct Observations {
    /// (frame slot, label, camera-frame direction).
    rows: Vec<(usize, usize, DVec3)>,
    /// Number of labels (tracks).
    tracks: usize,
    /// Label of each track after merging (union-find parent).
    parent: Vec<usize>,
    /// Frames.
    frames: usize,
}

impl Observations {
    fn new(sightings: &[Sighting]) -> Observations {
        // Tracks seen in at least 2 frames (a blob seen once links nothing).
        let mut all: Vec<usize> = sightings
            .iter()
            .flat_map(|s| s.stickers.iter().map(|m| m.0))
            .collect();
        all.sort_unstable();
        let mut ids: Vec<usize> = all
            .chunk_by(|a, b| a == b)
            .filter(|c| c.len() >= 2)
            .map(|c| c[0])
            .collect();
        ids.dedup();
        let rows = sightings
            .iter()
            .enumerate()
            .flat_map(|(f, s)| {
                let ids = &ids;
                s.stickers.iter().filter_map(move |(t, d)| {
                    let label = ids.binary_search(t).ok()?;
                    Some((f, label, d.normalize_or_zero()))
                })
            })
            .filter(|r| r.2 != DVec3::ZERO)
            .collect();
        Observations {
            rows,
            tracks: ids.len(),
            parent: (0..ids.len()).collect(),
            frames: sightings.len(),
        }
    }

    fn root(&self, mut t: usize) -> usize {
        while self.parent[t] != t {
            t = self.parent[t];
        }
        t
    }

    /// Joins tracks that are one sticker seen again (step 3); returns how
    /// many were joined.
    fn merge(&mut self, dirs: &[Option<DVec3>]) -> usize {
        // Which sticker labels share a frame.
        let mut per_frame: Vec<Vec<usize>> = vec![Vec::new(); self.frames];
        for &(f, t, _) in &self.rows {
            per_frame[f].push(self.root(t));
        }
        let n = self.tracks;
        let mut together = vec![false; n * n];
        for labels in &per_frame {
            for &a in labels {
                for &b in labels {
                    together[a * n + b] = true;
                }
            }
        }
        let roots: Vec<usize> = (0..n).filter(|&t| self.root(t) == t).collect();
        let dir = |t: usize| dirs[t];
        // The layout's spacing as the data shows it: the closest pair of
        // stickers seen in one frame.
        let mut spacing = f64::INFINITY;
        let mut cands = Vec::new();
        for (i, &a) in roots.iter().enumerate() {
            for &b in &roots[i + 1..] {
                let (Some(da), Some(db)) = (dir(a), dir(b)) else {
                    continue;
                };
                let angle = da.angle_between(db);
                if together[a * n + b] {
                    spacing = spacing.min(angle);
                } else {
                    cands.push((angle, a, b));
                }
            }
        }
        if !spacing.is_finite() {
            return 0;
        }
        cands.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut joined = 0;
        for (angle, a, b) in cands {
            if angle >= 0.5 * spacing {
                break;
            }
            let (ra, rb) = (self.root(a), self.root(b));
            if ra == rb || together[ra * n + rb] {
                continue;
            }
            self.parent[rb] = ra;
            // What `rb` was seen with, `ra` now is.
            for c in 0..n {
                if together[rb * n + c] {
                    together[ra * n + c] = true;
                    together[c * n + ra] = true;
                }
            }
            joined += 1;
        }
        joined
    }

    /// Rows with their merged labels.
    fn labelled(&self) -> impl Iterator<Item = (usize, usize, DVec3)> + '_ {
        self.rows.iter().map(|&(f, t, d)| (f, self.root(t), d))
    }

    fn rms(&self, dirs: &[Option<DVec3>], rot: &[Option<DMat3>]) -> f64 {
        let (mut ss, mut n) = (0.0, 0usize);
        for (f, t, d) in self.labelled() {
            if let (Some(r), Some(m)) = (rot[f], dirs[t]) {
                ss += (r * m).angle_between(d).powi(2);
                n += 1;
            }
        }
        if n == 0 { 0.0 } else { (ss / n as f64).sqrt() }
    }

    /// Drops sightings off their sticker by more than `limit`; returns how
    /// many.
    fn drop_outliers(
        &mut self,
        dirs: &[Option<DVec3>],
        rot: &[Option<DMat3>],
        limit: f64,
    ) -> usize {
        let before = self.rows.len();
        let parent = self.parent.clone();
        let root = |mut t: usize| {
            while parent[t] != t {
                t = parent[t];
            }
            t
        };
        self.rows
            .retain(|&(f, t, d)| match (rot[f], dirs[root(t)]) {
                (Some(r), Some(m)) => (r * m).angle_between(d) <= limit,
                _ => true,
            });
        before - self.rows.len()
    }
}

/// Step 1: each frame's orientation in turn, against the body directions
/// of its tracks seen in earlier frames (Kabsch on 2 or more; with one, the
/// predicted orientation turned by the least rotation that puts it on its
/// sighting; with none, the prediction), the prediction being the previous
/// frame's turn repeated. `None` before the first frame with stickers. Also
/// gives the number of frames with 2 or more tracks seen before.
fn chain(sightings: &[Sighting]) -> (Vec<Option<DMat3>>, usize) {
    let mut linked = 0;
    let mut out: Vec<Option<DMat3>> = vec![None; sightings.len()];
    let mut body: std::collections::HashMap<usize, DVec3> = Default::default();
    let mut last: Option<DMat3> = None;
    let mut step = DMat3::IDENTITY;
    for (i, s) in sightings.iter().enumerate() {
        let pairs: Vec<(DVec3, DVec3)> = s
            .stickers
            .iter()
            .filter_map(|(t, d)| Some((body.get(t)?.normalize(), *d)))
            .collect();
        let predicted = last.map(|l| step * l);
        linked += usize::from(pairs.len() >= 2);
        let rot = match (pairs.as_slice(), predicted) {
            (p, _) if p.len() >= 2 => kabsch(p).map(|(m, _)| m).or(predicted),
            ([(b, d)], Some(pr)) => {
                Some(DMat3::from_quat(DQuat::from_rotation_arc(pr * *b, *d)) * pr)
            }
            (_, Some(pr)) => Some(pr),
            (_, None) if !s.stickers.is_empty() => Some(DMat3::IDENTITY),
            _ => None,
        };
        let Some(rot) = rot else { continue };
        for (t, d) in &s.stickers {
            *body.entry(*t).or_insert(DVec3::ZERO) += rot.transpose() * *d;
        }
        if let Some(l) = last {
            step = rot * l.transpose();
        }
        last = Some(rot);
        out[i] = Some(rot);
    }
    (out, linked)
}

/// Step 2: alternates sticker directions and frame orientations until the
/// orientations move by less than 1e-9 rad; returns each label's body
/// direction (`None` for merged-away labels and unseen ones). Frames with
/// fewer than 2 stickers keep no orientation.
fn adjust(obs: &Observations, rot: &mut [Option<DMat3>]) -> Vec<Option<DVec3>> {
    let mut dirs = vec![None; obs.tracks];
    for _ in 0..50 {
        let mut sum = vec![DVec3::ZERO; obs.tracks];
        for (f, t, d) in obs.labelled() {
            if let Some(r) = rot[f] {
                sum[t] += r.transpose() * d;
            }
        }
        dirs = sum
            .iter()
            .map(|s| (s.length() > 1e-9).then(|| s.normalize()))
            .collect();
        let mut pairs: Vec<Vec<(DVec3, DVec3)>> = vec![Vec::new(); rot.len()];
        for (f, t, d) in obs.labelled() {
            if let Some(m) = dirs[t] {
                pairs[f].push((m, d));
            }
        }
        let mut moved: f64 = 0.0;
        for (r, p) in rot.iter_mut().zip(&pairs) {
            // (One sticker: the least turn that puts it on its sighting.)
            let new = match (p.as_slice(), *r) {
                (p, _) if p.len() >= 2 => kabsch(p).map(|(m, _)| m).or(*r),
                ([(m, d)], Some(r)) => {
                    Some(DMat3::from_quat(DQuat::from_rotation_arc(r * *m, *d)) * r)
                }
                _ => *r,
            };
            moved = moved.max(match (*r, new) {
                (Some(a), Some(b)) => DQuat::from_mat3(&a).angle_between(DQuat::from_mat3(&b)),
                (None, None) => 0.0,
                _ => 1.0,
            });
            *r = new;
        }
        if moved < 1e-9 {
            break;
        }
    }
    dirs
}

/// Step 4 and the result: the body frame moved to the first oriented
/// frame's camera frame, stickers with at least [`MIN_SIGHTINGS`].
fn finish(
    obs: &Observations,
    dirs: &[Option<DVec3>],
    rot: &[Option<DMat3>],
    sightings: &[Sighting],
    merged: usize,
) -> Result<Learned, String> {
    let Some(anchor) = rot.iter().flatten().next().copied() else {
        return Err("no frame could be oriented".into());
    };
    let mut count = vec![0usize; obs.tracks];
    for (f, t, _) in obs.labelled() {
        if rot[f].is_some() {
            count[t] += 1;
        }
    }
    let keep: Vec<(usize, DVec3)> = (0..obs.tracks)
        .filter(|&t| count[t] >= MIN_SIGHTINGS)
        .filter_map(|t| Some((t, anchor * dirs[t]?)))
        .collect();
    if keep.len() < 3 {
        return Err(format!(
            "only {} markers were seen whole in at least {MIN_SIGHTINGS} frames (need 3)",
            keep.len()
        ));
    }
    let dirs_kept: Vec<DVec3> = keep.iter().map(|(_, d)| *d).collect();
    let layout = Layout::from_dirs(&dirs_kept)?;
    let kept: Vec<Option<DVec3>> = dirs
        .iter()
        .enumerate()
        .map(|(t, d)| d.filter(|_| count[t] >= MIN_SIGHTINGS))
        .collect();
    let orientations = rot
        .iter()
        .zip(sightings)
        .filter_map(|(r, s)| Some((s.frame, DQuat::from_mat3(&((*r)? * anchor.transpose())))))
        .collect();
    Ok(Learned {
        sightings_per_sticker: keep.iter().map(|(t, _)| count[*t]).collect(),
        rms_rad: obs.rms(&kept, rot),
        frames_used: {
            let mut n = vec![0usize; rot.len()];
            for (f, t, _) in obs.labelled() {
                n[f] += usize::from(count[t] >= MIN_SIGHTINGS);
            }
            n.iter().filter(|&&k| k >= 2).count()
        },
        frames: sightings.len(),
        merged,
        orientations,
        layout,
    })
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};
    use rand::{Rng, SeedableRng};

    use crate::measure::known_layout::Sighting;

    use super::learn;

    /// Sightings of `layout` spinning at `step` rad/frame about `axis`,
    /// stickers within 65° of the view direction (+z), centroids scattered by
    /// `noise` rad, track ids as a tracker would give them (new id when a
    /// sticker comes back into view).
    fn sightings(dirs: &[DVec3], axis: DVec3, step: f64, frames: u32, noise: f64) -> Vec<Sighting> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut track = vec![None; dirs.len()];
        let mut next = 0;
        (0..frames)
            .map(|i| {
                let q = DQuat::from_axis_angle(axis.normalize(), step * i as f64);
                let mut stickers = Vec::new();
                for (k, d) in dirs.iter().enumerate() {
                    let c = q * *d;
                    if c.z < 65f64.to_radians().cos() {
                        track[k] = None;
                        continue;
                    }
                    let id = *track[k].get_or_insert_with(|| {
                        next += 1;
                        next - 1
                    });
                    let jitter = DVec3::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    ) * noise;
                    stickers.push((id, (c + jitter).normalize()));
                }
                Sighting {
                    frame: i,
                    sphere: 0,
                    time_s: i as f64,
                    stickers,
                }
            })
            .collect()
    }

    fn random_dirs(n: usize, seed: u64) -> Vec<DVec3> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut out: Vec<DVec3> = Vec::new();
        while out.len() < n {
            let d = DVec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            if d.length() > 1.0 || d.length() < 0.1 {
                continue;
            }
            let d = d.normalize();
            if out.iter().all(|o| o.angle_between(d) > 25f64.to_radians()) {
                out.push(d);
            }
        }
        out
    }

    #[test]
    fn a_spinning_layout_is_learned_with_its_loops_closed() {
        let truth = random_dirs(14, 3);
        // 12 deg/frame for 40 frames: 480 deg, every sticker comes back.
        let s = sightings(
            &truth,
            DVec3::new(0.3, 1.0, 0.2),
            12f64.to_radians(),
            40,
            0.004,
        );
        let l = learn(&s).unwrap();
        assert!(l.merged > 0, "loops closed");
        // Each learned sticker on one true one (the body frame is the first
        // frame's camera frame, where the truth is `truth` itself).
        let mut worst: f64 = 0.0;
        for d in &l.layout.dirs {
            let near = truth
                .iter()
                .map(|t| t.angle_between(*d))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(near);
        }
        assert!(
            worst.to_degrees() < 0.5,
            "worst marker {:.2} deg off",
            worst.to_degrees()
        );
        // Stickers never seen (the axis leaves a cap unseen) are absent, none twice.
        assert!(l.layout.dirs.len() <= truth.len());
        assert!(l.layout.min_separation() > 20f64.to_radians());
        assert!(l.layout.dirs.len() >= 10, "{} markers", l.layout.dirs.len());
    }

    #[test]
    fn too_few_stickers_or_no_chain_is_a_message() {
        assert!(learn(&[]).is_err());
        let truth = random_dirs(14, 4);
        // 90 deg/frame: no sticker tracked twice (each frame's ids new).
        let mut s = sightings(&truth, DVec3::Y, 90f64.to_radians(), 10, 0.0);
        for (i, x) in s.iter_mut().enumerate() {
            for m in &mut x.stickers {
                m.0 += 100 * i;
            }
        }
        let e = learn(&s).unwrap_err();
        assert!(e.contains("too fast"), "{e}");
    }
}

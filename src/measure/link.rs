//! Linking stickers across frames into tracks.
//!
//! Takes one sphere's stickers in the previous and the current frame (unit
//! directions, camera frame) and a predicted rotation between them, gives
//! each current sticker a track id: the id of the previous sticker it
//! continues, or a new one. Matching is by angle on the sphere within a
//! gate, closest pairs first. A previous sticker with two current candidates
//! of similar angle (second within `ambiguity_ratio` of the first) is an
//! ambiguous match: rather than guess, neither continues its track, and the
//! ambiguity is counted. Tracks start and end freely (stickers cross the
//! limb).

use glam::{DQuat, DVec3};

use crate::geom::angle_between;

/// Options of track linking.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackOptions {
    /// Largest angle on the sphere between a predicted and an observed
    /// sticker that can be one sticker, rad. Default 0.5 (≈ 29°).
    pub gate_rad: f64,
    /// A match is ambiguous when the second-best candidate is within this
    /// factor of the best. Default 1.6.
    pub ambiguity_ratio: f64,
    /// A window whose ambiguous links exceed this fraction of the links
    /// attempted fails as aliased tracking. Default 0.25.
    pub max_ambiguous_fraction: f64,
    /// A window whose stickers sit farther than this from the fitted
    /// rotation (RMS arc on the unit sphere, i.e. sphere radii) fails as
    /// aliased tracking: its links join different stickers. Default 0.05
    /// (measured: ≤ 0.005 on the example scenes, ≤ 0.032 at 0.5°/frame and
    /// noise 3 DN on 40 px spheres, 0.07–0.3 when tracking aliases).
    pub max_misfit: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            gate_rad: 0.5,
            ambiguity_ratio: 1.6,
            max_ambiguous_fraction: 0.25,
            max_misfit: 0.05,
        }
    }
}

/// Result of linking one frame to the previous.
#[derive(Debug, Clone, PartialEq)]
pub struct Links {
    /// For each current sticker, the index of the previous sticker it
    /// continues, if any.
    pub from: Vec<Option<usize>>,
    /// Previous stickers left unlinked because their match was ambiguous.
    pub ambiguous: usize,
}

/// Links `current` to `previous` stickers (directions and sticker classes)
/// given the predicted rotation `current ≈ rotation · previous`; only
/// stickers of one class can be one sticker.
pub(crate) fn link(
    (previous, prev_class): (&[DVec3], &[u8]),
    (current, cur_class): (&[DVec3], &[u8]),
    rotation: DQuat,
    opts: &TrackOptions,
) -> Links {
    let predicted: Vec<DVec3> = previous.iter().map(|p| rotation * *p).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    let mut ambiguous_prev = vec![false; previous.len()];
    for (i, p) in predicted.iter().enumerate() {
        let mut d: Vec<(f64, usize)> = current
            .iter()
            .enumerate()
            .filter(|(j, _)| prev_class.get(i) == cur_class.get(*j))
            .map(|(j, c)| (angle_between(*p, *c), j))
            .filter(|(a, _)| *a <= opts.gate_rad)
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        if d.len() >= 2 && d[1].0 < opts.ambiguity_ratio * d[0].0.max(0.02) {
            ambiguous_prev[i] = true;
            continue;
        }
        if let Some(&(a, j)) = d.first() {
            pairs.push((a, i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut from = vec![None; current.len()];
    let mut used = vec![false; previous.len()];
    for (_, i, j) in pairs {
        if !used[i] && from[j].is_none() {
            used[i] = true;
            from[j] = Some(i);
        }
    }
    Links {
        from,
        ambiguous: ambiguous_prev.iter().filter(|&&a| a).count(),
    }
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::{TrackOptions, link};

    #[test]
    fn links_follow_the_predicted_rotation() {
        let prev = vec![DVec3::X, DVec3::Y, DVec3::Z];
        let rot = DQuat::from_rotation_z(0.2);
        let cur: Vec<DVec3> = vec![rot * DVec3::Z, rot * DVec3::X];
        let l = link(
            (&prev, &[0; 3]),
            (&cur, &[0; 2]),
            rot,
            &TrackOptions::default(),
        );
        assert_eq!(l.from, vec![Some(2), Some(0)]);
        assert_eq!(l.ambiguous, 0);
    }

    #[test]
    fn two_equidistant_candidates_are_ambiguous() {
        let prev = vec![DVec3::Z];
        let cur = vec![
            DQuat::from_rotation_x(0.2) * DVec3::Z,
            DQuat::from_rotation_x(-0.22) * DVec3::Z,
        ];
        let l = link(
            (&prev, &[0]),
            (&cur, &[0; 2]),
            DQuat::IDENTITY,
            &TrackOptions::default(),
        );
        assert_eq!(l.from, vec![None, None]);
        assert_eq!(l.ambiguous, 1);
    }
}

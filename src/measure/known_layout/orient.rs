//! One frame's orientation from the stickers seen and the layout, without
//! known correspondences: hypotheses from a pair of seen stickers whose
//! angle matches a pair of the layout (the two-vector construction),
//! scored by how many seen stickers land on a layout sticker, the best
//! refined by Kabsch (the least-squares rotation) on its matches.

use glam::{DMat3, DQuat, DVec3};

use super::Layout;

/// A frame's orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct Orientation {
    /// Rotation taking body-frame vectors to camera-frame ones.
    pub camera_from_body: DQuat,
    /// RMS angle between the matched seen stickers and their layout
    /// stickers, rad.
    pub rms_rad: f64,
    /// Seen stickers matched to the layout.
    pub matched: usize,
    /// Seen stickers.
    pub seen: usize,
    /// Other hypotheses as good (same number matched) at least 5° away: a
    /// symmetry of the layout seen from here.
    pub rivals: usize,
    /// The rivals refined as the best was (at most [`MAX_ALTERNATIVES`]):
    /// `camera_from_body` of each other orientation that matches as many
    /// stickers. A window's spin fit keeps the candidates that chain.
    pub alternatives: Vec<DQuat>,
}

/// How far from the view centre a layout sticker must be seen, degrees: a
/// hypothesis that turns a sticker this far into the visible face (where
/// foreshortening is at most 1 / cos 50° ≈ 1.6, well inside the 70°
/// limit of whole stickers) and finds nothing there is contradicted by the
/// plain surface. Three seen stickers fit a wrong triple of a layout of
/// 10-30 evenly spread stickers often: on the fast-spin sweep at 120°/frame
/// frames matched on 3 were 80-165° off in about one of three windows that
/// answered wrong.
pub const MUST_SEE_DEG: f64 = 50.0;

/// The most rival orientations kept per frame (a layout with a 3-fold
/// symmetry seen along its axis shows 2; more is a view too sparse to use).
pub const MAX_ALTERNATIVES: usize = 3;

/// The matching tolerance for `layout`: 4° (a sticker's seen centre is off
/// its true direction by up to about 1.5° near the 70° view limit, where
/// foreshortening biases the centroid), at most a quarter of the closest
/// pair's angle (so that one seen sticker cannot match two).
pub fn tolerance(layout: &Layout) -> f64 {
    (4f64.to_radians()).min(0.25 * layout.min_separation())
}

/// The rotation taking `(a, b)` (body) onto the directions of `(p, q)`
/// (camera): `a` exactly onto `p`, the plane of `a, b` onto that of `p, q`.
pub(super) fn two_vector(a: DVec3, b: DVec3, p: DVec3, q: DVec3) -> Option<DMat3> {
    let basis = |u: DVec3, v: DVec3| -> Option<DMat3> {
        let n = u.cross(v);
        (n.length() > 1e-6).then(|| {
            let n = n.normalize();
            DMat3::from_cols(u, n, u.cross(n))
        })
    };
    Some(basis(p, q)? * basis(a, b)?.transpose())
}

/// A scored hypothesis: (stickers matched, sum of squared angles, rotation).
type Hypothesis = (usize, f64, DMat3);

/// (seen sticker, layout sticker, angle between them, rad).
pub(super) type Match = (usize, usize, f64);

/// Matches each seen sticker to its nearest layout sticker under `rot`
/// within `tol` (one-to-one, nearest first): (seen, layout, angle).
pub(super) fn matches(rot: &DMat3, seen: &[DVec3], layout: &[DVec3], tol: f64) -> Vec<Match> {
    let cos_tol = tol.cos();
    let moved: Vec<DVec3> = layout.iter().map(|l| *rot * *l).collect();
    let mut cands: Vec<Match> = Vec::new();
    for (j, s) in seen.iter().enumerate() {
        let best = moved
            .iter()
            .enumerate()
            .map(|(i, m)| (i, m.dot(*s)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, c)) = best
            && c >= cos_tol
        {
            cands.push((j, i, c.clamp(-1.0, 1.0).acos()));
        }
    }
    cands.sort_by(|a, b| a.2.total_cmp(&b.2));
    let mut used = vec![false; layout.len()];
    cands.retain(|&(_, i, _)| !std::mem::replace(&mut used[i], true));
    cands
}

/// The orientation of a ball whose whole stickers are seen along `seen`
/// (camera frame, unit, from the sphere's centre), or `None` when fewer
/// than 3 are seen or no hypothesis matches at least 3 and half of them.
pub fn orient(seen: &[DVec3], layout: &Layout) -> Option<Orientation> {
    orient_among(seen, &[], layout)
}

/// [`orient`] with the directions of the blobs seen that are not whole
/// stickers (`others`: merged, cut by the limb): a hypothesis that puts a
/// sticker in plain view is contradicted unless a whole sticker or one of
/// these lies there ([`MUST_SEE_DEG`]).
pub fn orient_among(seen: &[DVec3], others: &[DVec3], layout: &Layout) -> Option<Orientation> {
    let m = seen.len();
    if m < 3 {
        return None;
    }
    let tol = tolerance(layout);
    // Anchor pairs from the stickers nearest the view centre (the camera's
    // +z), whose seen centres are the most accurate.
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| seen[b].z.total_cmp(&seen[a].z));
    let front = &order[..m.min(4)];
    let mut anchors = Vec::new();
    for (x, &a) in front.iter().enumerate() {
        for &b in &front[x + 1..] {
            let ang = seen[a].dot(seen[b]).clamp(-1.0, 1.0).acos();
            if ang > 2.0 * tol {
                anchors.push((a, b, ang));
            }
        }
    }
    let near = nearness(layout, tol);
    let (best, tops) = search(seen, others, &near, layout, &anchors, tol);
    let (score, _, rot) = best?;
    if score < 3 || 2 * score < m {
        return None;
    }
    let (rot, ms) = refine(rot, seen, layout, tol)?;
    let rms = (ms.iter().map(|x| x.2 * x.2).sum::<f64>() / ms.len().max(1) as f64).sqrt();
    let q = DQuat::from_mat3(&rot).normalize();
    let distinct = rivals_of(q, score, &tops);
    let alternatives = distinct
        .iter()
        .take(MAX_ALTERNATIVES)
        .filter_map(|r| {
            let (r, rms) = refine(DMat3::from_quat(*r), seen, layout, tol)?;
            (rms.len() >= ms.len()).then(|| DQuat::from_mat3(&r).normalize())
        })
        .filter(|r| r.angle_between(q) > 5f64.to_radians())
        .collect();
    Some(Orientation {
        camera_from_body: q,
        rms_rad: rms,
        matched: ms.len(),
        seen: m,
        rivals: distinct.len(),
        alternatives,
    })
}

/// The orientation near `predicted` (`camera_from_body`, say the previous
/// frame's carried on by the spin): the layout under it matched to the
/// seen stickers within twice the tolerance, refined by Kabsch on those
/// matches (then within the tolerance). `None` when fewer than 3 match.
/// The plain-view check of [`orient_among`] is not applied: continuity is
/// this hypothesis's evidence, and a sticker the segmentation missed (under
/// a highlight, say) is what drives a frame of 3 seen stickers to a wrong
/// orientation that explains them as well.
pub fn orient_near(seen: &[DVec3], layout: &Layout, predicted: DQuat) -> Option<Orientation> {
    let tol = tolerance(layout);
    let start = DMat3::from_quat(predicted);
    let first = matches(&start, seen, &layout.dirs, 2.0 * tol);
    if first.len() < 3 {
        return None;
    }
    let (rot, ms) = refine(fit_matches(&first, seen, layout)?, seen, layout, tol)?;
    if ms.len() < 3 {
        return None;
    }
    let rms = (ms.iter().map(|x| x.2 * x.2).sum::<f64>() / ms.len() as f64).sqrt();
    Some(Orientation {
        camera_from_body: DQuat::from_mat3(&rot).normalize(),
        rms_rad: rms,
        matched: ms.len(),
        seen: seen.len(),
        rivals: 0,
        alternatives: Vec::new(),
    })
}

/// Where the spin carries the orientations of `prior` (up to the two
/// latest oriented frames before, as (time s, camera_from_body)) at time
/// `t`: the latest turned on at the rate between the two, or held.
pub fn carried(prior: &[(f64, DQuat)], t: f64) -> Option<DQuat> {
    match prior {
        [.., (t1, q1), (t2, q2)] if t2 > t1 => {
            let step = (*q2 * q1.inverse()).normalize();
            // (The shorter way round.)
            let step = if step.w < 0.0 { -step } else { step };
            let (axis, angle) = step.to_axis_angle();
            let rate = angle / (t2 - t1);
            Some((DQuat::from_axis_angle(axis, rate * (t - t2)) * *q2).normalize())
        }
        [.., (_, q)] => Some(*q),
        [] => None,
    }
}

/// Of the search's best and the orientation that continues the spin
/// ([`orient_near`]): the continuing one where it explains as many stickers
/// (a view of 3-4 stickers fits more than one orientation; SpinDOE's real
/// frames with 3 seen flipped by 83° for 2-3 frames), the best becoming
/// its rival; else the best, with the continuing one as a rival for a
/// window to chain.
pub fn continuing(best: Option<Orientation>, near: Option<Orientation>) -> Option<Orientation> {
    let Some(near) = near else {
        return best;
    };
    let far = 5f64.to_radians();
    match best {
        None => Some(near),
        Some(b) if b.camera_from_body.angle_between(near.camera_from_body) <= far => Some(b),
        Some(b) if near.matched >= b.matched => {
            let mut alternatives = vec![b.camera_from_body];
            alternatives.extend(b.alternatives.iter().copied());
            alternatives.truncate(MAX_ALTERNATIVES);
            Some(Orientation {
                rivals: b.rivals + 1,
                alternatives,
                ..near
            })
        }
        Some(mut b) => {
            if b.alternatives.len() < MAX_ALTERNATIVES
                && (b.alternatives.iter()).all(|a| a.angle_between(near.camera_from_body) > far)
            {
                b.alternatives.push(near.camera_from_body);
            }
            Some(b)
        }
    }
}

/// The hypotheses from every anchor pair against every layout pair of
/// matching angle: the best (matched, squared error, rotation) and every
/// hypothesis scored (matched, rotation).
fn search(
    seen: &[DVec3],
    others: &[DVec3],
    near: &[f64],
    layout: &Layout,
    anchors: &[(usize, usize, f64)],
    tol: f64,
) -> (Option<Hypothesis>, Vec<(usize, DMat3)>) {
    let m = seen.len();
    let mut best: Option<Hypothesis> = None;
    let mut tops: Vec<(usize, DMat3)> = Vec::new();
    let cos_tol = tol.cos();
    'search: for &(a, b, ang) in anchors {
        // The anchors' own angle is off by at most twice a sticker's error.
        let lo = layout.pairs.partition_point(|p| p.0 < ang - 2.0 * tol);
        for &(_, i, k) in layout.pairs[lo..]
            .iter()
            .take_while(|p| p.0 <= ang + 2.0 * tol)
        {
            for (li, lk) in [(i, k), (k, i)] {
                let Some(rot) = two_vector(layout.dirs[li], layout.dirs[lk], seen[a], seen[b])
                else {
                    continue;
                };
                // Quick score: seen stickers with a layout sticker within the
                // tolerance, abandoned once it cannot reach the best.
                let floor = best.as_ref().map_or(0, |b| b.0);
                let mut score = 0;
                for (j, sj) in seen.iter().enumerate() {
                    let local = rot.transpose() * *sj;
                    if layout.dirs.iter().any(|l| l.dot(local) >= cos_tol) {
                        score += 1;
                    } else if score + (m - j - 1) < floor {
                        break;
                    }
                }
                if score < floor {
                    continue;
                }
                let ms = matches(&rot, seen, &layout.dirs, tol);
                let score = ms
                    .len()
                    .saturating_sub(missing(&rot, &ms, &layout.dirs, others, near));
                let err: f64 = ms.iter().map(|x| x.2 * x.2).sum();
                let better = match &best {
                    None => true,
                    Some((s, e, _)) => score > *s || (score == *s && err < *e),
                };
                if better {
                    best = Some((score, err, rot));
                }
                tops.push((score, rot));
                // Every sticker matched well: no other hypothesis can do
                // better than a rival (a symmetry) of this one.
                if score == m && (err / m as f64).sqrt() < 0.5 * tol && tops.len() > 64 {
                    break 'search;
                }
            }
        }
    }
    (best, tops)
}

/// Layout stickers that `rot` turns within [`MUST_SEE_DEG`] of the view
/// centre (the camera's +z) that no seen sticker matched and no other blob
/// explains (`others`: blobs seen but not whole, such as two touching
/// stickers seen as one, within `near[i]` of sticker `i`).
fn missing(rot: &DMat3, ms: &[Match], layout: &[DVec3], others: &[DVec3], near: &[f64]) -> usize {
    let cos_must = MUST_SEE_DEG.to_radians().cos();
    layout
        .iter()
        .enumerate()
        .filter(|(i, l)| {
            let at = *rot * **l;
            at.z >= cos_must
                && !ms.iter().any(|m| m.1 == *i)
                && !others.iter().any(|o| o.dot(at) >= near[*i].cos())
        })
        .count()
}

/// For each layout sticker, how far a blob that is not a whole sticker may
/// lie from it and still be it: half the angle to its nearest neighbour
/// (where the centroid of the two seen as one blob lies) plus the
/// matching tolerance.
fn nearness(layout: &Layout, tol: f64) -> Vec<f64> {
    let mut near = vec![std::f64::consts::PI; layout.dirs.len()];
    for &(ang, i, k) in &layout.pairs {
        near[i] = near[i].min(ang);
        near[k] = near[k].min(ang);
    }
    near.iter().map(|a| 0.5 * a + tol).collect()
}

/// Kabsch on the matches of `rot`, re-match, Kabsch again: the refined
/// rotation and its matches.
/// The least-squares rotation (Kabsch) taking the matched layout stickers
/// onto their seen stickers.
pub(super) fn fit_matches(ms: &[Match], seen: &[DVec3], layout: &Layout) -> Option<DMat3> {
    let pairs: Vec<(DVec3, DVec3)> = ms
        .iter()
        .map(|&(j, i, _)| (layout.dirs[i], seen[j]))
        .collect();
    crate::measure::estimators::kabsch(&pairs).map(|(r, _)| r)
}

fn refine(rot: DMat3, seen: &[DVec3], layout: &Layout, tol: f64) -> Option<(DMat3, Vec<Match>)> {
    let mut rot = rot;
    let mut ms = matches(&rot, seen, &layout.dirs, tol);
    for _ in 0..2 {
        rot = fit_matches(&ms, seen, layout)?;
        ms = matches(&rot, seen, &layout.dirs, tol);
    }
    Some((rot, ms))
}

/// The hypotheses in `tops` that score as well as the best (`q`, `score`)
/// and lie at least 5° from it and from each other.
fn rivals_of(q: DQuat, score: usize, tops: &[(usize, DMat3)]) -> Vec<DQuat> {
    let far = 5f64.to_radians();
    let mut distinct: Vec<DQuat> = Vec::new();
    for (s, r) in tops {
        if *s < score {
            continue;
        }
        let qr = DQuat::from_mat3(r).normalize();
        if qr.angle_between(q) > far && distinct.iter().all(|d| d.angle_between(qr) > far) {
            distinct.push(qr);
        }
    }
    distinct
}

#[cfg(test)]
pub(crate) mod tests {
    use glam::{DQuat, DVec3};
    use rand::{Rng, SeedableRng};

    use super::{Layout, carried, orient, orient_near};

    /// A random orientation (a turn of up to about 5 rad about a random axis).
    fn random_turn(rng: &mut rand_pcg::Pcg64) -> DQuat {
        let v = DVec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        DQuat::from_scaled_axis(v * 3.0).normalize()
    }

    pub(crate) fn random_layout(n: usize, seed: u64) -> Layout {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut dirs: Vec<DVec3> = Vec::new();
        while dirs.len() < n {
            let z: f64 = rng.gen_range(-1.0..1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let r = (1.0 - z * z).sqrt();
            let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            // Hand-glued stickers do not overlap: at least 25° apart.
            if dirs.iter().all(|e| e.dot(d) < 25f64.to_radians().cos()) {
                dirs.push(d);
            }
        }
        Layout::from_dirs(&dirs).unwrap()
    }

    #[test]
    fn random_views_of_a_hand_glued_layout_are_recovered() {
        let layout = random_layout(16, 3);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let mut worst = 0.0f64;
        for _ in 0..50 {
            let q = random_turn(&mut rng);
            // Seen: stickers facing the camera within 65°, each off by a
            // random 0.3° (a centroid's scatter at r = 40 px).
            let seen: Vec<DVec3> = layout
                .dirs
                .iter()
                .map(|l| q * *l)
                .filter(|d| d.z > 65f64.to_radians().cos())
                .map(|d| {
                    let e = DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.0)
                        * 0.3f64.to_radians();
                    (d + e).normalize()
                })
                .collect();
            if seen.len() < 3 {
                continue;
            }
            let o = orient(&seen, &layout).expect("oriented");
            worst = worst.max(o.camera_from_body.angle_between(q).to_degrees());
            assert_eq!(o.matched, seen.len());
        }
        // 0.3° of scatter on 3-8 stickers: orientation within 0.5°.
        assert!(worst < 0.5, "worst orientation error {worst} deg");
    }

    #[test]
    fn a_prediction_near_the_truth_finds_it_and_a_far_one_nothing() {
        let layout = random_layout(20, 5);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut tried = 0;
        for _ in 0..40 {
            let q = random_turn(&mut rng);
            // Three or more stickers seen within 60° of the view centre.
            let seen: Vec<DVec3> = (layout.dirs.iter())
                .map(|l| q * *l)
                .filter(|d| d.z > 60f64.to_radians().cos())
                .collect();
            if seen.len() < 3 {
                continue;
            }
            tried += 1;
            // 6° off (a spin carried on with its rate 10 % wrong at 60°/frame).
            let off =
                DQuat::from_axis_angle(DVec3::new(0.3, -0.8, 0.5).normalize(), 6f64.to_radians());
            let o = orient_near(&seen, &layout, off * q).expect("found near");
            assert!(
                o.camera_from_body.angle_between(q).to_degrees() < 0.01,
                "{o:?}"
            );
            assert_eq!(o.matched, seen.len());
            // 90° off: nothing there (or, by chance, another orientation
            // that explains the stickers, never the truth's neighbourhood).
            let far = DQuat::from_axis_angle(DVec3::X, 90f64.to_radians());
            if let Some(o) = orient_near(&seen, &layout, far * q) {
                assert!(
                    o.camera_from_body.angle_between(q).to_degrees() > 30.0,
                    "{o:?}"
                );
            }
        }
        assert!(tried >= 20, "{tried}");
    }

    #[test]
    fn orientations_are_carried_on_at_their_rate() {
        let axis = DVec3::new(0.2, 0.9, -0.3).normalize();
        let q0 = DQuat::from_axis_angle(DVec3::Z, 0.4);
        let step = DQuat::from_axis_angle(axis, 70f64.to_radians());
        let q1 = step * q0;
        // Two frames 1/300 s apart, the next after a dropped one.
        let p = carried(&[(0.0, q0), (1.0 / 300.0, q1)], 3.0 / 300.0).unwrap();
        let truth = step * step * step * q0;
        assert!(p.angle_between(truth) < 1e-6, "{}", p.angle_between(truth));
        // One frame: held; none: nothing.
        assert_eq!(carried(&[(0.0, q0)], 1.0), Some(q0));
        assert_eq!(carried(&[], 1.0), None);
    }
}

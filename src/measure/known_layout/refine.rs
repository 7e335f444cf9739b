//! A known layout refined from a recording of the ball (our addition):
//! dots drawn through a stencil, or glued by hand to a printed pattern,
//! sit a degree or a few off the pattern's directions. Each frame is
//! oriented against the pattern (the search, then the spin carried on from
//! the frames before, as the measurement does); each sticker's direction is
//! then the mean of its sightings turned into the body frame; the frames
//! are oriented again on the refined stickers and the means taken again,
//! until no sticker moves. The refined layout is turned back onto the pattern as a
//! whole (a rotation of every sticker at once is the body frame's choice,
//! not a shift), so its stickers keep their numbers, sizes and colours and
//! the orientations they give stay comparable with the pattern's.

use glam::{DMat3, DQuat, DVec3};

use super::orient::{self, Orientation, fit_matches, matches, tolerance};
use super::{Layout, Sighting};
use crate::measure::estimators::kabsch;

/// A layout refined from sightings.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The refined layout: the pattern's rows, their directions moved.
    pub layout: Layout,
    /// How far each sticker moved, rad.
    pub shifts_rad: Vec<f64>,
    /// Sightings that moved each sticker (a sticker seen in fewer than 3
    /// frames keeps the pattern's direction).
    pub sightings_per_sticker: Vec<usize>,
    /// Frames oriented.
    pub frames_used: usize,
    /// Frames given.
    pub frames: usize,
    /// RMS angle of a matched sighting from its sticker on the pattern and
    /// on the refined layout, rad.
    pub rms_rad: (f64, f64),
}

/// Fewest sightings that move a sticker.
const MIN_SIGHTINGS: usize = 3;

/// Refines `pattern` from one sphere's `sightings` (in frame order).
///
/// # Errors
/// A message when fewer than 3 frames can be oriented against the pattern.
pub fn refine(pattern: &Layout, sightings: &[Sighting]) -> Result<Refined, String> {
    let seen: Vec<(f64, Vec<DVec3>)> = sightings
        .iter()
        .map(|s| (s.time_s, s.stickers.iter().map(|(_, d)| *d).collect()))
        .collect();
    // Sightings match their stickers within twice the orientation's
    // tolerance (the dots sit off the pattern by about as much as the
    // tolerance allows), at most 0.45 of the closest pair's angle (so that
    // one sighting cannot match two stickers).
    let tol = (2.0 * tolerance(pattern)).min(0.45 * pattern.min_separation());
    let mut layout = pattern.clone();
    let mut oriented = orient_all(&seen, &layout);
    let frames_used = oriented.iter().filter(|o| o.is_some()).count();
    if frames_used < 3 {
        return Err(format!(
            "only {frames_used} of {} frames could be oriented against the layout",
            seen.len()
        ));
    }
    let before = rms(&seen, &oriented, &layout, tol);
    let mut counts = vec![0usize; layout.dirs.len()];
    // Each pass recovers part of the dots' offsets (a frame's fit to the
    // old stickers takes up some of them): passes until no sticker moves by
    // a hundredth of a degree, at most 50.
    for _ in 0..50 {
        let last = layout.dirs.clone();
        let mut sum = vec![DVec3::ZERO; layout.dirs.len()];
        counts = vec![0; layout.dirs.len()];
        for ((_, dirs), q) in seen.iter().zip(&oriented) {
            let Some(q) = q else { continue };
            let rot = DMat3::from_quat(*q);
            for (j, i, _) in matches(&rot, dirs, &layout.dirs, tol) {
                sum[i] += rot.transpose() * dirs[j];
                counts[i] += 1;
            }
        }
        let moved: Vec<DVec3> = (layout.dirs.iter().zip(&sum).zip(&counts))
            .map(|((d, s), n)| {
                if *n >= MIN_SIGHTINGS {
                    s.normalize_or(*d)
                } else {
                    *d
                }
            })
            .collect();
        // Turned back onto the pattern as a whole.
        let pairs: Vec<(DVec3, DVec3)> = moved
            .iter()
            .copied()
            .zip(pattern.dirs.iter().copied())
            .collect();
        let (back, _) = kabsch(&pairs).ok_or("the refined markers do not fix a rotation")?;
        layout = with_dirs(pattern, moved.iter().map(|d| back * *d).collect())?;
        // The frames again, on the refined stickers.
        for ((_, dirs), q) in seen.iter().zip(oriented.iter_mut()) {
            let Some(old) = *q else { continue };
            *q = refit(DMat3::from_quat(old), dirs, &layout, tol).or(Some(old));
        }
        let step = (last.iter().zip(&layout.dirs))
            .map(|(a, b)| a.dot(*b).clamp(-1.0, 1.0).acos())
            .fold(0.0, f64::max);
        if step < 0.01f64.to_radians() {
            break;
        }
    }
    oriented = orient_all(&seen, &layout);
    let after = rms(&seen, &oriented, &layout, tol);
    Ok(Refined {
        shifts_rad: (pattern.dirs.iter().zip(&layout.dirs))
            .map(|(a, b)| a.dot(*b).clamp(-1.0, 1.0).acos())
            .collect(),
        layout,
        sightings_per_sticker: counts,
        frames_used: oriented.iter().filter(|o| o.is_some()).count(),
        frames: seen.len(),
        rms_rad: (before, after),
    })
}

/// Every frame's orientation against `layout`, the spin carried on from
/// the two frames before as the measurement does.
fn orient_all(seen: &[(f64, Vec<DVec3>)], layout: &Layout) -> Vec<Option<DQuat>> {
    let mut out: Vec<Option<DQuat>> = Vec::with_capacity(seen.len());
    let mut prior: Vec<(f64, DQuat)> = Vec::new();
    for (t, dirs) in seen {
        let best = orient::orient(dirs, layout);
        let near = orient::carried(&prior, *t).and_then(|p| orient::orient_near(dirs, layout, p));
        let o: Option<Orientation> = orient::continuing(best, near);
        let q = o.map(|o| o.camera_from_body);
        match q {
            Some(q) => {
                prior.push((*t, q));
                if prior.len() > 2 {
                    prior.remove(0);
                }
            }
            None => prior.clear(),
        }
        out.push(q);
    }
    out
}

/// The orientation refitted by Kabsch on its matches to `layout`.
fn refit(rot: DMat3, dirs: &[DVec3], layout: &Layout, tol: f64) -> Option<DQuat> {
    let ms = matches(&rot, dirs, &layout.dirs, tol);
    if ms.len() < 3 {
        return None;
    }
    fit_matches(&ms, dirs, layout).map(|r| DQuat::from_mat3(&r).normalize())
}

/// RMS angle of the matched sightings from their stickers, rad.
fn rms(seen: &[(f64, Vec<DVec3>)], oriented: &[Option<DQuat>], layout: &Layout, tol: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for ((_, dirs), q) in seen.iter().zip(oriented) {
        let Some(q) = q else { continue };
        for (_, _, a) in matches(&DMat3::from_quat(*q), dirs, &layout.dirs, tol) {
            sum += a * a;
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// `pattern`'s rows with new directions.
fn with_dirs(pattern: &Layout, dirs: Vec<DVec3>) -> Result<Layout, String> {
    Layout::new(
        (pattern.stickers.iter().zip(dirs))
            .map(|(m, d)| super::LayoutSticker {
                x: d.x,
                y: d.y,
                z: d.z,
                ..m.clone()
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};
    use rand::{Rng, SeedableRng};

    use super::refine;
    use crate::measure::known_layout::orient::tests::random_layout;
    use crate::measure::known_layout::{Layout, Sighting};

    /// A stencil's dots 2-3° off their pattern: the sightings (a ball
    /// turning 10°/frame, stickers within 65° of the view centre, 0.3° of
    /// centroid scatter) move each sticker back within half a degree.
    #[test]
    fn dots_a_few_degrees_off_their_pattern_are_found_where_they_are() {
        let truth = random_layout(20, 7);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let drawn: Vec<DVec3> = (truth.dirs.iter())
            .map(|d| {
                let e = d.any_orthonormal_vector();
                let axis = (e * rng.gen_range(-1.0..1.0) + d.cross(e) * rng.gen_range(-1.0..1.0))
                    .normalize();
                DQuat::from_axis_angle(axis, rng.gen_range(2.0f64..3.0).to_radians()) * *d
            })
            .collect();
        let pattern = truth.clone();
        let actual = Layout::from_dirs(&drawn).unwrap();
        let axis = DVec3::new(0.4, 0.8, 0.3).normalize();
        let start = DQuat::from_axis_angle(DVec3::new(1.0, 0.2, 0.0).normalize(), 0.7);
        let sightings: Vec<Sighting> = (0..120)
            .map(|k| {
                let q = DQuat::from_axis_angle(axis, (10.0 * k as f64).to_radians()) * start;
                let stickers = (actual.dirs.iter().enumerate())
                    .map(|(i, d)| (i, q * *d))
                    .filter(|(_, d)| d.z > 65f64.to_radians().cos())
                    .map(|(i, d)| {
                        let e = DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.0);
                        (i, (d + e * 0.3f64.to_radians()).normalize())
                    })
                    .collect();
                Sighting {
                    frame: k,
                    sphere: 0,
                    time_s: k as f64 / 300.0,
                    stickers,
                }
            })
            .collect();
        let r = refine(&pattern, &sightings).unwrap();
        assert!(r.frames_used >= 115, "{} of {}", r.frames_used, r.frames);
        // The refined layout against the drawn dots, up to one rotation.
        let pairs: Vec<(DVec3, DVec3)> = r
            .layout
            .dirs
            .iter()
            .copied()
            .zip(drawn.iter().copied())
            .collect();
        let (rot, _) = crate::measure::estimators::kabsch(&pairs).unwrap();
        let errs: Vec<f64> = (r.layout.dirs.iter().zip(&drawn))
            .map(|(a, b)| (rot * *a).dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
            .collect();
        // (Stickers on the far side of this spin's axis are never seen and
        // keep the pattern's direction.)
        let seen: Vec<f64> = (errs.iter().zip(&r.sightings_per_sticker))
            .filter(|(_, n)| **n >= 3)
            .map(|(e, _)| *e)
            .collect();
        assert!(seen.len() >= 15, "{:?}", r.sightings_per_sticker);
        let worst = seen.iter().copied().fold(0.0, f64::max);
        let before = (pattern.dirs.iter().zip(&drawn))
            .map(|(a, b)| a.dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
            .fold(0.0, f64::max);
        assert!(
            worst < 0.5,
            "worst marker {worst} deg off (pattern: {before} deg)"
        );
        assert!(r.rms_rad.1 < 0.5 * r.rms_rad.0, "{:?}", r.rms_rad);
    }
}

//! A layout's symmetries and near-symmetries, and designing a layout
//! without them (the idea behind a designed dot pattern: every view of the
//! ball should fit one orientation only).
//!
//! A rotation other than the identity that carries most stickers onto
//! stickers makes views ambiguous: orientation is then defined only modulo
//! it, and mixing branches between frames gives a wrong spin.

use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};

use super::Layout;
use super::orient::{tolerance, two_vector};

/// A rotation that carries many of a layout's stickers onto stickers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Symmetry {
    /// The rotation (body frame).
    pub rotation: DQuat,
    /// Stickers carried within the matching tolerance of a sticker.
    pub matched: usize,
    /// RMS angle of those, rad.
    pub rms_rad: f64,
}

/// The rotations other than the identity (at least 5° from it and from
/// each other) that carry at least `min_share` of the stickers within the
/// matching tolerance of a sticker, most matched first.
pub fn symmetries(layout: &Layout, min_share: f64) -> Vec<Symmetry> {
    let n = layout.dirs.len();
    let tol = tolerance(layout);
    let cos_tol = tol.cos();
    let need = ((min_share * n as f64).ceil() as usize).max(3);
    let mut found: Vec<Symmetry> = Vec::new();
    let pairs = &layout.pairs;
    for &(ang, i, k) in pairs {
        let lo = pairs.partition_point(|p| p.0 < ang - 2.0 * tol);
        for &(_, a, b) in pairs[lo..].iter().take_while(|p| p.0 <= ang + 2.0 * tol) {
            for (p, q) in [(a, b), (b, a)] {
                if (p, q) == (i, k) {
                    continue;
                }
                let Some(rot) = two_vector(
                    layout.dirs[i],
                    layout.dirs[k],
                    layout.dirs[p],
                    layout.dirs[q],
                ) else {
                    continue;
                };
                let q_rot = DQuat::from_mat3(&rot).normalize();
                if q_rot.angle_between(DQuat::IDENTITY) < 5f64.to_radians()
                    || found
                        .iter()
                        .any(|s| s.rotation.angle_between(q_rot) < 5f64.to_radians())
                {
                    continue;
                }
                let mut angles = Vec::new();
                for d in &layout.dirs {
                    let m = rot * *d;
                    let best = layout.dirs.iter().map(|e| e.dot(m)).fold(-1.0, f64::max);
                    if best >= cos_tol {
                        angles.push(best.clamp(-1.0, 1.0).acos());
                    }
                }
                if angles.len() >= need {
                    let rms =
                        (angles.iter().map(|x| x * x).sum::<f64>() / angles.len() as f64).sqrt();
                    found.push(Symmetry {
                        rotation: q_rot,
                        matched: angles.len(),
                        rms_rad: rms,
                    });
                }
            }
        }
    }
    found.sort_by(|a, b| {
        b.matched
            .cmp(&a.matched)
            .then(a.rms_rad.total_cmp(&b.rms_rad))
    });
    found
}

/// The most stickers any rotation other than the identity carries onto
/// stickers (0 when none carries 3).
pub fn worst_alias(layout: &Layout) -> usize {
    symmetries(layout, 0.0).first().map_or(0, |s| s.matched)
}

/// A layout of `count` stickers for hand-gluing: of `tries` seeded random
/// layouts whose stickers are at least 0.6 × the even spacing apart, the one
/// whose worst alias carries the fewest stickers (ties: the widest
/// spacing).
///
/// # Errors
/// A message for fewer than 4 or more than 60 stickers.
pub fn design(count: usize, seed: u64, tries: usize) -> Result<Layout, String> {
    if !(4..=60).contains(&count) {
        return Err(format!("a designed layout has 4-60 markers, got {count}"));
    }
    let spacing = (4.0 * std::f64::consts::PI / count as f64).sqrt();
    let min_sep = 0.6 * spacing;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut best: Option<(usize, f64, Layout)> = None;
    for _ in 0..tries.max(1) {
        let mut dirs: Vec<DVec3> = Vec::new();
        let mut attempts = 0;
        while dirs.len() < count && attempts < 100_000 {
            attempts += 1;
            let z: f64 = rng.gen_range(-1.0..1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let r = (1.0 - z * z).sqrt();
            let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            if dirs.iter().all(|e| e.dot(d) < min_sep.cos()) {
                dirs.push(d);
            }
        }
        if dirs.len() < count {
            continue;
        }
        let layout = Layout::from_dirs(&dirs)?;
        let alias = worst_alias(&layout);
        let sep = layout.min_separation();
        let better = match &best {
            None => true,
            Some((a, s, _)) => alias < *a || (alias == *a && sep > *s),
        };
        if better {
            best = Some((alias, sep, layout));
        }
    }
    best.map(|b| b.2).ok_or_else(|| {
        format!(
            "no layout of {count} markers {:.0}° apart found",
            min_sep.to_degrees()
        )
    })
}

/// Where to glue sticker `d` (a body-frame unit vector): latitude and
/// longitude on the ball, degrees (the body z axis is the pole, longitude
/// counted from body x toward body y).
pub fn lat_lon(d: DVec3) -> (f64, f64) {
    let lat = d.z.clamp(-1.0, 1.0).asin().to_degrees();
    let lon = d.y.atan2(d.x).to_degrees();
    (lat, lon)
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use crate::measure::known_layout::Layout;
    use crate::measure::known_layout::orient::tests::random_layout;

    use super::{design, lat_lon, symmetries, worst_alias};

    fn layout_of(dirs: &[DVec3]) -> Layout {
        Layout::from_dirs(dirs).unwrap()
    }

    #[test]
    fn an_octahedron_is_all_symmetry_and_a_designed_layout_has_none() {
        // The 6 vertices of an octahedron: 23 rotations carry all 6 onto
        // themselves (its rotation group has 24 elements).
        let oct = layout_of(&[
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ]);
        let s = symmetries(&oct, 1.0);
        assert_eq!(s.len(), 23, "{}", s.len());
        assert!(s.iter().all(|x| x.matched == 6 && x.rms_rad < 1e-9));
        // The renderer's Fibonacci lattice of 16 has an exact half-turn.
        let fib = layout_of(&crate::scene::placement::fibonacci(16));
        let s = symmetries(&fib, 0.9);
        assert!(
            s.iter().any(|x| x.matched == 16
                && (x.rotation.to_axis_angle().1.to_degrees() - 180.0).abs() < 1.0),
            "{s:?}"
        );
        // A designed layout: no rotation carries more than a third of its
        // stickers onto stickers; a random hand-glued one usually does better
        // than Fibonacci already.
        let d = design(16, 1, 40).unwrap();
        assert!(worst_alias(&d) <= 16 / 3, "worst alias {}", worst_alias(&d));
        assert!(worst_alias(&random_layout(16, 3)) < 16);
        assert!(design(2, 1, 1).is_err());
        let (lat, lon) = lat_lon(DVec3::new(0.0, 1.0, 1.0).normalize());
        assert!((lat - 45.0).abs() < 1e-9 && (lon - 90.0).abs() < 1e-9);
    }
}

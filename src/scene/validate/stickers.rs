//! `[[spheres.stickers]]` groups: each sticker's size, colour and where it
//! is glued.

use glam::DVec3;

use super::super::raw::RawStickers;
use super::super::{Sticker, placement};
use super::{Check, bad, color, direction, int_in, positive};

pub(super) fn sticker_group(
    key: &str,
    g: &RawStickers,
    group: usize,
    radius_mm: f64,
    seed: u64,
) -> Check<Vec<Sticker>> {
    let angular_radius = angular_radius(key, g, radius_mm)?;
    let color = color(&format!("{key}.color"), g.color)?;
    let directions = directions(key, g, seed)?;
    Ok(directions
        .into_iter()
        .map(|direction| Sticker {
            direction,
            angular_radius,
            color,
            group,
        })
        .collect())
}

/// The stickers' angular radius seen from the sphere's centre, rad, from
/// exactly one of `diameter_mm` and `angular_radius_deg`: a sticker is
/// smaller than the sphere.
fn angular_radius(key: &str, g: &RawStickers, radius_mm: f64) -> Check<f64> {
    match (g.diameter_mm, g.angular_radius_deg) {
        (Some(d), None) => {
            let d = positive(&format!("{key}.diameter_mm"), d)?;
            if d >= 2.0 * radius_mm {
                return bad(
                    format!("{key}.diameter_mm"),
                    format!(
                        "must be smaller than the sphere's diameter ({} mm), got {d}",
                        2.0 * radius_mm
                    ),
                );
            }
            Ok(d / (2.0 * radius_mm))
        }
        (None, Some(a)) => {
            let a = positive(&format!("{key}.angular_radius_deg"), a)?;
            if a.to_radians() >= 1.0 {
                return bad(
                    format!("{key}.angular_radius_deg"),
                    format!(
                        "must be < 57.29 (a sticker smaller than the sphere's diameter), got {a}"
                    ),
                );
            }
            Ok(a.to_radians())
        }
        _ => bad(key, "needs exactly one of diameter_mm, angular_radius_deg"),
    }
}

/// The sticker centres' body-frame directions from the group's layout.
fn directions(key: &str, g: &RawStickers, seed: u64) -> Check<Vec<DVec3>> {
    let layout = g.layout.clone().unwrap_or_else(|| {
        if g.directions.is_some() {
            "explicit".into()
        } else {
            "fibonacci".into()
        }
    });
    let count = |g: &RawStickers| -> Check<usize> {
        let n = g.count.ok_or_else(|| {
            (
                format!("{key}.count"),
                format!("is required for layout \"{layout}\""),
            )
        })?;
        Ok(int_in(&format!("{key}.count"), n, 0, 10_000)? as usize)
    };
    Ok(match layout.as_str() {
        "fibonacci" => placement::fibonacci(count(g)?),
        "random" => placement::random(count(g)?, g.seed.unwrap_or(seed)),
        "spread" => placement::spread(count(g)?, g.seed.unwrap_or(seed)),
        "explicit" => {
            let list = g.directions.as_ref().ok_or_else(|| {
                (
                    format!("{key}.directions"),
                    "is required for layout \"explicit\"".to_string(),
                )
            })?;
            let mut out = Vec::with_capacity(list.len());
            for (i, d) in list.iter().enumerate() {
                out.push(direction(&format!("{key}.directions[{i}]"), *d)?);
            }
            out
        }
        other => {
            return bad(
                format!("{key}.layout"),
                format!(
                    "must be \"fibonacci\", \"random\", \"spread\" or \"explicit\", got \"{other}\""
                ),
            );
        }
    })
}

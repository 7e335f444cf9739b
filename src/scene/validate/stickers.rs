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
    let mut directions = directions(key, g, seed)?;
    if let Some(len) = g.stroke_deg {
        let len = positive(&format!("{key}.stroke_deg"), len)?;
        if len >= 180.0 {
            return bad(
                format!("{key}.stroke_deg"),
                format!("must be below 180 (an arc on one side of the ball), got {len}"),
            );
        }
        // Each mark's dots a quarter of the pen's width apart, the wobble
        // up to half its width; each stroke turned and bent by its own
        // seed.
        let stroke_seed = g.seed.unwrap_or(seed) ^ 0x5752_4f4b_4553;
        directions = (directions.iter().enumerate())
            .flat_map(|(i, c)| {
                let s = stroke_seed.wrapping_add(i as u64);
                placement::stroke(
                    *c,
                    len.to_radians(),
                    angular_radius / 2.0,
                    angular_radius,
                    s,
                )
            })
            .collect();
    }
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

#[cfg(test)]
mod tests {
    use crate::scene::{Scene, SceneErrorKind};

    const SCENE: &str = "[camera]\nkind = \"orthographic\"\nwidth = 64\nheight = 48\nmm_per_px = 0.5\n\
                         fps = 100\nframes = 2\n[[spheres]]\ndiameter_mm = 20\n[[spheres.stickers]]\n\
                         count = 3\nlayout = \"spread\"\ndiameter_mm = 1\ncolor = 0.05\n";

    /// Pen strokes: each mark becomes its line of overlapping dots (one
    /// group, the pen's width), and a length of 180° or more, or none, is
    /// refused by name.
    #[test]
    fn pen_strokes_become_lines_of_dots_and_bad_lengths_are_named() {
        let dots = Scene::from_toml(SCENE, None).unwrap();
        assert_eq!(dots.spheres[0].stickers.len(), 3);
        let lines = Scene::from_toml(&format!("{SCENE}stroke_deg = 30\n"), None).unwrap();
        let caps = &lines.spheres[0].stickers;
        // 30° in steps of a quarter of the 1 mm pen's width (0.025 rad):
        // 21 steps, 22 dots a line.
        assert_eq!(caps.len(), 3 * 22, "{}", caps.len());
        assert!(
            caps.iter()
                .all(|c| c.group == 0 && (c.angular_radius - 0.05).abs() < 1e-12)
        );
        for bad in [
            "stroke_deg = 180\n",
            "stroke_deg = 0\n",
            "stroke_deg = -5\n",
        ] {
            let e = Scene::from_toml(&format!("{SCENE}{bad}"), None).unwrap_err();
            match e.kind {
                SceneErrorKind::Invalid { key, .. } => {
                    assert_eq!(key, "spheres[0].stickers[0].stroke_deg", "{bad}");
                }
                other => panic!("{bad}: expected Invalid, got {other:?}"),
            }
        }
    }
}

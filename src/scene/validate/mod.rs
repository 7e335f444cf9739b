//! Raw scene → validated [`Scene`]: every value checked against its range,
//! every failure reported as `(key, message)`.

use glam::{DMat3, DQuat, DVec3};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::motion::Motion;
use super::raw::{
    RawBackground, RawCamera, RawColor, RawLight, RawMaterial, RawScene, RawSensor, RawSphere,
    RawSpin, RawTolerance,
};

use super::{
    Background, Bumps, CameraSpec, Light, Lighting, Material, Projection, Scene, Sensor, Sphere,
    Texture, Tolerance, Wall, placement,
};

mod stickers;

use stickers::sticker_group;

type Check<T> = Result<T, (String, String)>;

fn bad<T>(key: impl Into<String>, message: impl Into<String>) -> Check<T> {
    Err((key.into(), message.into()))
}

fn finite(key: &str, x: f64) -> Check<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        bad(key, format!("must be a finite number, got {x}"))
    }
}

fn positive(key: &str, x: f64) -> Check<f64> {
    finite(key, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        bad(key, format!("must be > 0, got {x}"))
    }
}

fn non_negative(key: &str, x: f64) -> Check<f64> {
    finite(key, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        bad(key, format!("must be >= 0, got {x}"))
    }
}

fn int_in(key: &str, x: i64, lo: i64, hi: i64) -> Check<u32> {
    if (lo..=hi).contains(&x) {
        Ok(x as u32)
    } else {
        bad(key, format!("must be in {lo}..={hi}, got {x}"))
    }
}

fn vec3(key: &str, v: [f64; 3]) -> Check<DVec3> {
    for (i, &c) in v.iter().enumerate() {
        finite(&format!("{key}[{i}]"), c)?;
    }
    Ok(DVec3::from_array(v))
}

fn direction(key: &str, v: [f64; 3]) -> Check<DVec3> {
    let d = vec3(key, v)?;
    if d.length() < 1e-12 {
        return bad(key, "must be a non-zero vector, got [0, 0, 0]");
    }
    Ok(d.normalize())
}

fn color(key: &str, c: RawColor) -> Check<DVec3> {
    let v = vec3(key, c.rgb())?;
    if v.min_element() < 0.0 {
        return bad(key, format!("channels must be >= 0, got {:?}", c.rgb()));
    }
    Ok(v)
}

fn texture(key: &str, name: Option<&str>, scale: f64, amplitude: f64) -> Check<Texture> {
    match name.unwrap_or("none") {
        "none" => Ok(Texture::None),
        "checker" => Ok(Texture::Checker { scale_mm: scale }),
        "grain" => Ok(Texture::Grain {
            scale_mm: scale,
            amplitude,
        }),
        other => bad(
            key,
            format!("must be \"none\", \"checker\" or \"grain\", got \"{other}\""),
        ),
    }
}

/// Validates `raw`; `default_name` names a scene without `name`.
pub(super) fn validate(raw: RawScene, default_name: Option<&str>) -> Check<Scene> {
    let seed = raw.seed.unwrap_or(0);
    let camera = camera(&raw.camera)?;
    let lighting = lighting(&raw.light)?;
    let background = background(&raw.background)?;
    let sensor = sensor(&raw.sensor, seed)?;
    let mut spheres = Vec::with_capacity(raw.spheres.len());
    for (i, s) in raw.spheres.iter().enumerate() {
        spheres.push(sphere(&format!("spheres[{i}]"), s, i, seed, &camera)?);
    }
    let tolerance = tolerance(raw.tolerance.as_ref(), spheres.len())?;
    let name = raw
        .name
        .clone()
        .or_else(|| default_name.map(str::to_string))
        .unwrap_or_else(|| "scene".into());
    Ok(Scene {
        name,
        seed,
        camera,
        lighting,
        background,
        spheres,
        sensor,
        tolerance,
        raw,
    })
}

fn camera(c: &RawCamera) -> Check<CameraSpec> {
    let projection = projection(c)?;
    let width = int_in("camera.width", c.width, 1, 1 << 15)?;
    let height = int_in("camera.height", c.height, 1, 1 << 15)?;
    if width as u64 * height as u64 > 64 << 20 {
        return bad(
            "camera.width",
            format!("times camera.height must be at most 64 Mpx, got {width} x {height}"),
        );
    }
    let fps = positive("camera.fps", c.fps)?;
    let exposure_s = non_negative("camera.exposure_s", c.exposure_s.unwrap_or(0.0))?;
    if exposure_s > 1.0 / fps * (1.0 + 1e-9) {
        return bad(
            "camera.exposure_s",
            format!(
                "must not exceed the frame period 1/fps = {} s, got {exposure_s}",
                1.0 / fps
            ),
        );
    }
    let frames = int_in("camera.frames", c.frames, 1, 10_000_000)?;
    let position_mm = vec3(
        "camera.position_mm",
        c.position_mm.unwrap_or([0.0, 0.0, 1000.0]),
    )?;
    let world_from_camera = aim(c, position_mm)?;
    Ok(CameraSpec {
        projection,
        width,
        height,
        position_mm,
        camera_from_world: world_from_camera.inverse().normalize(),
        fps,
        exposure_s,
        frames,
        dropped: dropped(c, frames)?,
    })
}

/// `camera.kind` with its lens numbers.
fn projection(c: &RawCamera) -> Check<Projection> {
    Ok(match c.kind.as_str() {
        "orthographic" => Projection::Orthographic {
            mm_per_px: positive(
                "camera.mm_per_px",
                c.mm_per_px.ok_or_else(|| {
                    (
                        "camera.mm_per_px".to_string(),
                        "is required for an orthographic camera".to_string(),
                    )
                })?,
            )?,
        },
        "perspective" => {
            let need = |key: &str, v: Option<f64>| -> Check<f64> {
                positive(
                    key,
                    v.ok_or_else(|| {
                        (
                            key.to_string(),
                            "is required for a perspective camera".to_string(),
                        )
                    })?,
                )
            };
            Projection::Perspective {
                focal_length_mm: need("camera.focal_length_mm", c.focal_length_mm)?,
                pixel_pitch_mm: need("camera.pixel_pitch_mm", c.pixel_pitch_mm)?,
            }
        }
        other => {
            return bad(
                "camera.kind",
                format!("must be \"orthographic\" or \"perspective\", got \"{other}\""),
            );
        }
    })
}

/// The camera's axes from `position_mm`, `look_at_mm` and `up`: `world_from_camera`.
fn aim(c: &RawCamera, position_mm: DVec3) -> Check<DQuat> {
    let look_at = vec3("camera.look_at_mm", c.look_at_mm.unwrap_or([0.0; 3]))?;
    let up = direction("camera.up", c.up.unwrap_or([0.0, 1.0, 0.0]))?;
    let back = position_mm - look_at;
    if back.length() < 1e-9 {
        return bad("camera.look_at_mm", "must differ from camera.position_mm");
    }
    let back = back.normalize();
    let right = up.cross(back);
    if right.length() < 1e-6 {
        return bad("camera.up", "must not be parallel to the viewing direction");
    }
    let right = right.normalize();
    let up = back.cross(right);
    // Columns of world_from_camera are the camera axes in world coordinates.
    Ok(DQuat::from_mat3(&DMat3::from_cols(right, up, back)))
}

/// `camera.dropped_frames`: sorted, unique, inside the sequence, and not
/// every frame.
fn dropped(c: &RawCamera, frames: u32) -> Check<Vec<u32>> {
    let key = "camera.dropped_frames";
    let mut out = Vec::new();
    for &d in c.dropped_frames.as_deref().unwrap_or(&[]) {
        if d < 0 || d >= frames as i64 {
            return bad(key, format!("frame {d} is outside 0..{frames}"));
        }
        out.push(d as u32);
    }
    out.sort_unstable();
    out.dedup();
    if out.len() >= frames as usize {
        return bad(key, "drops every frame");
    }
    Ok(out)
}

fn lighting(l: &RawLight) -> Check<Lighting> {
    let ambient = color("light.ambient", l.ambient.unwrap_or(RawColor::Grey(0.15)))?;
    let mut lights = Vec::new();
    for (i, d) in l.directional.iter().enumerate() {
        let key = format!("light.directional[{i}]");
        lights.push(Light::Directional {
            direction: direction(&format!("{key}.direction"), d.direction)?,
            intensity: color(&format!("{key}.intensity"), d.intensity)?,
        });
    }
    for (i, p) in l.point.iter().enumerate() {
        let key = format!("light.point[{i}]");
        lights.push(Light::Point {
            position_mm: vec3(&format!("{key}.position_mm"), p.position_mm)?,
            intensity: color(&format!("{key}.intensity"), p.intensity)?,
        });
    }
    Ok(Lighting { ambient, lights })
}

fn background(b: &RawBackground) -> Check<Background> {
    let color = color("background.color", b.color.unwrap_or(RawColor::Grey(0.05)))?;
    let wall = match &b.wall {
        None => None,
        Some(w) => {
            let scale = positive("background.wall.scale_mm", w.scale_mm.unwrap_or(5.0))?;
            Some(Wall {
                point_mm: vec3("background.wall.point_mm", w.point_mm)?,
                normal: direction("background.wall.normal", w.normal)?,
                color: self::color("background.wall.color", w.color)?,
                texture: texture(
                    "background.wall.texture",
                    Some(w.texture.as_deref().unwrap_or("checker")),
                    scale,
                    0.25,
                )?,
            })
        }
    };
    Ok(Background { color, wall })
}

fn sensor(s: &RawSensor, seed: u64) -> Check<Sensor> {
    let bit_depth = match s.bit_depth.unwrap_or(8) {
        b @ (8 | 10 | 12 | 14 | 16) => b as u8,
        other => {
            return bad(
                "sensor.bit_depth",
                format!("must be 8, 10, 12, 14 or 16, got {other}"),
            );
        }
    };
    if s.monochrome == Some(true) && s.bayer == Some(true) {
        return bad("sensor.bayer", "a monochrome sensor has no colour mosaic");
    }
    let defocus = non_negative("sensor.defocus_sigma_px", s.defocus_sigma_px.unwrap_or(0.0))?;
    if defocus > 50.0 {
        return bad(
            "sensor.defocus_sigma_px",
            format!("must be <= 50, got {defocus}"),
        );
    }
    let jpeg_quality = match s.jpeg_quality {
        None => None,
        Some(_) if bit_depth != 8 => {
            return bad(
                "sensor.jpeg_quality",
                "JPEG holds 8-bit frames: needs bit_depth = 8",
            );
        }
        Some(q) => Some(int_in("sensor.jpeg_quality", q, 1, 100)? as u8),
    };
    Ok(Sensor {
        jpeg_quality,
        supersampling: int_in("sensor.supersampling", s.supersampling.unwrap_or(2), 1, 16)?,
        time_samples: int_in("sensor.time_samples", s.time_samples.unwrap_or(1), 1, 64)?,
        read_noise_dn: non_negative("sensor.read_noise_dn", s.read_noise_dn.unwrap_or(0.0))?,
        full_well_e: non_negative("sensor.full_well_e", s.full_well_e.unwrap_or(0.0))?,
        gain: positive("sensor.gain", s.gain.unwrap_or(1.0))?,
        bit_depth,
        monochrome: s.monochrome.unwrap_or(false),
        adaptive_sampling: s.adaptive_sampling.unwrap_or(true),
        bayer: s.bayer.unwrap_or(false),
        defocus_sigma_px: defocus,
        seed: s.seed.unwrap_or(seed),
    })
}

/// `bump_deg` and `bump_scale_deg`: none when the tilt is 0.
fn bumps(k: &impl Fn(&str) -> String, m: &RawMaterial, seed: u64) -> Check<Option<Bumps>> {
    let tilt = non_negative(&k("material.bump_deg"), m.bump_deg.unwrap_or(0.0))?;
    let scale = positive(
        &k("material.bump_scale_deg"),
        m.bump_scale_deg.unwrap_or(15.0),
    )?;
    if tilt > 30.0 {
        return bad(k("material.bump_deg"), format!("must be <= 30, got {tilt}"));
    }
    if !(1.0..=90.0).contains(&scale) {
        return bad(
            k("material.bump_scale_deg"),
            format!("must be in 1..=90, got {scale}"),
        );
    }
    Ok((tilt > 0.0).then(|| Bumps {
        tilt_rad: tilt.to_radians(),
        scale_rad: scale.to_radians(),
        seed,
    }))
}

/// Mixes a seed with a salt (SplitMix64 finaliser) so independent random
/// choices draw from independent streams.
pub fn sub_seed(seed: u64, salt: u64) -> u64 {
    let mut z = seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn sphere(key: &str, s: &RawSphere, index: usize, seed: u64, cam: &CameraSpec) -> Check<Sphere> {
    let diameter = positive(&format!("{key}.diameter_mm"), s.diameter_mm)?;
    let radius_mm = diameter / 2.0;
    let k = |field: &str| format!("{key}.{field}");
    let position_mm = vec3(&k("position_mm"), s.position_mm)?;
    let velocity_mm_s = vec3(&k("velocity_mm_s"), s.velocity_mm_s.unwrap_or([0.0; 3]))?;
    let acceleration_mm_s2 = vec3(
        &k("acceleration_mm_s2"),
        s.acceleration_mm_s2.unwrap_or([0.0; 3]),
    )?;
    let world_from_body = match &s.orientation {
        None => DQuat::IDENTITY,
        Some(o) if o.random == Some(true) => {
            let mut rng = Pcg64Mcg::seed_from_u64(sub_seed(seed, 1000 + index as u64));
            placement::uniform_rotation(&mut rng)
        }
        Some(o) => {
            let axis = direction(&k("orientation.axis"), o.axis.unwrap_or([0.0, 0.0, 1.0]))?;
            let angle = finite(&k("orientation.angle_deg"), o.angle_deg.unwrap_or(0.0))?;
            DQuat::from_axis_angle(axis, angle.to_radians())
        }
    };
    let omega_rad_s = match (&s.omega_rad_s, &s.spin) {
        (Some(_), Some(_)) => return bad(k("spin"), "conflicts with omega_rad_s: give one"),
        (Some(w), None) => vec3(&k("omega_rad_s"), *w)?,
        (None, None) => DVec3::ZERO,
        (None, Some(sp)) => spin(&k("spin"), sp, cam)?,
    };
    let alpha_rad_s2 = vec3(
        &k("angular_acceleration_rad_s2"),
        s.angular_acceleration_rad_s2.unwrap_or([0.0; 3]),
    )?;
    let material = material(&k, &s.material, sub_seed(seed, 5000 + index as u64))?;
    let mut stickers = Vec::new();
    for (g, group) in s.stickers.iter().enumerate() {
        let gk = format!("{key}.stickers[{g}]");
        stickers.extend(sticker_group(
            &gk,
            group,
            g,
            radius_mm,
            sub_seed(seed, index as u64 * 64 + g as u64),
        )?);
    }
    Ok(Sphere {
        radius_mm,
        motion: Motion {
            position_mm,
            velocity_mm_s,
            acceleration_mm_s2,
            world_from_body,
            omega_rad_s,
            alpha_rad_s2,
        },
        material,
        stickers,
    })
}

/// A sphere's material (`k` names a field under the sphere's key; the
/// bumps are drawn from `bump_seed`).
fn material(k: &impl Fn(&str) -> String, m: &RawMaterial, bump_seed: u64) -> Check<Material> {
    let specular = non_negative(&k("material.specular"), m.specular.unwrap_or(0.0))?;
    Ok(Material {
        albedo: color(
            &k("material.albedo"),
            m.albedo.unwrap_or(RawColor::Grey(0.9)),
        )?,
        texture: texture(
            &k("material.texture"),
            m.texture.as_deref(),
            positive(
                &k("material.grain_scale_mm"),
                m.grain_scale_mm.unwrap_or(1.0),
            )?,
            non_negative(
                &k("material.grain_amplitude"),
                m.grain_amplitude.unwrap_or(0.12),
            )?
            .min(1.0),
        )?,
        specular,
        shininess: positive(&k("material.shininess"), m.shininess.unwrap_or(60.0))?,
        bumps: bumps(k, m, bump_seed)?,
    })
}

fn spin(key: &str, sp: &RawSpin, cam: &CameraSpec) -> Check<DVec3> {
    let polar = finite(&format!("{key}.polar_deg"), sp.polar_deg)?;
    if !(0.0..=180.0).contains(&polar) {
        return bad(
            format!("{key}.polar_deg"),
            format!("must be in 0..=180, got {polar}"),
        );
    }
    let azimuth = finite(&format!("{key}.azimuth_deg"), sp.azimuth_deg)?;
    let speed = match (sp.rad_s, sp.rpm, sp.deg_per_frame) {
        (Some(w), None, None) => finite(&format!("{key}.rad_s"), w)?,
        (None, Some(r), None) => finite(&format!("{key}.rpm"), r)? * std::f64::consts::TAU / 60.0,
        (None, None, Some(d)) => finite(&format!("{key}.deg_per_frame"), d)?.to_radians() * cam.fps,
        _ => return bad(key, "needs exactly one of rad_s, rpm, deg_per_frame"),
    };
    let axis_camera =
        crate::geom::axis_from_polar_azimuth(polar.to_radians(), azimuth.to_radians());
    Ok(cam.camera_from_world.inverse() * axis_camera * speed)
}

/// `[tolerance]`, with its defaults (5 % and 5° on the medians, worst
/// windows unchecked, every sphere measured).
fn tolerance(t: Option<&RawTolerance>, spheres: usize) -> Result<Tolerance, (String, String)> {
    let d = RawTolerance::default();
    let t = t.unwrap_or(&d);
    let mut expect = vec![t.expect.clone().unwrap_or_default(); spheres];
    for (k, names) in t.expect_sphere.iter().flatten() {
        let key = format!("tolerance.expect_sphere.{k}");
        match k.parse::<usize>() {
            Ok(i) if i < spheres => expect[i] = names.clone(),
            _ => return Err((key, format!("no sphere {k} (the scene has {spheres})"))),
        }
    }
    Ok(Tolerance {
        omega_rel: positive("tolerance.omega_percent", t.omega_percent.unwrap_or(5.0))? / 100.0,
        axis_rad: positive("tolerance.axis_deg", t.axis_deg.unwrap_or(5.0))?.to_radians(),
        worst_omega_rel: t
            .worst_omega_percent
            .map(|x| positive("tolerance.worst_omega_percent", x).map(|x| x / 100.0))
            .transpose()?,
        worst_axis_rad: t
            .worst_axis_deg
            .map(|x| positive("tolerance.worst_axis_deg", x).map(f64::to_radians))
            .transpose()?,
        expect,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{Scene, SceneErrorKind};

    const BASE: &str = r#"
[camera]
kind = "orthographic"
width = 64
height = 48
mm_per_px = 0.5
fps = 100
frames = 2
"#;

    fn err(extra: &str) -> (String, String) {
        let e = Scene::from_toml(&format!("{BASE}{extra}"), None).unwrap_err();
        match e.kind {
            SceneErrorKind::Invalid { key, message } => (key, message),
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn negative_diameter_names_its_key() {
        let (k, m) = err(
            "[[spheres]]\ndiameter_mm = 1\n[[spheres]]\ndiameter_mm = 1\n[[spheres]]\ndiameter_mm = -3\n",
        );
        assert_eq!(k, "spheres[2].diameter_mm");
        assert_eq!(m, "must be > 0, got -3");
    }

    #[test]
    fn jpeg_needs_an_8_bit_sensor_and_a_quality_of_1_to_100() {
        let (k, m) = err("[sensor]\nbit_depth = 12\njpeg_quality = 80\n");
        assert_eq!(k, "sensor.jpeg_quality");
        assert!(m.contains("bit_depth = 8"), "{m}");
        let (k, _) = err("[sensor]\njpeg_quality = 0\n");
        assert_eq!(k, "sensor.jpeg_quality");
        let ok = Scene::from_toml(&format!("{BASE}[sensor]\njpeg_quality = 80\n"), None).unwrap();
        assert_eq!(ok.sensor.jpeg_quality, Some(80));
    }

    #[test]
    fn nan_is_rejected() {
        let (k, m) = err("[[spheres]]\ndiameter_mm = nan\n");
        assert_eq!(k, "spheres[0].diameter_mm");
        assert!(m.contains("finite"), "{m}");
    }

    #[test]
    fn sticker_larger_than_sphere_is_rejected() {
        let (k, _) = err(
            "[[spheres]]\ndiameter_mm = 10\n[[spheres.stickers]]\ncount = 3\ndiameter_mm = 12\ncolor = [1, 0, 0]\n",
        );
        assert_eq!(k, "spheres[0].stickers[0].diameter_mm");
    }

    #[test]
    fn unknown_key_is_a_parse_error() {
        let e = Scene::from_toml(&format!("{BASE}[[spheres]]\ndiameter = 3\n"), None).unwrap_err();
        assert!(
            matches!(e.kind, SceneErrorKind::Parse(ref m) if m.contains("diameter")),
            "{e}"
        );
    }

    #[test]
    fn spin_in_rpm_becomes_rad_per_s_about_the_tilted_axis() {
        let s = Scene::from_toml(
            &format!("{BASE}[[spheres]]\ndiameter_mm = 10\nspin = {{ polar_deg = 90, azimuth_deg = 0, rpm = 60 }}\n"),
            None,
        )
        .unwrap();
        let w = s.spheres[0].motion.omega_rad_s;
        assert!(
            (w.x - std::f64::consts::TAU).abs() < 1e-12 && w.y.abs() < 1e-12 && w.z.abs() < 1e-9
        );
    }

    #[test]
    fn default_camera_frame_is_world_frame() {
        let s = Scene::from_toml(BASE, None).unwrap();
        let q = s.camera.camera_from_world;
        assert!(q.angle_between(glam::DQuat::IDENTITY) < 1e-12);
    }
}

//! The scene of one sweep trial, built as a [`RawScene`] value and checked
//! by the same validator as a user's scene file.
//!
//! Takes a config, a cell, a trial seed and the trial's [`Look`]; gives a
//! small orthographic scene (a frame just around the bead's path) with the
//! cell's rig on a randomly oriented bead, and the look's twins beside it.
//!
//! Trial values are rounded as trial scenes have always been stated
//! (positions and speeds to 0.1 µm, colours and light levels to 1e-3, the
//! light direction to 1e-4, exposure to 1 ns, twins' axes to 0.1°): far
//! below anything the measurement resolves, and kept so that every
//! published sweep number rebuilds bit for bit.

use super::grid::{Cell, SweepConfig};
use super::look::Look;
use crate::scene::raw::{
    RawBackground, RawCamera, RawColor, RawDirectional, RawLight, RawMaterial, RawOrientation,
    RawSensor, RawSphere, RawSpin, RawStickers, RawWall,
};
use crate::scene::{RawScene, Scene};

/// The failure name of a trial whose scene the validator refused (a config
/// whose ranges combine into an impossible scene): counted with the
/// measurement's failures, the trial unanswered, the sweep carrying on.
pub const SCENE_INVALID: &str = "scene_invalid";

/// Object-space pixel size of every trial camera, mm (any value works: the
/// scene is sized in pixels through it).
const MM_PER_PX: f64 = 0.1;

/// `x` rounded to `decimals` places as a decimal (the nearest double to the
/// printed value, which `(x * 10ⁿ).round() / 10ⁿ` is not always).
fn rounded(x: f64, decimals: usize) -> f64 {
    format!("{x:.decimals$}").parse().unwrap_or(x)
}

fn rounded3(v: [f64; 3], decimals: usize) -> [f64; 3] {
    v.map(|x| rounded(x, decimals))
}

/// The scene of one trial: the cell's rig in the trial's look (drawn from
/// the config's `[look]` ranges with the trial's seed).
pub fn trial_scene(cfg: &SweepConfig, cell: &Cell, seed: u64) -> Result<Scene, String> {
    trial_scene_with(cfg, cell, seed, &Look::draw(&cfg.look, seed))
}

/// [`trial_scene`] in a given look, over `SweepConfig::trial_frames`.
pub fn trial_scene_with(
    cfg: &SweepConfig,
    cell: &Cell,
    seed: u64,
    look: &Look,
) -> Result<Scene, String> {
    trial_scene_frames(cfg, cell, seed, look, cfg.trial_frames())
}

/// The slow take of a trial's ball (the same ball, look and axis at
/// [`SweepConfig::learn_deg_per_frame`], [`SweepConfig::learn_frames`]
/// frames) that the `learned` mode learns its layout from.
pub fn slow_spin_scene(
    cfg: &SweepConfig,
    cell: &Cell,
    seed: u64,
    look: &Look,
) -> Result<Scene, String> {
    let slow = Cell {
        deg_per_frame: cfg.learn_deg_per_frame,
        ..*cell
    };
    trial_scene_frames(cfg, &slow, seed, look, cfg.learn_frames)
}

/// [`trial_scene_with`] over `frames` frames.
fn trial_scene_frames(
    cfg: &SweepConfig,
    cell: &Cell,
    seed: u64,
    look: &Look,
    frames: u32,
) -> Result<Scene, String> {
    Scene::from_raw(trial_raw(cfg, cell, seed, look, frames), Some("trial"))
        .map_err(|e| e.to_string())
}

/// The bead's path, unrounded: where it starts (mm, world) and its
/// velocity (mm/s).
struct Path {
    start: [f64; 2],
    velocity: [f64; 2],
}

impl Path {
    /// The velocity as the scene states it.
    fn moving(&self) -> [f64; 3] {
        [
            rounded(self.velocity[0], 4),
            rounded(self.velocity[1], 4),
            0.0,
        ]
    }
}

/// The raw scene of a trial over `frames` frames.
fn trial_raw(cfg: &SweepConfig, cell: &Cell, seed: u64, look: &Look, frames: u32) -> RawScene {
    let diameter = 2.0 * cell.radius_px * MM_PER_PX;
    // A frame just around the sphere's path; it passes the centre mid-way.
    let (vu, vv) = (look.velocity_px[0], look.velocity_px[1]);
    let travel = frames as f64 * vu.hypot(vv);
    let size = (2.0 * cell.radius_px + 24.0 + travel).ceil() as i64;
    let half = 0.5 * (frames as f64 - 1.0);
    // (World y is up, image v down.)
    let path = Path {
        start: [-vu * half * MM_PER_PX, vv * half * MM_PER_PX],
        velocity: [vu * MM_PER_PX * cfg.fps, -vv * MM_PER_PX * cfg.fps],
    };
    // Motion blur: enough time samples (at most 3, for the sweep's time)
    // that the fastest surface point moves about a pixel between them.
    let blur_px =
        look.exposure_share * (cell.deg_per_frame.to_radians() * cell.radius_px + vu.hypot(vv));
    let time_samples = (blur_px.ceil() as i64).clamp(1, 3);
    let wall = look.wall.then(|| RawWall {
        point_mm: [0.0, 0.0, rounded(-1.5 * diameter, 3)],
        normal: [0.0, 0.0, 1.0],
        color: RawColor::Grey(rounded((look.background + 0.3).min(0.9), 3)),
        texture: Some("grain".to_string()),
        scale_mm: Some(rounded(0.08 * diameter, 3)),
    });
    let at = path.start.map(|x| rounded(x, 4));
    let mut spheres = vec![RawSphere {
        velocity_mm_s: Some(path.moving()),
        ..bead(
            cfg,
            cell,
            look,
            diameter,
            at,
            (cell.polar_deg, cell.azimuth_deg),
        )
    }];
    spheres.extend(neighbours(cfg, cell, look, diameter, &path));
    RawScene {
        name: None,
        seed: Some(seed),
        camera: RawCamera {
            fps: cfg.fps,
            exposure_s: Some(rounded(look.exposure_share / cfg.fps, 9)),
            frames: frames as i64,
            dropped_frames: None,
            ..trial_camera(look, diameter, size)
        },
        light: RawLight {
            ambient: Some(RawColor::Grey(rounded(look.ambient, 3))),
            directional: vec![RawDirectional {
                direction: rounded3(look.light, 4),
                intensity: RawColor::Grey(rounded(1.0 - look.ambient, 3)),
            }],
            point: Vec::new(),
        },
        background: RawBackground {
            color: Some(RawColor::Grey(rounded(look.background, 3))),
            wall,
        },
        spheres,
        sensor: RawSensor {
            supersampling: Some(2),
            time_samples: Some(time_samples),
            read_noise_dn: Some(cell.noise_dn),
            jpeg_quality: look.jpeg.map(i64::from),
            defocus_sigma_px: look.defocus.map(|d| rounded(d, 3)),
            seed: Some(seed),
            ..RawSensor::default()
        },
        tolerance: None,
    }
}

/// Pixel pitch of a trial's pinhole camera, mm (any value works: the focal
/// length follows from it).
const PITCH_MM: f64 = 0.01;

/// A trial's camera (fps, exposure and frames left for the caller): the
/// telecentric one, `size` pixels square; or through the look's pinhole,
/// `distance_radii` ball radii from the ball, with the magnification at the
/// ball the telecentric camera's, aimed so that the ball lies
/// `off_axis_deg` right of the optical axis in a frame widened to hold it
/// (the principal point stays at the image centre).
fn trial_camera(look: &Look, diameter: f64, size: i64) -> RawCamera {
    let base = RawCamera {
        kind: "orthographic".to_string(),
        width: size,
        height: size,
        mm_per_px: Some(MM_PER_PX),
        focal_length_mm: None,
        pixel_pitch_mm: None,
        position_mm: None,
        look_at_mm: None,
        up: None,
        fps: 0.0,
        exposure_s: None,
        frames: 0,
        dropped_frames: None,
    };
    let Some((radii, off_deg)) = look.lens else {
        return base;
    };
    let distance = rounded(radii * 0.5 * diameter, 3);
    let focal_px = distance / MM_PER_PX;
    let tan = off_deg.to_radians().tan();
    let offset_px = focal_px * tan;
    RawCamera {
        kind: "perspective".to_string(),
        width: size + 2 * offset_px.ceil() as i64,
        mm_per_px: None,
        focal_length_mm: Some(rounded(focal_px * PITCH_MM, 6)),
        pixel_pitch_mm: Some(PITCH_MM),
        position_mm: Some([0.0, 0.0, distance]),
        look_at_mm: Some([rounded(-distance * tan, 4), 0.0, 0.0]),
        ..base
    }
}

/// One bead of the trial's kind at `position` (mm), spinning about the axis
/// `(polar, azimuth)` (degrees, camera frame) at the cell's speed, at rest.
fn bead(
    cfg: &SweepConfig,
    cell: &Cell,
    look: &Look,
    diameter: f64,
    position: [f64; 2],
    (polar_deg, azimuth_deg): (f64, f64),
) -> RawSphere {
    RawSphere {
        diameter_mm: diameter,
        position_mm: [position[0], position[1], 0.0],
        velocity_mm_s: None,
        acceleration_mm_s2: None,
        orientation: Some(RawOrientation {
            axis: None,
            angle_deg: None,
            random: Some(true),
        }),
        omega_rad_s: None,
        spin: Some(RawSpin {
            polar_deg,
            azimuth_deg,
            rad_s: None,
            rpm: None,
            deg_per_frame: Some(cell.deg_per_frame),
        }),
        angular_acceleration_rad_s2: None,
        material: RawMaterial {
            albedo: Some(RawColor::Rgb(rounded3(look.sphere_rgb, 4))),
            bump_deg: Some(rounded(look.bump_deg, 3)),
            bump_scale_deg: Some(15.0),
            ..RawMaterial::default()
        },
        stickers: vec![RawStickers {
            count: Some(cell.sticker_count as i64),
            layout: Some(cfg.sticker_layout.clone()),
            directions: None,
            diameter_mm: Some(look.pen.map_or(cell.sticker_size, |p| rounded(p.1, 4)) * diameter),
            angular_radius_deg: None,
            color: RawColor::Rgb(rounded3(look.mark_rgb, 4)),
            stroke_deg: look.pen.map(|p| rounded(p.0, 1)),
            seed: None,
        }],
    }
}

/// The trial's other beads: the measured bead's twins (size, surface,
/// marks, speed, translation) touching it or a little apart at the look's
/// angles, each spinning about its own axis.
fn neighbours(
    cfg: &SweepConfig,
    cell: &Cell,
    look: &Look,
    diameter: f64,
    path: &Path,
) -> Vec<RawSphere> {
    look.neighbours
        .iter()
        .map(|(angle, gap)| {
            let (sin, cos) = angle.to_radians().sin_cos();
            let d = diameter * (1.0 + gap);
            let at = [path.start[0] + d * cos, path.start[1] + d * sin].map(|x| rounded(x, 4));
            let axis = (
                rounded((angle * 7.0) % 90.0, 1),
                rounded((angle * 13.0) % 360.0, 1),
            );
            RawSphere {
                velocity_mm_s: Some(path.moving()),
                ..bead(cfg, cell, look, diameter, at, axis)
            }
        })
        .collect()
}

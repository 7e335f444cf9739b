//! Scenes: spheres, stickers, motion, camera, lights and sensor, as a rig is
//! described by an experimentalist.
//!
//! Takes a TOML file (or a [`raw::RawScene`] built in code), gives a
//! validated [`Scene`] whose every number is in range. Knows nothing about
//! images: projection lives in [`crate::render::camera`].

pub mod motion;
pub mod placement;
pub mod raw;
mod validate;

pub use validate::sub_seed;

use std::fmt;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec2, DVec3};

use crate::geom::{Intrinsics, Pinhole, principal_point};

pub use motion::Motion;
pub use raw::RawScene;

/// Projection model of the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Parallel rays; `mm_per_px` is the size of one pixel on the object.
    Orthographic {
        /// Object-side pixel size, mm.
        mm_per_px: f64,
    },
    /// Pinhole camera.
    Perspective {
        /// Focal length, mm.
        focal_length_mm: f64,
        /// Sensor pixel pitch, mm.
        pixel_pitch_mm: f64,
    },
}

/// The camera as the scene file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSpec {
    /// Projection model.
    pub projection: Projection,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Camera position, mm (world).
    pub position_mm: DVec3,
    /// Rotation taking world vectors to camera vectors.
    pub camera_from_world: DQuat,
    /// Frame rate, frames per second.
    pub fps: f64,
    /// Exposure per frame, s; `0 ≤ exposure ≤ 1/fps`.
    pub exposure_s: f64,
    /// Number of frames.
    pub frames: u32,
    /// Frames the camera dropped (sorted): not written, no truth rows.
    pub dropped: Vec<u32>,
}

impl CameraSpec {
    /// Start time of frame `index`'s exposure, s.
    pub(crate) fn frame_start_s(&self, index: u32) -> f64 {
        index as f64 / self.fps
    }

    /// Whether frame `index` is written (not one of the dropped frames).
    pub fn is_written(&self, index: u32) -> bool {
        self.dropped.binary_search(&index).is_err()
    }

    /// The time a frame's ground truth refers to: the middle of its exposure, s.
    pub fn frame_time_s(&self, index: u32) -> f64 {
        self.frame_start_s(index) + 0.5 * self.exposure_s
    }

    /// The camera's intrinsics (principal point at the image centre, see
    /// [`crate::geom`]); a perspective camera's in mm.
    pub fn intrinsics(&self) -> Intrinsics {
        let (cx, cy) = principal_point(self.width, self.height);
        let principal = DVec2::new(cx, cy);
        match self.projection {
            Projection::Orthographic { mm_per_px } => Intrinsics::Orthographic {
                mm_per_px,
                principal,
            },
            Projection::Perspective {
                focal_length_mm,
                pixel_pitch_mm,
            } => Intrinsics::Pinhole(Pinhole {
                focal: focal_length_mm,
                pitch: pixel_pitch_mm,
                principal,
            }),
        }
    }
}

/// A light source; vectors in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Light at infinity.
    Directional {
        /// Unit direction from the surface toward the light.
        direction: DVec3,
        /// Irradiance (linear RGB).
        intensity: DVec3,
    },
    /// Point light, inverse-square falloff.
    Point {
        /// Position, mm.
        position_mm: DVec3,
        /// Irradiance at 100 mm (linear RGB).
        intensity: DVec3,
    },
}

/// Ambient plus a list of lights.
#[derive(Debug, Clone, PartialEq)]
pub struct Lighting {
    /// Ambient irradiance (linear RGB).
    pub ambient: DVec3,
    /// The lights.
    pub lights: Vec<Light>,
}

/// Procedural texture of a plane or sphere surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Texture {
    /// Plain albedo.
    None,
    /// Alternating squares of `scale_mm`, the darker at 55 % albedo.
    Checker {
        /// Square size, mm.
        scale_mm: f64,
    },
    /// Value noise of cell size `scale_mm`, albedo varying by ±`amplitude`.
    Grain {
        /// Cell size, mm.
        scale_mm: f64,
        /// Relative albedo variation, 0–1.
        amplitude: f64,
    },
}

/// Background: a flat colour, optionally a lit textured plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Background {
    /// Colour of rays that hit nothing.
    pub color: DVec3,
    /// Optional wall plane.
    pub wall: Option<Wall>,
}

/// A textured plane (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// A point on the plane, mm.
    pub point_mm: DVec3,
    /// Unit normal toward the camera side.
    pub normal: DVec3,
    /// Albedo.
    pub color: DVec3,
    /// Texture.
    pub texture: Texture,
}

/// Surface material of a sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Albedo (linear RGB, 0–1).
    pub albedo: DVec3,
    /// Body-fixed texture (rotates with the sphere).
    pub texture: Texture,
    /// Blinn–Phong specular strength (0 = matte).
    pub specular: f64,
    /// Blinn–Phong exponent.
    pub shininess: f64,
    /// Normal perturbation of a bumpy surface (none: smooth).
    pub bumps: Option<Bumps>,
}

/// A bumpy surface: the normal tilted by a smooth random field fixed to the
/// body (see [`crate::render::bumps`]). Shading and the shaded outline are
/// imperfect; the geometric outline stays a circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bumps {
    /// Rms tilt of the normal, rad.
    pub tilt_rad: f64,
    /// Angular size of one bump seen from the centre, rad.
    pub scale_rad: f64,
    /// Seed of the field.
    pub seed: u64,
}

/// One sticker: a spherical cap glued on the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Sticker {
    /// Unit direction of the cap centre, body frame.
    pub direction: DVec3,
    /// Angular radius of the cap seen from the sphere centre, rad, in (0, 1).
    /// A sticker of surface diameter D on a sphere of radius R has D/(2R).
    pub angular_radius: f64,
    /// Albedo (linear RGB).
    pub color: DVec3,
    /// Index of the `[[spheres.stickers]]` group it came from.
    pub group: usize,
}

/// One sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct Sphere {
    /// Radius, mm.
    pub radius_mm: f64,
    /// Rigid motion.
    pub motion: Motion,
    /// Base material.
    pub material: Material,
    /// Stickers.
    pub stickers: Vec<Sticker>,
}

/// The sensor model (applied after the optics).
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// n for n × n stratified samples per pixel, 1–16.
    pub supersampling: u32,
    /// Time samples over the exposure, 1–64.
    pub time_samples: u32,
    /// Shade pixels wholly inside one smooth region once (see
    /// [`crate::render::trace`]); `false` samples every pixel `n × n` times.
    pub adaptive_sampling: bool,
    /// Read noise σ, output DN.
    pub read_noise_dn: f64,
    /// Electrons from a radiance-1 pixel at gain 1 (0 = no shot noise).
    pub full_well_e: f64,
    /// Analog gain.
    pub gain: f64,
    /// 8, 10, 12, 14 or 16.
    pub bit_depth: u8,
    /// One luminance sample per pixel (written as grey images).
    pub monochrome: bool,
    /// Bayer RGGB mosaic with bilinear demosaicing.
    pub bayer: bool,
    /// Gaussian defocus σ, pixels.
    pub defocus_sigma_px: f64,
    /// JPEG quality each frame is stored at (1-100; `None`: lossless).
    pub jpeg_quality: Option<u8>,
    /// Seed of noise and jitter.
    pub seed: u64,
}

impl Sensor {
    /// Largest digital number, `2^bit_depth − 1`.
    pub fn max_dn(&self) -> f64 {
        ((1u32 << self.bit_depth) - 1) as f64
    }
}

/// What `spinbench verify` demands of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerance {
    /// Largest median relative |ω| error, as a fraction.
    pub omega_rel: f64,
    /// Largest median axis error, rad.
    pub axis_rad: f64,
    /// Largest worst-window relative |ω| error, if checked.
    pub worst_omega_rel: Option<f64>,
    /// Largest worst-window axis error, rad, if checked.
    pub worst_axis_rad: Option<f64>,
    /// Failure names every window must end with, per sphere index (empty:
    /// the sphere must be measured).
    pub expect: Vec<Vec<String>>,
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Name (the file stem if the file gives none).
    pub name: String,
    /// Scene seed.
    pub seed: u64,
    /// Camera.
    pub camera: CameraSpec,
    /// Lights.
    pub lighting: Lighting,
    /// Background.
    pub background: Background,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Sensor.
    pub sensor: Sensor,
    /// Verify tolerance.
    pub tolerance: Tolerance,
    /// The raw form this scene was built from (written out beside renders).
    pub raw: RawScene,
}

/// What went wrong with a scene.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneErrorKind {
    /// Occurs when the file cannot be read.
    Io(String),
    /// Occurs when the text is not TOML or does not match the scene schema
    /// (unknown key, wrong type).
    Parse(String),
    /// Occurs when a value is out of its documented range; carries the key
    /// and a message with the offending value.
    Invalid {
        /// Dotted key, e.g. `spheres[2].diameter_mm`.
        key: String,
        /// What is wrong, e.g. `must be > 0, got -3`.
        message: String,
    },
}

/// A scene error: the file (if any) plus what went wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file, if the scene came from one.
    pub file: Option<PathBuf>,
    /// The failure.
    pub kind: SceneErrorKind,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self
            .file
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<scene>".into());
        match &self.kind {
            SceneErrorKind::Io(e) => write!(f, "{file}: cannot read scene: {e}"),
            SceneErrorKind::Parse(e) => write!(f, "{file}: {}", e.trim_end()),
            SceneErrorKind::Invalid { key, message } => write!(f, "{file}: {key} {message}"),
        }
    }
}

impl std::error::Error for SceneError {}

impl Scene {
    /// Reads, parses and validates a scene file.
    ///
    /// # Errors
    /// [`SceneError`] naming the file, and the key for out-of-range values.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: Some(path.to_path_buf()),
            kind: SceneErrorKind::Io(e.to_string()),
        })?;
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        Scene::from_toml(&text, stem.as_deref()).map_err(|mut e| {
            e.file = Some(path.to_path_buf());
            e
        })
    }

    /// Parses and validates scene text; `default_name` names a scene that
    /// gives no `name`.
    ///
    /// # Errors
    /// [`SceneError`] with `file = None`.
    pub fn from_toml(text: &str, default_name: Option<&str>) -> Result<Scene, SceneError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| SceneError {
            file: None,
            kind: SceneErrorKind::Parse(e.to_string()),
        })?;
        Scene::from_raw(raw, default_name)
    }

    /// Validates a raw scene.
    ///
    /// # Errors
    /// [`SceneError`] with `file = None` and the offending key.
    pub(crate) fn from_raw(raw: RawScene, default_name: Option<&str>) -> Result<Scene, SceneError> {
        validate::validate(raw, default_name).map_err(|(key, message)| SceneError {
            file: None,
            kind: SceneErrorKind::Invalid { key, message },
        })
    }

    /// The scene cut to its first `n` frames (at least 1, at most the
    /// scene's own count); the copy written beside the frames says the same.
    pub fn first_frames(mut self, n: u32) -> Scene {
        let n = n.clamp(1, self.camera.frames);
        self.camera.frames = n;
        self.raw.camera.frames = n as i64;
        self
    }

    /// The scene as TOML (the copy written beside rendered frames).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.raw).unwrap_or_default()
    }

    /// Angular velocity of sphere `i` at time `t`, rad/s, in the camera frame.
    pub fn omega_camera(&self, i: usize, t: f64) -> DVec3 {
        self.camera.camera_from_world * self.spheres[i].motion.omega(t)
    }
}

//! The scene file as written: TOML parsed into plain structs, not yet checked.
//!
//! Every number is kept as `f64`/`i64` so that validation (in
//! `validate`) can report a bad value with its key, instead of serde
//! failing on a type. Unknown keys are rejected so typos are caught.
//! The same structs serialise back to TOML for the copy of the scene written
//! beside rendered frames, and the sweep builds scenes through them too, so
//! every scene passes one validator.

use serde::{Deserialize, Serialize};

/// A colour in linear RGB reflectance or intensity, each channel usually in
/// `[0, 1]`; a single number means grey.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RawColor {
    /// The same value on all three channels.
    Grey(f64),
    /// `[r, g, b]`.
    Rgb([f64; 3]),
}

impl RawColor {
    /// The colour as `[r, g, b]`.
    pub fn rgb(self) -> [f64; 3] {
        match self {
            RawColor::Grey(g) => [g, g, g],
            RawColor::Rgb(c) => c,
        }
    }
}

/// Top level of a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    /// Human name of the situation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Seed for every random choice the scene leaves open (sticker layouts,
    /// random orientations). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The camera.
    pub camera: RawCamera,
    /// The lights.
    #[serde(default)]
    pub light: RawLight,
    /// What rays that miss every sphere see.
    #[serde(default)]
    pub background: RawBackground,
    /// The spheres.
    #[serde(default)]
    pub spheres: Vec<RawSphere>,
    /// The sensor model.
    #[serde(default)]
    pub sensor: RawSensor,
    /// Accuracy `spinbench verify` demands on this scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<RawTolerance>,
}

/// `[camera]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    /// `"orthographic"` or `"perspective"`.
    pub kind: String,
    /// Image width in pixels.
    pub width: i64,
    /// Image height in pixels.
    pub height: i64,
    /// Orthographic: size of one pixel on the object, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mm_per_px: Option<f64>,
    /// Perspective: focal length, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_length_mm: Option<f64>,
    /// Perspective: sensor pixel pitch, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pixel_pitch_mm: Option<f64>,
    /// Camera position in the world, mm. Default `[0, 0, 1000]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_mm: Option<[f64; 3]>,
    /// Point the camera looks at, mm. Default the world origin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at_mm: Option<[f64; 3]>,
    /// World direction that appears up in the image. Default `[0, 1, 0]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<[f64; 3]>,
    /// Frames per second.
    pub fps: f64,
    /// Exposure time per frame, s (0 = instantaneous, no motion blur).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure_s: Option<f64>,
    /// Number of frames in the sequence.
    pub frames: i64,
    /// Frames the camera dropped: not written, so the written numbering
    /// has gaps (their truth rows are missing too). Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dropped_frames: Option<Vec<i64>>,
}

/// `[light]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLight {
    /// Ambient light, added to every lit surface. Default 0.15.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ambient: Option<RawColor>,
    /// `[[light.directional]]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub directional: Vec<RawDirectional>,
    /// `[[light.point]]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub point: Vec<RawPoint>,
}

impl Default for RawLight {
    fn default() -> Self {
        RawLight {
            ambient: None,
            directional: vec![RawDirectional {
                direction: [-0.3, 0.5, 1.0],
                intensity: RawColor::Grey(0.85),
            }],
            point: Vec::new(),
        }
    }
}

/// `[[light.directional]]`: a light at infinity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDirectional {
    /// World direction from the surface toward the light (need not be unit).
    pub direction: [f64; 3],
    /// Irradiance on a surface facing the light.
    pub intensity: RawColor,
}

/// `[[light.point]]`: a point light with inverse-square falloff.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPoint {
    /// World position, mm.
    pub position_mm: [f64; 3],
    /// Irradiance on a facing surface 100 mm from the light.
    pub intensity: RawColor,
}

/// `[background]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBackground {
    /// Colour seen by rays that hit nothing. Default 0.05 (near black).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<RawColor>,
    /// An optional lit, textured plane behind (or beside) the spheres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall: Option<RawWall>,
}

/// `[background.wall]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWall {
    /// A point on the plane, mm (world).
    pub point_mm: [f64; 3],
    /// Plane normal (world), pointing to the side the camera is on.
    pub normal: [f64; 3],
    /// Albedo.
    pub color: RawColor,
    /// `"none"`, `"checker"` or `"grain"`. Default `"checker"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// Size of a checker square or grain cell, mm. Default 5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_mm: Option<f64>,
}

/// `[[spheres]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSphere {
    /// Diameter, mm.
    pub diameter_mm: f64,
    /// Centre at t = 0, mm (world).
    #[serde(default)]
    pub position_mm: [f64; 3],
    /// Velocity, mm/s (world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_mm_s: Option<[f64; 3]>,
    /// Acceleration, mm/s² (world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_mm_s2: Option<[f64; 3]>,
    /// Initial orientation `world_from_body` as axis and angle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<RawOrientation>,
    /// Angular velocity at t = 0 as a world vector, rad/s. Give this or `spin`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_rad_s: Option<[f64; 3]>,
    /// Angular velocity at t = 0 as an axis relative to the camera plus a speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spin: Option<RawSpin>,
    /// Constant angular acceleration, rad/s² (world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angular_acceleration_rad_s2: Option<[f64; 3]>,
    /// Surface material.
    #[serde(default)]
    pub material: RawMaterial,
    /// `[[spheres.stickers]]`: groups of stickers, each of one size and colour.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stickers: Vec<RawStickers>,
}

/// Initial orientation as a rotation of `angle_deg` about `axis` (world).
/// `random = true` draws a uniform random orientation from the scene seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrientation {
    /// Rotation axis (need not be unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// Rotation angle, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// Draw a uniform random orientation from the scene seed instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<bool>,
}

/// Spin given as an axis relative to the camera and a speed; exactly one of
/// `rad_s`, `rpm` and `deg_per_frame` must be given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpin {
    /// Angle of the axis from the optical axis (camera +z), degrees, 0–180.
    pub polar_deg: f64,
    /// Azimuth of the axis from camera +x toward +y, degrees.
    #[serde(default)]
    pub azimuth_deg: f64,
    /// Speed, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rad_s: Option<f64>,
    /// Speed, revolutions per minute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm: Option<f64>,
    /// Speed, degrees per frame at the camera's fps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deg_per_frame: Option<f64>,
}

/// `[spheres.material]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMaterial {
    /// Base albedo. Default 0.9 (white).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub albedo: Option<RawColor>,
    /// `"none"` or `"grain"` (Styrofoam-like beads). Default `"none"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// Relative albedo variation of the grain, 0–1. Default 0.12.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grain_amplitude: Option<f64>,
    /// Size of one grain cell on the surface, mm. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grain_scale_mm: Option<f64>,
    /// Specular (Blinn–Phong) strength, 0 = matte. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<f64>,
    /// Blinn–Phong exponent; larger is a tighter highlight. Default 60.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shininess: Option<f64>,
    /// A bumpy surface: rms tilt of the surface normal, degrees (0–30).
    /// Default 0 (smooth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bump_deg: Option<f64>,
    /// Size of one bump seen from the sphere centre, degrees (1–90).
    /// Default 15.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bump_scale_deg: Option<f64>,
}

/// `[[spheres.stickers]]`: a group of stickers of one size and colour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStickers {
    /// Number of stickers (for `fibonacci`, `random` and `spread`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<i64>,
    /// `"fibonacci"` (near uniform), `"random"` (seeded, independent: may
    /// touch), `"spread"` (seeded, never closer than 0.6 × the even
    /// spacing) or `"explicit"`.
    /// Default `"fibonacci"`, or `"explicit"` when `directions` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<String>,
    /// Body-frame directions of the sticker centres (for `explicit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub directions: Option<Vec<[f64; 3]>>,
    /// Sticker diameter measured along the surface, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter_mm: Option<f64>,
    /// Sticker angular radius seen from the sphere centre, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angular_radius_deg: Option<f64>,
    /// Sticker albedo.
    pub color: RawColor,
    /// Each mark a pen stroke instead of a round sticker: an arc this many
    /// degrees long through the mark's centre (along a great circle turned
    /// at a seeded angle, bent by a seeded wobble of up to half the pen's
    /// width), as wide as `diameter_mm` (or twice `angular_radius_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stroke_deg: Option<f64>,
    /// Seed for the `random` layout (default: derived from the scene seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// `[sensor]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    /// n for n × n stratified samples per pixel. Default 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supersampling: Option<i64>,
    /// Time samples over the exposure (motion blur). Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_samples: Option<i64>,
    /// Shade pixels wholly inside one smooth region with a single ray.
    /// Default true; false forces n × n samples everywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive_sampling: Option<bool>,
    /// Read noise σ in output digital numbers (DN). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub read_noise_dn: Option<f64>,
    /// Electrons collected from a white (radiance 1) pixel at gain 1; sets
    /// photon shot noise. 0 = no shot noise. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub full_well_e: Option<f64>,
    /// Analog gain applied to the signal before quantisation. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// 8, 10, 12, 14 or 16. Default 8. 10–14 bits are written in 16-bit
    /// files with their own white level (as high-speed cameras store them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bit_depth: Option<i64>,
    /// A monochrome sensor: one luminance sample per pixel, written as grey
    /// images. Default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monochrome: Option<bool>,
    /// Bayer RGGB mosaic then bilinear demosaicing. Default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bayer: Option<bool>,
    /// Gaussian defocus blur σ, pixels. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub defocus_sigma_px: Option<f64>,
    /// The camera stores each frame as a JPEG of this quality (1-100, 8-bit
    /// sensors), as webcams, phones and MJPEG cameras do: the frames carry
    /// its blocks and ringing. Default none (lossless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jpeg_quality: Option<i64>,
    /// Seed of the sensor noise and sample jitter (default: the scene seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// `[tolerance]`: what `spinbench verify` accepts.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTolerance {
    /// Largest accepted median relative |ω| error, percent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_percent: Option<f64>,
    /// Largest accepted median axis error, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis_deg: Option<f64>,
    /// Largest accepted worst-window relative |ω| error, percent (default:
    /// not checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_omega_percent: Option<f64>,
    /// Largest accepted worst-window axis error, degrees (default: not
    /// checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_axis_deg: Option<f64>,
    /// A scene built to fail: the failure names every window must end
    /// with (e.g. `["track_ambiguous"]`), for every sphere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expect: Option<Vec<String>>,
    /// The same for single spheres, by index (`expect_sphere = { 6 =
    /// ["sticker_at_limb"] }`), over `expect`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expect_sphere: Option<std::collections::BTreeMap<String, Vec<String>>>,
}

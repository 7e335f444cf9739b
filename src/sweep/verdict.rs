//! What `verify` decides, as library functions (the CLI prints them; tests
//! and the sweep call them too): the stickers an experimentalist would name
//! for a scene, the lift its camera implies, and the per-sphere verdict
//! against the scene's tolerance.

use crate::geom::{Intrinsics, Pinhole};
use crate::measure::lift::Lifter;
use crate::measure::stickers::kind::StickerKind;
use crate::scene::Scene;

use super::compare::{Compared, failure_counts, median};

/// The marks glued on the scene's spheres, as a user would name them: each
/// sticker colour in 8-bit units (grey ones as `dark` / `bright`), once.
pub fn scene_stickers(scene: &Scene) -> Vec<StickerKind> {
    let lum = |c: glam::DVec3| 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
    let mut out = Vec::new();
    for s in &scene.spheres {
        for k in &s.stickers {
            let c = if scene.sensor.monochrome {
                // A grey camera sees only levels: a mark darker or brighter
                // than the ball it is glued on.
                if lum(k.color) < lum(s.material.albedo) {
                    StickerKind::Dark
                } else {
                    StickerKind::Bright
                }
            } else {
                StickerKind::from_rgb([
                    (k.color.x * 255.0) as f32,
                    (k.color.y * 255.0) as f32,
                    (k.color.z * 255.0) as f32,
                ])
            };
            if !out.contains(&c) {
                out.push(c);
            }
        }
    }
    out
}

/// The lift for a scene's frames: a given focal length (pixels) is a
/// pinhole about the frame's centre; else a perspective scene's own
/// intrinsics (the experimentalist knows their rig), else orthographic.
pub fn scene_lifter(scene: &Scene, focal_px: Option<f64>) -> Lifter {
    match (focal_px, scene.camera.intrinsics()) {
        (Some(focal_px), k) => Lifter::Pinhole(Pinhole::from_focal_px(focal_px, k.principal())),
        // In pixels, as a calibration states it.
        (None, Intrinsics::Pinhole(camera)) => Lifter::Pinhole(camera.in_pixels()),
        (None, Intrinsics::Orthographic { .. }) => Lifter::Orthographic,
    }
}

/// The median and the largest of a sphere's window errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// The median.
    pub median: f64,
    /// The largest.
    pub max: f64,
}

/// One sphere's windows against the scene's tolerance.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereVerdict {
    /// Truth sphere index.
    pub sphere: usize,
    /// Windows matched to it.
    pub windows: usize,
    /// Windows answered `ok` (within the tolerance they claim; `uncertain`
    /// ones are counted with the failures, and their values are not
    /// judged: they do not claim the tolerance).
    pub ok: usize,
    /// Relative |ω| error of those (fractions).
    pub speed_error: Option<Errors>,
    /// Axis error of those, degrees.
    pub axis_error_deg: Option<Errors>,
    /// Failed windows by failure name, in order of first appearance.
    pub failures: Vec<(&'static str, usize)>,
    /// The failures the scene expects of this sphere (empty: it must be
    /// measured).
    pub expected: Vec<String>,
    /// As the scene demands: every window failing as expected, or both
    /// medians (and the worst windows, where the scene bounds them) within
    /// the tolerance.
    pub pass: bool,
}

/// The options `verify` measures `scene` with, from the user's settings:
/// the marks named (none: the scene's own colours, which the
/// experimentalist knows), the scene's lens (or the focal length given)
/// and no focal estimate.
///
/// # Errors
/// The first setting refused.
pub fn verify_options(
    scene: &Scene,
    settings: &crate::measure::Settings,
) -> Result<crate::measure::MeasureOptions, crate::measure::SettingError> {
    let mut kinds = settings.sticker_kinds()?;
    if kinds.is_empty() {
        kinds = scene_stickers(scene);
    }
    let mut opts = settings.options_with(kinds)?;
    opts.lifter = scene_lifter(scene, settings.focal()?);
    opts.estimate_focal = false;
    Ok(opts)
}

/// The verdict for each of the scene's spheres against the scene's
/// `[tolerance]`.
pub fn verdicts(scene: &Scene, compared: &[Compared]) -> Vec<SphereVerdict> {
    (0..scene.spheres.len())
        .map(|k| {
            let mine: Vec<Compared> = compared
                .iter()
                .filter(|c| c.truth_sphere == Some(k))
                .cloned()
                .collect();
            let speed: Vec<f64> = mine
                .iter()
                .filter(|c| c.result.is_ok())
                .filter_map(|c| c.speed_error.map(f64::abs))
                .collect();
            let axis: Vec<f64> = mine
                .iter()
                .filter(|c| c.result.is_ok())
                .filter_map(|c| c.axis_error.map(f64::to_degrees))
                .collect();
            let spread = |v: &[f64]| {
                median(v).map(|median| Errors {
                    median,
                    max: v.iter().copied().fold(median, f64::max),
                })
            };
            let (speed_error, axis_error_deg) = (spread(&speed), spread(&axis));
            let t = &scene.tolerance;
            let expected = t.expect.get(k).filter(|e| !e.is_empty());
            let pass = match expected {
                // Built to fail: every window fails (or is uncertain), each
                // as expected.
                Some(names) => {
                    !mine.is_empty()
                        && mine.iter().all(|c| {
                            let status = c.result.status();
                            status != "ok" && names.iter().any(|n| n == status)
                        })
                }
                None => matches!((speed_error, axis_error_deg),
                    (Some(s), Some(a))
                        if s.median <= t.omega_rel
                            && a.median <= t.axis_rad.to_degrees()
                            && t.worst_omega_rel.is_none_or(|w| s.max <= w)
                            && t.worst_axis_rad.is_none_or(|w| a.max <= w.to_degrees())),
            };
            SphereVerdict {
                sphere: k,
                windows: mine.len(),
                ok: speed.len(),
                speed_error,
                axis_error_deg,
                failures: failure_counts(&mine),
                expected: expected.cloned().unwrap_or_default(),
                pass,
            }
        })
        .collect()
}

//! Shared builders for test scenes and image statistics.

use spinbench::frame::{Frame, Samples};
use spinbench::scene::Scene;
use spinbench::sweep::compare::{Compared, median};

/// A scene from TOML text; panics with the error (tests only).
pub fn scene(text: &str) -> Scene {
    match Scene::from_toml(text, Some("test")) {
        Ok(s) => s,
        Err(e) => panic!("test scene invalid: {e}"),
    }
}

/// Orthographic camera section: non-square by default in the tests.
pub fn ortho(width: u32, height: u32, mm_per_px: f64, fps: f64, frames: u32) -> String {
    format!(
        "[camera]\nkind = \"orthographic\"\nwidth = {width}\nheight = {height}\nmm_per_px = {mm_per_px}\nfps = {fps}\nframes = {frames}\n"
    )
}

/// Lighting that makes every surface radiate exactly its albedo (no shading).
pub const FLAT_LIGHT: &str = "[light]\nambient = 1.0\ndirectional = []\n";

/// Area (in pixels) and centroid of a coverage map, `coverage = value / full`.
pub fn moments(values: &[f32], width: usize, full: f32) -> (f64, f64, f64, [f64; 3]) {
    let (mut m0, mut mu, mut mv) = (0.0, 0.0, 0.0);
    for (i, &x) in values.iter().enumerate() {
        let c = (x / full) as f64;
        let (u, v) = ((i % width) as f64, (i / width) as f64);
        m0 += c;
        mu += c * u;
        mv += c * v;
    }
    let (cu, cv) = (mu / m0, mv / m0);
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for (i, &x) in values.iter().enumerate() {
        let c = (x / full) as f64;
        let (du, dv) = ((i % width) as f64 - cu, (i / width) as f64 - cv);
        suu += c * du * du;
        suv += c * du * dv;
        svv += c * dv * dv;
    }
    (m0, cu, cv, [suu / m0, suv / m0, svv / m0])
}

/// A seeded proptest config: `default_cases` cases in CI, or
/// `PROPTEST_CASES` to fuzz longer; the fixed `seed` makes failures
/// reproduce exactly.
pub fn proptest_config(default_cases: u32, seed: u64) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default_cases),
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..proptest::test_runner::Config::default()
    }
}

/// Median |ω| relative error, median axis error (degrees) and the number of
/// windows that gave ω; infinite medians when none did.
pub fn medians(c: &[Compared]) -> (f64, f64, usize) {
    let s: Vec<f64> = c
        .iter()
        .filter_map(|x| x.speed_error.map(f64::abs))
        .collect();
    let a: Vec<f64> = c.iter().filter_map(|x| x.axis_error).collect();
    (
        median(&s).unwrap_or(f64::INFINITY),
        median(&a).unwrap_or(f64::INFINITY).to_degrees(),
        s.len(),
    )
}

/// The `w` × `h` pixels of an 8-bit RGB `frame` from `(x0, y0)` on, as a
/// frame of their own (a camera's or a ball detector's crop).
pub fn crop(frame: &Frame, x0: u32, y0: u32, w: u32, h: u32) -> Frame {
    let Samples::Eight(src) = &frame.data else {
        panic!("an 8-bit frame")
    };
    let mut data = Vec::with_capacity((w * h * 3) as usize);
    for v in y0..y0 + h {
        let row = ((v * frame.width + x0) * 3) as usize;
        data.extend_from_slice(&src[row..row + (w * 3) as usize]);
    }
    Frame {
        index: frame.index,
        time_s: frame.time_s,
        width: w,
        height: h,
        data: Samples::Eight(data),
    }
}

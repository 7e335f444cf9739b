//! Every scene shipped under `scenes/` loads, renders and has consistent truth.

use std::path::Path;

use spinbench::truth::frame_truth;
use spinbench::{Renderer, Scene};

#[test]
fn every_shipped_scene_loads_and_renders() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        if scene.camera.frames < 2 || scene.spheres.is_empty() {
            continue; // sweep configs and other non-sequence files
        }
        let r = Renderer::new(&scene);
        let f = r.frame(1);
        assert_eq!(
            (f.width, f.height),
            (scene.camera.width, scene.camera.height)
        );
        let max = f.data.to_u16().into_iter().max().unwrap_or(0);
        assert!(max > 0, "{}: frame is black", path.display());
        let (spheres, stickers) = frame_truth(&scene, &r.camera, 1);
        assert_eq!(spheres.len(), scene.spheres.len());
        for s in &spheres {
            assert!((s.camera_from_body.length() - 1.0).abs() < 1e-12);
            assert!(s.omega.is_finite());
        }
        for st in &stickers {
            assert!((0.0..=1.0).contains(&st.visible_fraction));
            assert!((st.direction.length() - 1.0).abs() < 1e-9);
            assert_eq!(st.centroid_px.is_some(), st.visible_fraction > 0.0);
        }
        // The scene copy written beside frames parses back to the same scene.
        let again = Scene::from_toml(&scene.to_toml(), Some(&scene.name)).unwrap();
        assert_eq!(again.spheres, scene.spheres, "{}", path.display());
        names.push(scene.name);
    }
    for must in [
        "calibration_motor",
        "avalanche_wall",
        "edge_axis_in_image_plane",
        "edge_single_sticker",
        "edge_fast_alias",
        "edge_limb_sticker",
        "edge_perspective_closeup",
    ] {
        assert!(names.iter().any(|n| n == must), "missing scene {must}");
    }
}

#[test]
fn every_shipped_scene_passes_verify() {
    // Each scene states what verify must find: ω within its tolerance
    // (medians, and worst windows where it bounds them), or, for scenes
    // built to fail, every window failing as designed.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
            .arg("verify")
            .arg(&p)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.trim_end().ends_with("PASS"),
            "{}:\n{text}{}",
            p.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        n += 1;
    }
    assert!(n >= 7, "{n} scenes");
}

#[test]
fn the_paper_fails_the_calibration_rig_s_worst_window_bound() {
    // The median is within 5 %, the worst window is not (measured 9.8 %):
    // verify says so instead of passing on the median alone.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_spinbench"))
        .args(["verify", "--method", "paper"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(6),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

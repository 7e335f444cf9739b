//! Overlays: a frame annotated with what the measurement found, so a person
//! can check a run at a glance.
//!
//! Takes a frame and the measurer's view of it, gives an RGBA image drawn
//! with tiny-skia: the detected circle (yellow), each sticker's centre (cyan
//! cross when used in fits, red when left out: cut by the limb, too oblique
//! or merged), a short tick whose length encodes the track id modulo 8 (so a
//! sticker keeps its tick across frames), and the projected rotation axis
//! (magenta, from the centre to the axis's point on the front hemisphere).

use std::path::Path;

use tiny_skia::{Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::frame::{Frame, FrameError, FrameErrorKind, Samples};
use crate::measure::SphereView;

fn line(pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], width: f32) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    if let Some(path) = pb.finish() {
        let mut paint = Paint::default();
        paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
        paint.anti_alias = true;
        let stroke = Stroke {
            width,
            ..Stroke::default()
        };
        pm.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
}

/// Draws the overlay of `views` on `frame`; pixel centres at integers, so
/// drawing coordinates are shifted by half a pixel.
pub fn draw(frame: &Frame, views: &[SphereView]) -> Option<Pixmap> {
    let mut pm = Pixmap::new(frame.width, frame.height)?;
    fn copy<T: Copy>(dst: &mut [u8], src: &[T], byte: impl Fn(T) -> u8) {
        for (px, rgb) in dst.chunks_exact_mut(4).zip(src.chunks_exact(3)) {
            px.copy_from_slice(&[byte(rgb[0]), byte(rgb[1]), byte(rgb[2]), 255]);
        }
    }
    match &frame.data {
        Samples::Eight(d) => copy(pm.data_mut(), d, |x| x),
        Samples::Sixteen(d) => copy(pm.data_mut(), d, |x| (x >> 8) as u8),
    }
    let p = |u: f64, v: f64| ((u + 0.5) as f32, (v + 0.5) as f32);
    for s in views {
        let c = s.circle;
        if let Some(path) = PathBuilder::from_circle(
            (c.center.x + 0.5) as f32,
            (c.center.y + 0.5) as f32,
            c.radius as f32,
        ) {
            let mut paint = Paint::default();
            paint.set_color_rgba8(255, 220, 0, 255);
            paint.anti_alias = true;
            pm.stroke_path(
                &path,
                &paint,
                &Stroke {
                    width: 1.5,
                    ..Stroke::default()
                },
                Transform::identity(),
                None,
            );
        }
        for (id, b) in &s.stickers {
            let col = if b.usable() {
                [0, 230, 255]
            } else {
                [255, 40, 40]
            };
            let (u, v) = (b.mean_px.x, b.mean_px.y);
            line(&mut pm, p(u - 3.0, v), p(u + 3.0, v), col, 1.2);
            line(&mut pm, p(u, v - 3.0), p(u, v + 3.0), col, 1.2);
            let tick = 3.0 + (*id % 8) as f64;
            line(
                &mut pm,
                p(u + 3.0, v - 3.0),
                p(u + 3.0 + tick, v - 3.0 - tick),
                col,
                1.0,
            );
        }
        if let Some(w) = s.omega {
            let a = w.normalize_or_zero();
            let a = if a.z < 0.0 { -a } else { a };
            let tip = (c.center.x + a.x * c.radius, c.center.y - a.y * c.radius);
            line(
                &mut pm,
                p(c.center.x, c.center.y),
                p(tip.0, tip.1),
                [255, 0, 255],
                2.0,
            );
        }
    }
    Some(pm)
}

/// Draws and saves the overlay as PNG.
///
/// # Errors
/// [`FrameError`] when the file cannot be written or the frame is empty.
pub fn save(frame: &Frame, views: &[SphereView], path: &Path) -> Result<(), FrameError> {
    let err = |kind| FrameError {
        path: path.to_path_buf(),
        kind,
    };
    let pm = draw(frame, views).ok_or_else(|| err(FrameErrorKind::Empty))?;
    pm.save_png(path)
        .map_err(|e| err(FrameErrorKind::Decode(e.to_string())))
}

//! The renderer: a validated scene in, frames out.
//!
//! [`Renderer::frame`] traces one frame ([`trace`]) and passes it through the
//! sensor ([`film`]). [`camera`] holds the projection models, [`shading`]
//! the materials, [`bumps`] the normal field of a bumpy surface. Knows nothing about measurement.

pub mod bumps;
pub mod camera;
pub mod film;
pub mod shading;
pub mod trace;

use crate::frame::{Frame, Samples};
use crate::scene::Scene;
use camera::Camera;

/// Renders frames of one scene.
#[derive(Debug, Clone)]
pub struct Renderer<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its camera.
    pub camera: Camera,
}

impl<'a> Renderer<'a> {
    /// A renderer for `scene`.
    pub fn new(scene: &'a Scene) -> Renderer<'a> {
        Renderer {
            scene,
            camera: Camera::new(&scene.camera),
        }
    }

    /// Linear radiance of frame `index` before the sensor (row-major RGB).
    pub fn radiance(&self, index: u32) -> Vec<[f32; 3]> {
        trace::radiance(self.scene, &self.camera, index)
    }

    /// Frame `index`: traced, exposed, quantised. The same scene and seed give
    /// the same bytes on any thread count.
    pub fn frame(&self, index: u32) -> Frame {
        self.expose(&self.scene.sensor, index, self.radiance(index))
    }

    /// Frame `index` from its traced `radiance` through `sensor` (the
    /// scene's, or another: the sweep exposes one trace at several noise
    /// levels).
    pub(crate) fn expose(
        &self,
        sensor: &crate::scene::Sensor,
        index: u32,
        radiance: Vec<[f32; 3]>,
    ) -> Frame {
        let c = &self.scene.camera;
        let data = film::expose(sensor, index, c.width as usize, c.height as usize, radiance);
        Frame {
            index,
            time_s: c.frame_time_s(index),
            width: c.width,
            height: c.height,
            data: Samples::from_u16(sensor.bit_depth, data),
        }
    }
}

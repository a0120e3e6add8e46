//! The f32 image and its files, from the renderer's format layer ([`renderer::format::image`]):
//! re-exported so the analysis reads images through the same code the renderer writes them with.

use std::sync::atomic::AtomicBool;

pub use renderer::format::image::{Centroid, Image, centre_of_brightness, read_exr, read_image};
use renderer::render::{RenderOptions, render_in_memory};
use renderer::sensor::SensorImage;
use renderer::sidecar::Sidecar;
use renderer::world::World;

/// The analysis image of a sensor frame rendered in memory: its digital numbers as `f32`, the
/// same values the frame's PNG holds and [`read_image`] reads back, without the round trip
/// through a file. Fails only when the frame's `dn` is not `width × height` pixels.
pub fn from_sensor(sensor: &SensorImage) -> renderer::Result<Image> {
    Image::new(
        sensor.width,
        sensor.height,
        sensor.dn.iter().map(|&d| d as f32).collect(),
    )
}

/// Renders `world` in memory with the renderer's default options, not cancellable, and returns
/// its sensor frame as an analysis image ([`from_sensor`]) with the render's sidecar: what a
/// method estimates from, as `render-scene` would write it, without the files.
pub fn render_image(world: &World) -> renderer::Result<(Image, Sidecar)> {
    let rendered = render_in_memory(
        world,
        &RenderOptions::default(),
        &|_| {},
        &AtomicBool::new(false),
    )?;
    Ok((from_sensor(&rendered.sensor)?, rendered.sidecar))
}

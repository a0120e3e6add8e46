//! Image files: the radiance EXR, the sensor PNG or JPEG. All written atomically.

use std::io::{Seek, Write};
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image, Layer,
    LayerAttributes, LineOrder, WritableImage,
};
use image::ImageEncoder;
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use crate::error::{RenderError, Result};
use crate::integrator::RadianceImage;
use crate::output::write_atomically;
use crate::sensor::SensorImage;

/// Writes the radiance image (channel `Y`) and the layers it carries (`depth`, `N.X`, `N.Y`,
/// `N.Z`, `mask`) as a single-part 32-bit float EXR, run-length encoded, byte-for-byte
/// reproducible.
pub fn write_exr(path: &Path, img: &RadianceImage) -> Result<()> {
    let mut channels = vec![AnyChannel::new("Y", FlatSamples::F32(img.radiance.clone()))];
    if let Some(d) = &img.depth {
        channels.push(AnyChannel::new("depth", FlatSamples::F32(d.clone())));
    }
    if let Some(n) = &img.normals {
        for (k, name) in ["N.X", "N.Y", "N.Z"].into_iter().enumerate() {
            channels.push(AnyChannel::new(
                name,
                FlatSamples::F32(n.iter().map(|v| v[k]).collect()),
            ));
        }
    }
    if let Some(m) = &img.mask {
        channels.push(AnyChannel::new("mask", FlatSamples::F32(m.clone())));
    }
    let layer = Layer::new(
        (img.width as usize, img.height as usize),
        LayerAttributes::default(),
        // Run-length encoded scan lines in increasing order: `LineOrder::Unspecified` (as in
        // exr's `FAST_LOSSLESS`) lets parallel compression write blocks in the order they
        // finish, so the same image would not always give the same bytes.
        Encoding {
            compression: Compression::RLE,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        AnyChannels::sort(channels.into()),
    );
    let image = Image::from_layer(layer);
    let mut encode_error = None;
    write_atomically(path, |w| {
        image.write().to_buffered(&mut *w).map_err(|e| {
            let msg = e.to_string();
            encode_error = Some(msg.clone());
            std::io::Error::other(msg)
        })?;
        w.flush()?;
        w.stream_position().map(|_| ())
    })
    .map_err(|e| match encode_error {
        Some(message) => RenderError::Output {
            path: path.to_path_buf(),
            message,
        },
        None => e,
    })
}

/// Writes the sensor image as a grey PNG: 8-bit for up to 8 ADC bits, 16-bit above. DNs are
/// stored as they are (not rescaled to the container's range); the image crate takes 16-bit
/// samples in native byte order and writes them big-endian as PNG requires.
pub fn write_png(path: &Path, img: &SensorImage) -> Result<()> {
    let (w, h) = (img.width as u32, img.height as u32);
    write_atomically(path, |out| {
        let enc = PngEncoder::new_with_quality(out, CompressionType::Fast, FilterType::Sub);
        let r = if img.bits <= 8 {
            let bytes: Vec<u8> = img.dn.iter().map(|&d| d as u8).collect();
            enc.write_image(&bytes, w, h, image::ExtendedColorType::L8)
        } else {
            let bytes: Vec<u8> = img.dn.iter().flat_map(|d| d.to_ne_bytes()).collect();
            enc.write_image(&bytes, w, h, image::ExtendedColorType::L16)
        };
        r.map_err(std::io::Error::other)
    })
}

/// Writes the (8-bit) sensor image as a grey JPEG at `quality` (1–100).
pub fn write_jpeg(path: &Path, img: &SensorImage, quality: u8) -> Result<()> {
    let bytes: Vec<u8> = img.dn.iter().map(|&d| d.min(255) as u8).collect();
    write_atomically(path, |out| {
        JpegEncoder::new_with_quality(out, quality)
            .write_image(
                &bytes,
                img.width as u32,
                img.height as u32,
                image::ExtendedColorType::L8,
            )
            .map_err(std::io::Error::other)
    })
}

/// Reads back the `Y` channel of an EXR written by [`write_exr`] (for tests and tools).
pub fn read_exr_y(path: &Path) -> Result<(usize, usize, Vec<f32>)> {
    let image =
        exr::prelude::read_first_flat_layer_from_file(path).map_err(|e| RenderError::Output {
            path: path.to_path_buf(),
            message: format!("cannot read EXR: {e}"),
        })?;
    let size = image.layer_data.size;
    let channel = image
        .layer_data
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "Y")
        .ok_or_else(|| RenderError::Output {
            path: path.to_path_buf(),
            message: "EXR has no `Y` channel".into(),
        })?;
    Ok((
        size.0,
        size.1,
        channel.sample_data.values_as_f32().collect(),
    ))
}

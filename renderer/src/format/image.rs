//! Single-channel images and their files: PNG (8/16-bit grey), JPEG (grey; read also reduces
//! colour to luma, as a sensor may compress), and OpenEXR (32-bit float, channel `Y`, else `R`,
//! on read; `Y` plus named layers on write).
//!
//! Pixel values are kept in the file's own units: digital numbers for PNG and JPEG (0–255 or
//! 0–65535), radiance for EXR. The centroiding methods are invariant to a scale of the
//! intensities, so no normalisation is applied.
//!
//! Every writer is atomic ([`write_atomically`]) and byte-for-byte reproducible: PNG with fast
//! compression and the `Sub` filter, EXR run-length encoded in increasing scan-line order.
//!
//! The centre of brightness ([`centre_of_brightness`]) over pixel centres `(i + 0.5, j + 0.5)`
//! (docs/conventions.md §1) with weights `w`:
//! `u = Σ w·(i + 0.5) / Σ w`, `v = Σ w·(j + 0.5) / Σ w`.

use std::io::{Seek, Write};
use std::path::Path;

use ::image::ImageEncoder;
use ::image::codecs::jpeg::JpegEncoder;
use ::image::codecs::png::{CompressionType, FilterType, PngEncoder};
use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Layer, LayerAttributes,
    LineOrder, WritableImage,
};

use crate::error::{RenderError, Result};
use crate::output::write_atomically;

/// A single-channel image, row-major: pixel `(col i, row j)` is `data[j * width + i]` and covers
/// `[i, i+1) × [j, j+1)` in image coordinates (docs/conventions.md §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The pixels, row-major.
    pub data: Vec<f32>,
}

impl Image {
    /// An image from its row-major pixels; fails with [`RenderError::InvalidImage`] when
    /// `data.len() != width * height`.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if Some(data.len()) != width.checked_mul(height) {
            return Err(RenderError::InvalidImage(format!(
                "{width}×{height} image needs {} pixels, got {}",
                width.saturating_mul(height),
                data.len()
            )));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// A black image.
    pub fn zeros(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// An image whose pixel `(i, j)` is `f(i, j)`.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                data.push(f(i, j));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// The image of the same size whose every pixel is `f` of this one's, in row-major order.
    pub fn map(&self, f: impl FnMut(f32) -> f32) -> Self {
        Self {
            width: self.width,
            height: self.height,
            data: self.data.iter().copied().map(f).collect(),
        }
    }

    /// The value of pixel `(col i, row j)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[j * self.width + i]
    }

    /// Row `j` as a slice.
    #[inline]
    pub fn row(&self, j: usize) -> &[f32] {
        &self.data[j * self.width..(j + 1) * self.width]
    }

    /// The smallest and largest pixel values (`(0, 0)` for an empty image).
    pub fn min_max(&self) -> (f32, f32) {
        if self.data.is_empty() {
            return (0.0, 0.0);
        }
        self.data
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            })
    }

    /// Fails with [`RenderError::InvalidImage`] when the image is empty or holds a non-finite
    /// value.
    pub fn check_finite(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::InvalidImage("empty image".into()));
        }
        if self.data.len() != self.width * self.height {
            return Err(RenderError::InvalidImage(
                "pixel count does not match size".into(),
            ));
        }
        if self.data.iter().any(|x| !x.is_finite()) {
            return Err(RenderError::InvalidImage(
                "image holds NaN or infinite pixels".into(),
            ));
        }
        Ok(())
    }

    /// The centre of brightness `[u, v]` of the raw pixel values ([`centre_of_brightness`]),
    /// `None` when they do not sum to a positive total.
    pub fn centre_of_brightness(&self) -> Option<[f64; 2]> {
        let c = centre_of_brightness(self.width, self.data.iter().map(|&x| f64::from(x)));
        (c.total > 0.0).then_some(c.centre)
    }

    /// Writes the image as a grey PNG of `bits` = 8 or 16 ([`write_png`]), rounding and
    /// clipping values to `[0, 2^bits − 1]` (values are taken as digital numbers, not
    /// rescaled).
    pub fn write_png(&self, path: &Path, bits: u8) -> Result<()> {
        let max = match bits {
            8 => 255.0,
            16 => 65535.0,
            _ => {
                return Err(RenderError::InvalidImage(format!(
                    "PNG depth must be 8 or 16 bits, not {bits}"
                )));
            }
        };
        let dn: Vec<u16> = self
            .data
            .iter()
            .map(|&x| x.round().clamp(0.0, max) as u16)
            .collect();
        write_png(path, self.width, self.height, &dn, bits > 8)
    }

    /// Writes the image as a single-channel (`Y`, 32-bit float) EXR ([`write_exr`]).
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        write_exr(
            path,
            self.width,
            self.height,
            vec![("Y", self.data.clone())],
        )
    }
}

/// A weighted centroid: the total weight and the centre it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centroid {
    /// `Σ w`.
    pub total: f64,
    /// `[Σ w·(i + 0.5), Σ w·(j + 0.5)] / Σ w` (not finite when the total is 0).
    pub centre: [f64; 2],
}

/// The centre of brightness of row-major `weights` in rows of `width` pixels (module doc):
/// the one sum the renderer's oracle tests, the comparison and the CoB/IWC methods share. Sums
/// run per row, then over rows, in `f64`. The caller decides what a total of zero (or NaN)
/// means.
pub fn centre_of_brightness(width: usize, weights: impl IntoIterator<Item = f64>) -> Centroid {
    let (mut sw, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
    let (mut rw, mut rx) = (0.0f64, 0.0f64);
    let (mut i, mut j) = (0usize, 0usize);
    for w in weights {
        rw += w;
        rx += w * (i as f64 + 0.5);
        i += 1;
        if i == width {
            sw += rw;
            sx += rx;
            sy += rw * (j as f64 + 0.5);
            (rw, rx, i) = (0.0, 0.0, 0);
            j += 1;
        }
    }
    if i > 0 {
        sw += rw;
        sx += rx;
        sy += rw * (j as f64 + 0.5);
    }
    Centroid {
        total: sw,
        centre: [sx / sw, sy / sw],
    }
}

/// Reads a PNG (8- or 16-bit) or JPEG (grey or colour: colour is reduced to Rec. 709 luma) or an
/// EXR ([`read_exr`]) into an [`Image`]. The format follows the extension (`.png`,
/// `.jpg`/`.jpeg`, `.exr`, case-insensitive).
pub fn read_image(path: &Path) -> Result<Image> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "png" | "jpg" | "jpeg" => read_raster(path),
        "exr" => read_exr(path),
        _ => Err(RenderError::Unsupported {
            path: path.to_owned(),
            message: "expected a .png, .jpg or .exr file".into(),
        }),
    }
}

/// The grey value of each pixel of interleaved samples with `channels` per pixel: the first
/// channel of grey (and grey + alpha) images, Rec. 709 luma `0.2126 R + 0.7152 G + 0.0722 B`
/// of colour ones (alpha ignored).
fn luma_of<T: Copy + Into<f32>>(raw: &[T], channels: usize) -> Vec<f32> {
    raw.chunks_exact(channels)
        .map(|p| {
            if channels < 3 {
                p[0].into()
            } else {
                0.2126 * p[0].into() + 0.7152 * p[1].into() + 0.0722 * p[2].into()
            }
        })
        .collect()
}

/// The one PNG and JPEG reader (the image crate decodes both).
fn read_raster(path: &Path) -> Result<Image> {
    use ::image::DynamicImage as D;
    let reader = ::image::ImageReader::open(path).map_err(|e| RenderError::io(path, e))?;
    let decoded = reader.decode().map_err(|e| RenderError::Decode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let data: Vec<f32> = match &decoded {
        D::ImageLuma8(b) => luma_of(b.as_raw(), 1),
        D::ImageLuma16(b) => luma_of(b.as_raw(), 1),
        D::ImageLumaA8(b) => luma_of(b.as_raw(), 2),
        D::ImageLumaA16(b) => luma_of(b.as_raw(), 2),
        D::ImageRgb8(b) => luma_of(b.as_raw(), 3),
        D::ImageRgba8(b) => luma_of(b.as_raw(), 4),
        D::ImageRgb16(b) => luma_of(b.as_raw(), 3),
        D::ImageRgba16(b) => luma_of(b.as_raw(), 4),
        other => {
            return Err(RenderError::Unsupported {
                path: path.to_owned(),
                message: format!("colour type {:?}", other.color()),
            });
        }
    };
    Image::new(w, h, data)
}

/// The most bytes an EXR layer may take decoded (the `image` crate's default allocation limit
/// for PNG and JPEG is the same).
pub const MAX_DECODED_BYTES: usize = 512 << 20;

/// Reads channel `Y` (else `R`) of the first layer of an EXR: the radiance of a rendered image.
///
/// The header is checked first: a layer whose decoded samples would take more than
/// [`MAX_DECODED_BYTES`] is an error, not an allocation (the `exr` crate allocates the whole
/// layer from the header's data window before reading a pixel).
pub fn read_exr(path: &Path) -> Result<Image> {
    let exr_error = |e: exr::error::Error| match e {
        exr::error::Error::Io(io) => RenderError::io(path, io),
        other => RenderError::Decode {
            path: path.to_owned(),
            message: other.to_string(),
        },
    };
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(exr_error)?;
    for header in meta.headers.iter() {
        let size = header.layer_size;
        let per_pixel: u128 = header
            .channels
            .list
            .iter()
            .map(|c| c.sample_type.bytes_per_sample() as u128)
            .sum();
        let bytes = size.width() as u128 * size.height() as u128 * per_pixel;
        if bytes > MAX_DECODED_BYTES as u128 {
            return Err(RenderError::Decode {
                path: path.to_owned(),
                message: format!(
                    "a {}×{} layer of {} channel(s) would take {} MiB to decode (limit {} MiB)",
                    size.width(),
                    size.height(),
                    header.channels.list.len(),
                    bytes >> 20,
                    MAX_DECODED_BYTES >> 20
                ),
            });
        }
    }
    let image = exr::prelude::read_first_flat_layer_from_file(path).map_err(exr_error)?;
    let layer = &image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let channels = &layer.channel_data.list;
    let channel = channels
        .iter()
        .find(|c| c.name.eq("Y"))
        .or_else(|| channels.iter().find(|c| c.name.eq("R")))
        .ok_or_else(|| RenderError::Unsupported {
            path: path.to_owned(),
            message: "EXR has neither a Y nor an R channel".into(),
        })?;
    if channel.sampling.x() != 1 || channel.sampling.y() != 1 {
        return Err(RenderError::Unsupported {
            path: path.to_owned(),
            message: "subsampled EXR channel".into(),
        });
    }
    let data: Vec<f32> = channel.sample_data.values_as_f32().collect();
    Image::new(w, h, data)
}

/// The one EXR writer: a single-part 32-bit float EXR of `width × height` with the named
/// channels (each row-major), run-length encoded scan lines in increasing order, so the same
/// pixels always give the same bytes.
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    channels: Vec<(&str, Vec<f32>)>,
) -> Result<()> {
    if let Some((name, _)) = channels.iter().find(|(_, d)| d.len() != width * height) {
        return Err(RenderError::InvalidImage(format!(
            "EXR channel {name} does not hold {width}×{height} pixels"
        )));
    }
    let channels: Vec<AnyChannel<FlatSamples>> = channels
        .into_iter()
        .map(|(name, data)| AnyChannel::new(name, FlatSamples::F32(data)))
        .collect();
    let layer = Layer::new(
        (width, height),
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
    let image = exr::prelude::Image::from_layer(layer);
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

/// The one PNG writer: grey digital numbers, 16-bit when `sixteen_bit`, else 8-bit (values are
/// then taken modulo 256, so give values up to 255). DNs are stored as they are, not rescaled to
/// the container's range; the image crate takes 16-bit samples in native byte order and writes
/// them big-endian as PNG requires.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    dn: &[u16],
    sixteen_bit: bool,
) -> Result<()> {
    check_size(dn.len(), width, height)?;
    let (w, h) = (width as u32, height as u32);
    write_atomically(path, |out| {
        let enc = PngEncoder::new_with_quality(out, CompressionType::Fast, FilterType::Sub);
        let r = if sixteen_bit {
            let bytes: Vec<u8> = dn.iter().flat_map(|d| d.to_ne_bytes()).collect();
            enc.write_image(&bytes, w, h, ::image::ExtendedColorType::L16)
        } else {
            let bytes: Vec<u8> = dn.iter().map(|&d| d as u8).collect();
            enc.write_image(&bytes, w, h, ::image::ExtendedColorType::L8)
        };
        r.map_err(std::io::Error::other)
    })
}

/// The one JPEG writer: grey 8-bit digital numbers (larger values clip at 255) at `quality`
/// (1–100).
pub fn write_jpeg(path: &Path, width: usize, height: usize, dn: &[u16], quality: u8) -> Result<()> {
    check_size(dn.len(), width, height)?;
    let bytes: Vec<u8> = dn.iter().map(|&d| d.min(255) as u8).collect();
    write_atomically(path, |out| {
        JpegEncoder::new_with_quality(out, quality)
            .write_image(
                &bytes,
                width as u32,
                height as u32,
                ::image::ExtendedColorType::L8,
            )
            .map_err(std::io::Error::other)
    })
}

fn check_size(len: usize, width: usize, height: usize) -> Result<()> {
    if Some(len) != width.checked_mul(height) || u32::try_from(width.max(height)).is_err() {
        return Err(RenderError::InvalidImage(format!(
            "a {width}×{height} image cannot hold {len} pixels"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Image {
        Image::from_fn(7, 5, |i, j| (i * 10 + j) as f32)
    }

    #[test]
    fn png8_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        sample().write_png(&p, 8).unwrap();
        assert_eq!(read_image(&p).unwrap(), sample());
    }

    #[test]
    fn png16_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.PNG");
        let img = Image::from_fn(7, 5, |i, j| (i * 9000 + j) as f32);
        img.write_png(&p, 16).unwrap();
        assert_eq!(read_image(&p).unwrap(), img);
        assert!(img.write_png(&p, 12).is_err());
    }

    #[test]
    fn reads_jpeg() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jpg");
        write_jpeg(&p, 16, 8, &[200; 128], 95).unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height), (16, 8));
        assert!(img.data.iter().all(|&x| (x - 200.0).abs() <= 2.0));
    }

    #[test]
    fn exr_round_trip_and_layers() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let img = Image::from_fn(7, 5, |i, j| i as f32 * 0.125 + j as f32 * 1e-3);
        img.write_exr(&p).unwrap();
        assert_eq!(read_image(&p).unwrap(), img);
        // Y is preferred over other channels, R is the fallback.
        let q = dir.path().join("b.exr");
        write_exr(
            &q,
            7,
            5,
            vec![("R", vec![2.0; 35]), ("depth", vec![1.0; 35])],
        )
        .unwrap();
        assert_eq!(read_exr(&q).unwrap().data, vec![2.0; 35]);
        let r = dir.path().join("c.exr");
        write_exr(&r, 7, 5, vec![("depth", vec![1.0; 35])]).unwrap();
        assert!(matches!(read_exr(&r), Err(RenderError::Unsupported { .. })));
        assert!(write_exr(&r, 7, 5, vec![("Y", vec![1.0; 3])]).is_err());
        // Reproducible bytes.
        let s = dir.path().join("d.exr");
        img.write_exr(&s).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&s).unwrap());
    }

    #[test]
    fn errors_name_the_file() {
        let e = read_image(Path::new("/nonexistent/x.png")).unwrap_err();
        assert!(matches!(e, RenderError::Io { .. }), "{e}");
        assert!(e.to_string().contains("/nonexistent/x.png"));
        let e = read_image(Path::new("x.tif")).unwrap_err();
        assert!(matches!(e, RenderError::Unsupported { .. }));
        assert!(Image::new(2, 2, vec![0.0; 3]).is_err());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("junk.png");
        std::fs::write(&p, b"not a png").unwrap();
        assert!(matches!(read_image(&p), Err(RenderError::Decode { .. })));
    }

    #[test]
    fn centre_of_brightness_weights_pixel_centres() {
        // One lit pixel at (2, 1): its centre (2.5, 1.5).
        let mut img = Image::zeros(4, 3);
        img.data[4 + 2] = 3.0;
        assert_eq!(img.centre_of_brightness(), Some([2.5, 1.5]));
        // Two equal pixels at (0, 0) and (3, 2): the midpoint of their centres.
        let mut img = Image::zeros(4, 3);
        img.data[0] = 1.0;
        img.data[11] = 1.0;
        assert_eq!(img.centre_of_brightness(), Some([2.0, 1.5]));
        assert_eq!(Image::zeros(4, 3).centre_of_brightness(), None);
        let c = centre_of_brightness(4, [0.0, 2.0, 0.0, 0.0, 2.0]);
        assert_eq!((c.total, c.centre), (4.0, [1.0, 1.0]));
    }
}

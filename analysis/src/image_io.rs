//! Reading and writing single-channel images: PNG (8/16-bit), JPEG (read only, as a sensor may
//! compress), and OpenEXR (channel `Y`, else `R`).
//!
//! Pixel values are kept in the file's own units: digital numbers for PNG (0–255 or 0–65535),
//! radiance for EXR. Every method is invariant to a scale of the intensities, so no
//! normalisation is applied.

use std::path::Path;

use crate::error::{AnalysisError, Result};

/// A single-channel image, row-major: pixel `(col i, row j)` is `data[j * width + i]` and covers
/// `[i, i+1) × [j, j+1)` in image coordinates (CONVENTIONS §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Image {
    /// An image from its row-major pixels; fails when `data.len() != width * height`.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if data.len() != width * height {
            return Err(AnalysisError::Invalid(format!(
                "{width}×{height} image needs {} pixels, got {}",
                width * height,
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

    /// Fails with [`AnalysisError::Invalid`] when the image is empty or holds a non-finite value.
    pub fn check_finite(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(AnalysisError::Invalid("empty image".into()));
        }
        if self.data.len() != self.width * self.height {
            return Err(AnalysisError::Invalid(
                "pixel count does not match size".into(),
            ));
        }
        if self.data.iter().any(|x| !x.is_finite()) {
            return Err(AnalysisError::Invalid(
                "image holds NaN or infinite pixels".into(),
            ));
        }
        Ok(())
    }
}

/// Reads a PNG (8- or 16-bit) or JPEG (grey or colour: colour is reduced to Rec. 709 luma) or an
/// EXR (channel `Y`, else `R`, of the first layer) into an [`Image`]. The format follows the
/// extension (`.png`, `.jpg`/`.jpeg`, `.exr`, case-insensitive).
pub fn read_image(path: &Path) -> Result<Image> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "png" | "jpg" | "jpeg" => read_raster(path),
        "exr" => read_exr(path),
        _ => Err(AnalysisError::Unsupported {
            path: path.to_owned(),
            message: "expected a .png, .jpg or .exr file".into(),
        }),
    }
}

fn read_raster(path: &Path) -> Result<Image> {
    use image::DynamicImage as D;
    let reader = image::ImageReader::open(path).map_err(|e| AnalysisError::io(path, e))?;
    let decoded = reader.decode().map_err(|e| AnalysisError::Decode {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let luma = |r: f32, g: f32, b: f32| 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let data: Vec<f32> = match &decoded {
        D::ImageLuma8(b) => b.as_raw().iter().map(|&x| x as f32).collect(),
        D::ImageLuma16(b) => b.as_raw().iter().map(|&x| x as f32).collect(),
        D::ImageLumaA8(b) => b.as_raw().chunks_exact(2).map(|p| p[0] as f32).collect(),
        D::ImageLumaA16(b) => b.as_raw().chunks_exact(2).map(|p| p[0] as f32).collect(),
        D::ImageRgb8(b) => b
            .as_raw()
            .chunks_exact(3)
            .map(|p| luma(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        D::ImageRgba8(b) => b
            .as_raw()
            .chunks_exact(4)
            .map(|p| luma(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        D::ImageRgb16(b) => b
            .as_raw()
            .chunks_exact(3)
            .map(|p| luma(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        D::ImageRgba16(b) => b
            .as_raw()
            .chunks_exact(4)
            .map(|p| luma(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        other => {
            return Err(AnalysisError::Unsupported {
                path: path.to_owned(),
                message: format!("colour type {:?}", other.color()),
            });
        }
    };
    Image::new(w, h, data)
}

fn read_exr(path: &Path) -> Result<Image> {
    let image = exr::prelude::read_first_flat_layer_from_file(path).map_err(|e| match e {
        exr::error::Error::Io(io) => AnalysisError::io(path, io),
        other => AnalysisError::Decode {
            path: path.to_owned(),
            message: other.to_string(),
        },
    })?;
    let layer = &image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let channels = &layer.channel_data.list;
    let channel = channels
        .iter()
        .find(|c| c.name.eq("Y"))
        .or_else(|| channels.iter().find(|c| c.name.eq("R")))
        .ok_or_else(|| AnalysisError::Unsupported {
            path: path.to_owned(),
            message: "EXR has neither a Y nor an R channel".into(),
        })?;
    if channel.sampling.x() != 1 || channel.sampling.y() != 1 {
        return Err(AnalysisError::Unsupported {
            path: path.to_owned(),
            message: "subsampled EXR channel".into(),
        });
    }
    let data: Vec<f32> = channel.sample_data.values_as_f32().collect();
    Image::new(w, h, data)
}

/// Writes the image as a grey PNG of `bits` = 8 or 16, rounding and clipping values to
/// `[0, 2^bits − 1]` (values are taken as digital numbers, not rescaled).
pub fn write_png(image: &Image, path: &Path, bits: u8) -> Result<()> {
    let (w, h) = (image.width as u32, image.height as u32);
    let result = match bits {
        8 => {
            let raw: Vec<u8> = image
                .data
                .iter()
                .map(|&x| x.round().clamp(0.0, 255.0) as u8)
                .collect();
            image::GrayImage::from_raw(w, h, raw)
                .expect("size checked")
                .save_with_format(path, image::ImageFormat::Png)
        }
        16 => {
            let raw: Vec<u16> = image
                .data
                .iter()
                .map(|&x| x.round().clamp(0.0, 65535.0) as u16)
                .collect();
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, raw)
                .expect("size checked")
                .save_with_format(path, image::ImageFormat::Png)
        }
        _ => {
            return Err(AnalysisError::Invalid(format!(
                "PNG depth must be 8 or 16 bits, not {bits}"
            )));
        }
    };
    result.map_err(|e| match e {
        image::ImageError::IoError(io) => AnalysisError::io(path, io),
        other => AnalysisError::Decode {
            path: path.to_owned(),
            message: other.to_string(),
        },
    })
}

/// Writes the image as a single-channel (`Y`, 32-bit float) EXR.
pub fn write_exr(image: &Image, path: &Path) -> Result<()> {
    use exr::prelude::*;
    let channel = AnyChannel::new("Y", FlatSamples::F32(image.data.clone()));
    let layer = Layer::new(
        (image.width, image.height),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_elem(channel, 1)),
    );
    exr::prelude::Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| match e {
            exr::error::Error::Io(io) => AnalysisError::io(path, io),
            other => AnalysisError::Decode {
                path: path.to_owned(),
                message: other.to_string(),
            },
        })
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
        write_png(&sample(), &p, 8).unwrap();
        assert_eq!(read_image(&p).unwrap(), sample());
    }

    #[test]
    fn png16_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.PNG");
        let img = Image::from_fn(7, 5, |i, j| (i * 9000 + j) as f32);
        write_png(&img, &p, 16).unwrap();
        assert_eq!(read_image(&p).unwrap(), img);
    }

    #[test]
    fn reads_jpeg() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jpg");
        image::GrayImage::from_fn(16, 8, |_, _| image::Luma([200u8]))
            .save_with_format(&p, image::ImageFormat::Jpeg)
            .unwrap();
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height), (16, 8));
        assert!(img.data.iter().all(|&x| (x - 200.0).abs() <= 2.0));
    }

    #[test]
    fn exr_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let img = Image::from_fn(7, 5, |i, j| i as f32 * 0.125 + j as f32 * 1e-3);
        write_exr(&img, &p).unwrap();
        assert_eq!(read_image(&p).unwrap(), img);
    }

    #[test]
    fn errors_name_the_file() {
        let e = read_image(Path::new("/nonexistent/x.png")).unwrap_err();
        assert!(matches!(e, AnalysisError::Io { .. }), "{e}");
        assert!(e.to_string().contains("/nonexistent/x.png"));
        let e = read_image(Path::new("x.tif")).unwrap_err();
        assert!(matches!(e, AnalysisError::Unsupported { .. }));
        assert!(Image::new(2, 2, vec![0.0; 3]).is_err());
    }
}

//! Overlay images: the analysed image with each method's estimate (red dot, and its circle where
//! the method measures a radius) and the true centre (green cross), as in the study's figures.

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::error::Result;
use crate::image_io::Image;
use crate::result::MethodResult;

const RED: Rgb<u8> = Rgb([255, 40, 40]);
const GREEN: Rgb<u8> = Rgb([40, 255, 40]);

/// Draws `results` (and `truth`, the true centre) over `image`, scaled so that its brightest
/// pixel is white, and writes it as an RGB PNG (atomically).
pub fn write_overlay(
    image: &Image,
    results: &[MethodResult],
    truth: Option<[f64; 2]>,
    path: &Path,
) -> Result<()> {
    crate::atomic_write::png(path, &render_overlay(image, results, truth))
}

/// The overlay as an RGB image (see [`write_overlay`]).
pub fn render_overlay(
    image: &Image,
    results: &[MethodResult],
    truth: Option<[f64; 2]>,
) -> RgbImage {
    let (lo, hi) = image.min_max();
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    let mut out = RgbImage::from_fn(image.width as u32, image.height as u32, |i, j| {
        let g = ((image.get(i as usize, j as usize) - lo) * scale)
            .round()
            .clamp(0.0, 255.0) as u8;
        Rgb([g, g, g])
    });
    // Marker size grows with the image so that it stays visible on large frames.
    let size = (image.width.max(image.height) as f64 / 256.0).max(1.0);
    for r in results {
        let (Some(u), Some(v)) = (r.u, r.v) else {
            continue;
        };
        if let Some(radius) = r.radius_px {
            circle(&mut out, u, v, radius, RED);
        }
        dot(&mut out, u, v, 1.5 * size + 1.0, RED);
    }
    if let Some([u, v]) = truth {
        cross(&mut out, u, v, 4.0 * size + 2.0, GREEN);
    }
    out
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A filled disc of radius `r` px about image coordinates `(u, v)`.
pub(crate) fn dot(img: &mut RgbImage, u: f64, v: f64, r: f64, c: Rgb<u8>) {
    let (x0, x1) = ((u - r).floor() as i64, (u + r).ceil() as i64);
    let (y0, y1) = ((v - r).floor() as i64, (v + r).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as f64 + 0.5 - u, y as f64 + 0.5 - v);
            if dx * dx + dy * dy <= r * r {
                put(img, x, y, c);
            }
        }
    }
}

/// An upright cross of half-size `h` px, 1 px wide, centred on `(u, v)`.
pub(crate) fn cross(img: &mut RgbImage, u: f64, v: f64, h: f64, c: Rgb<u8>) {
    let (cx, cy, h) = (u.floor() as i64, v.floor() as i64, h.round() as i64);
    for d in -h..=h {
        put(img, cx + d, cy, c);
        put(img, cx, cy + d, c);
    }
}

/// A 1-px circle of radius `r` about `(u, v)`.
pub(crate) fn circle(img: &mut RgbImage, u: f64, v: f64, r: f64, c: Rgb<u8>) {
    if !(r > 0.0 && r < 1e5) {
        return;
    }
    let steps = (2.0 * std::f64::consts::PI * r).ceil().max(8.0) as usize * 2;
    for k in 0..steps {
        let t = 2.0 * std::f64::consts::PI * k as f64 / steps as f64;
        put(
            img,
            (u + r * t.cos()).floor() as i64,
            (v + r * t.sin()).floor() as i64,
            c,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_estimate_and_truth() {
        let img = Image::zeros(64, 64);
        let r = MethodResult {
            image: "x".into(),
            method: "cob".into(),
            u: Some(20.5),
            v: Some(30.5),
            radius_px: Some(10.0),
            range: None,
            cee_px: None,
            error: None,
            error_code: None,
            background: None,
            seconds: 0.0,
            chosen_method: None,
            predicted_cell: None,
        };
        let out = render_overlay(&img, &[r], Some([40.5, 10.5]));
        assert_eq!(*out.get_pixel(20, 30), RED);
        assert_eq!(*out.get_pixel(30, 30), RED); // on the circle
        assert_eq!(*out.get_pixel(40, 10), GREEN);
        assert_eq!(*out.get_pixel(43, 10), GREEN);
        assert_eq!(*out.get_pixel(5, 5), Rgb([0, 0, 0]));
    }
}

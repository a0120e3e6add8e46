//! The contact sheet: every model of the cube seen along the three axes, for a person to look
//! at. Orthographic ray casting through [`Body::intersect`] with Lambert shading (light 30°
//! off the view direction), one 8-bit grey tile per view, models labelled by coordinates,
//! composed by [`crate::contact_sheet`].

use std::path::Path;

use glam::{DVec3, Vec3A};
use image::{Rgb, RgbImage};

use crate::contact_sheet::{self, SheetLayout, SheetTile};
use crate::error::{AnalysisError, Result};
use renderer::geometry::{Body, TriMesh};

/// Three views of one model, `tile × tile` pixels each, row-major grey values.
#[derive(Clone, Debug, PartialEq)]
pub struct Views {
    /// Tile size in pixels.
    pub tile: u32,
    /// Views from +x, +y and +z.
    pub pixels: [Vec<u8>; 3],
}

/// Renders the three axis views of `mesh` (centred on its centre of mass; the view spans
/// ±1.1 of its bounding radius).
pub fn render_views(mesh: &TriMesh, tile: u32) -> Views {
    let body = Body::from_mesh(mesh.clone(), false);
    let c = body.center_of_mass;
    let r = body.bounding_radius.max(1e-12);
    let half = 1.1 * r;
    // (view direction towards the camera, image right, image up)
    let frames = [
        (DVec3::X, DVec3::Y, DVec3::Z),
        (DVec3::Y, -DVec3::X, DVec3::Z),
        (DVec3::Z, DVec3::X, DVec3::Y),
    ];
    let pixels = frames.map(|(view, right, up)| {
        let light = (view * 30f64.to_radians().cos()
            + (up + right).normalize() * 30f64.to_radians().sin())
        .normalize();
        let light = Vec3A::new(light.x as f32, light.y as f32, light.z as f32);
        let mut px = vec![0u8; (tile * tile) as usize];
        for j in 0..tile {
            for i in 0..tile {
                let x = ((i as f64 + 0.5) / tile as f64 * 2.0 - 1.0) * half;
                let y = (1.0 - (j as f64 + 0.5) / tile as f64 * 2.0) * half;
                let o = c + view * (3.0 * r) + right * x + up * y;
                let origin = Vec3A::new(o.x as f32, o.y as f32, o.z as f32);
                let dir = Vec3A::new(-view.x as f32, -view.y as f32, -view.z as f32);
                if let Some(hit) = body.intersect(origin, dir, 0.0, f32::INFINITY) {
                    let mu = hit.shading_normal.dot(light).max(0.0);
                    px[(j * tile + i) as usize] = (35.0 + 220.0 * mu).round().min(255.0) as u8;
                }
            }
        }
        px
    });
    Views { tile, pixels }
}

/// Lays out the labelled views in a grid (`columns` models a row) and writes the PNG
/// atomically: one cell a model, its label above its +x view.
pub fn write_contact_sheet(path: &Path, models: &[(String, Views)], columns: u32) -> Result<()> {
    let Some(tile) = models.first().map(|m| m.1.tile) else {
        return Err(AnalysisError::Output {
            path: path.to_path_buf(),
            message: "no models to show".into(),
        });
    };
    let cells: Vec<Vec<SheetTile>> = models
        .iter()
        .map(|(label, views)| {
            views
                .pixels
                .iter()
                .enumerate()
                .map(|(k, grey)| {
                    let rgb = RgbImage::from_fn(tile, tile, |i, j| {
                        let v = grey[(j * tile + i) as usize];
                        Rgb([v, v, v])
                    });
                    let label = if k == 0 { label.clone() } else { String::new() };
                    (label, Some(rgb))
                })
                .collect()
        })
        .collect();
    contact_sheet::write(path, &SheetLayout::dark(tile, columns), &cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_fills_a_disc_in_every_view() {
        let m = TriMesh::icosphere(1.0, DVec3::new(0.3, 0.0, 0.0), 3);
        let v = render_views(&m, 48);
        for px in &v.pixels {
            let lit = px.iter().filter(|&&p| p > 0).count() as f64;
            let disc = std::f64::consts::PI * (48.0 / 2.2f64).powi(2);
            assert!((lit / disc - 1.0).abs() < 0.05, "{lit} vs {disc}");
            // Centre pixel lit, corner dark.
            assert!(px[24 * 48 + 24] > 100 && px[0] == 0);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sheet.png");
        write_contact_sheet(&p, &[("1-5-5".into(), v.clone()), ("9-9-9".into(), v)], 2).unwrap();
        let img = image::open(&p).unwrap();
        assert_eq!(img.width(), 2 * (3 * 48 + 8) + 8);
    }
}

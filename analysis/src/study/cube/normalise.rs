//! Normalisation of a shape: centre of mass at the origin, principal axes of inertia along
//! x (longest, smallest moment), y, z (shortest, largest moment), largest vertex distance 1.
//!
//! Every base model and every morphed model goes through [`normalise`], so that all shapes of
//! the cube have "the same overall size" and a common, reproducible orientation.

use std::path::Path;

use glam::{DMat3, DVec3};

use renderer::RenderError;

use crate::error::Result;
use renderer::geometry::{TriMesh, symmetric_eigen};

/// What [`normalise`] did to a mesh, so that results can be related back to the input frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalisation {
    /// Volume centroid of the input mesh (input units).
    pub centroid: DVec3,
    /// Rotation from the input frame to the principal frame: `p' = s · R · (p − centroid)`.
    pub rotation: DMat3,
    /// The scale factor `s` (1 / largest vertex distance from the centroid, times the radius).
    pub scale: f64,
    /// Signed volume of the input mesh (input units³).
    pub input_volume: f64,
    /// Principal moments of the normalised mesh (unit density), ascending: x ≤ y ≤ z.
    pub moments: DVec3,
}

/// Normalises `mesh`: translate its volume centroid to the origin, rotate its principal axes
/// onto x (smallest moment), y, z (largest moment), and scale it so that the largest distance
/// of a vertex from the centroid is `radius`.
///
/// Axis signs are fixed deterministically: x and y each point towards the side where the
/// area-weighted third moment of the surface, `Σ area·(c·e)³` over faces with centroid `c`, is
/// positive (the side that reaches further out, on average); z = x × y keeps the frame
/// right-handed (the shape is rotated, never mirrored). For a symmetric body the third moment
/// vanishes and the sign falls back to making the axis's largest component positive.
///
/// Errors (naming `origin`) when the mesh encloses no positive volume: an inside-out or open
/// surface has no centre of mass to normalise about.
pub fn normalise(
    mesh: &TriMesh,
    radius: f64,
    align_axes: bool,
    origin: &Path,
) -> Result<(TriMesh, Normalisation)> {
    let props = mesh.mass_properties();
    if !props.volume.is_finite() || props.volume <= 0.0 {
        return Err(RenderError::mesh(
            origin,
            format!(
                "enclosed volume is {:.6e} (must be positive: the surface is open or inside out)",
                props.volume
            ),
        )
        .into());
    }
    let c = props.centroid;
    let rotation = if align_axes {
        let (_, vecs) = symmetric_eigen(props.inertia);
        let mut x = vecs.x_axis;
        let mut y = vecs.y_axis;
        if third_moment(mesh, c, x) < 0.0 {
            x = -x;
        }
        if third_moment(mesh, c, y) < 0.0 {
            y = -y;
        }
        // Re-orthogonalise against rounding before completing the right-handed frame.
        let x = x.normalize();
        let y = (y - x * x.dot(y)).normalize();
        let z = x.cross(y);
        DMat3::from_cols(x, y, z).transpose()
    } else {
        DMat3::IDENTITY
    };
    let rmax = mesh.max_distance_from(c);
    let scale = radius / rmax;
    let mut out = mesh.clone();
    out.map_vertices(|p| scale * (rotation * (p - c)));
    // Remove the residual offset left by rounding, so the centroid is at the origin to ~1e-16.
    let residual = out.mass_properties().centroid;
    out.map_vertices(|p| p - residual);
    let after = out.mass_properties();
    let moments = DVec3::new(
        after.inertia.x_axis.x,
        after.inertia.y_axis.y,
        after.inertia.z_axis.z,
    );
    Ok((
        out,
        Normalisation {
            centroid: c,
            rotation,
            scale,
            input_volume: props.volume,
            moments,
        },
    ))
}

/// `Σ area·((c_f − c)·e)³` over the faces: which way along `e` the surface reaches further.
fn third_moment(mesh: &TriMesh, c: DVec3, e: DVec3) -> f64 {
    let s: f64 = (0..mesh.faces.len())
        .map(|i| {
            let [a, b, d] = mesh.triangle(i);
            let area = 0.5 * (b - a).cross(d - a).length();
            let x = ((a + b + d) / 3.0 - c).dot(e);
            area * x * x * x
        })
        .sum();
    let scale = mesh.max_distance_from(c).powi(3) * mesh.area();
    if s.abs() <= 1e-12 * scale {
        // Symmetric body: fall back to the sign of the largest component of `e`.
        let k = e.abs().max_position();
        return e[k];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipsoid(radii: DVec3, subdivisions: u32) -> TriMesh {
        let mut m = TriMesh::icosphere(1.0, DVec3::ZERO, subdivisions);
        m.map_vertices(|p| p * radii);
        m
    }

    #[test]
    fn normalisation_centres_aligns_sorts_and_scales() {
        // A lopsided body: an ellipsoid with a bump, rotated and shifted.
        let mut m = ellipsoid(DVec3::new(3.0, 1.0, 2.0), 4);
        m.map_vertices(|p| {
            let bump = 0.4 * (-(p - DVec3::new(2.5, 0.5, 0.5)).length_squared()).exp();
            p * (1.0 + bump)
        });
        let r = DMat3::from_euler(glam::EulerRot::XYZ, 0.4, 1.2, -0.8);
        m.map_vertices(|p| r * p + DVec3::new(10.0, -4.0, 7.0));
        let (n, info) = normalise(&m, 1.0, true, Path::new("test")).unwrap();
        let p = n.mass_properties();
        assert!(p.centroid.length() < 1e-9, "{:?}", p.centroid);
        let i = p.inertia;
        let scale = i.x_axis.x.abs().max(i.z_axis.z.abs());
        for off in [i.x_axis.y, i.x_axis.z, i.y_axis.z] {
            assert!(off.abs() < 1e-9 * scale, "off-diagonal {off}");
        }
        assert!(i.x_axis.x <= i.y_axis.y && i.y_axis.y <= i.z_axis.z);
        assert!((n.max_distance_from(DVec3::ZERO) - 1.0).abs() < 1e-9);
        assert!((info.rotation.determinant() - 1.0).abs() < 1e-12);
        // The bump sits at +x (third-moment sign rule) and the volume is positive.
        let xmax = n.vertices.iter().map(|v| v.x).fold(f64::MIN, f64::max);
        let xmin = n.vertices.iter().map(|v| v.x).fold(f64::MAX, f64::min);
        assert!(xmax > -xmin);
        assert!(p.volume > 0.0);
        // Deterministic: normalising again changes nothing beyond rounding.
        let (n2, _) = normalise(&n, 1.0, true, Path::new("test")).unwrap();
        let d = n
            .vertices
            .iter()
            .zip(&n2.vertices)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        assert!(d < 1e-9, "{d}");
    }

    #[test]
    fn inside_out_mesh_is_an_error_naming_it() {
        let mut m = ellipsoid(DVec3::ONE, 2);
        m.flip_winding();
        let e = normalise(&m, 1.0, true, Path::new("inverted.obj")).unwrap_err();
        assert!(e.to_string().contains("inverted.obj"), "{e}");
    }
}

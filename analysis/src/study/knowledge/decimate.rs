//! Decimation of a shape model: quadric-error edge collapse by meshoptimizer (the `meshopt`
//! crate), down to a fraction of the faces. The collapses keep vertices where they are (each
//! collapse merges an edge onto one of its ends), so the result's vertices are a subset of the
//! model's, in full precision.
//!
//! meshoptimizer refuses collapses that would fold a face over but does not promise a closed
//! manifold: where a collapse squeezes a thin part flat, two faces on the same three vertices
//! (a fin, of no volume) make their edges non-manifold. Such pairs are removed, which leaves
//! the surface closed. A result still with a boundary or a non-manifold edge is rejected, and
//! the collapse is tried again at a larger face count (×1.25, up to four times) before it is
//! an error, so a decimated model is always closed with a positive volume, like every model
//! CbC correlates with; its face count is recorded with every row.

use renderer::geometry::TriMesh;

/// A closed decimation of `mesh` to about `fraction` of its faces, and the faces it has.
pub fn decimate(mesh: &TriMesh, fraction: f64) -> Result<TriMesh, String> {
    let positions: Vec<[f32; 3]> = mesh
        .vertices
        .iter()
        .map(|v| v.as_vec3().to_array())
        .collect();
    let indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    let mut target = (mesh.faces.len() as f64 * fraction).round().max(4.0);
    let mut last = String::new();
    for _ in 0..5 {
        let kept = meshopt::simplify_decoder(
            &indices,
            &positions,
            3 * target as usize,
            1.0,
            meshopt::SimplifyOptions::None,
            None,
        );
        let decimated = compact(mesh, &without_fins(&kept));
        let report = decimated.edge_report();
        let volume = decimated.mass_properties().volume;
        if report.is_closed() && volume > 0.0 {
            return Ok(decimated);
        }
        last = format!(
            "{} faces: {} boundary edge(s), {} non-manifold edge(s), volume {volume:e}",
            decimated.faces.len(),
            report.boundary_edges,
            report.non_manifold_edges
        );
        target *= 1.25;
    }
    Err(format!("no closed decimation found (last try: {last})"))
}

/// `indices` without the pairs of faces on the same three vertices (a fin of no volume).
fn without_fins(indices: &[u32]) -> Vec<u32> {
    let key = |f: &[u32]| {
        let mut k = [f[0], f[1], f[2]];
        k.sort_unstable();
        k
    };
    let mut count: std::collections::HashMap<[u32; 3], usize> = Default::default();
    for f in indices.chunks(3) {
        *count.entry(key(f)).or_default() += 1;
    }
    indices
        .chunks(3)
        .filter(|f| count[&key(f)] % 2 == 1)
        .flatten()
        .copied()
        .collect()
}

/// The mesh of the faces `indices` (into `mesh`'s vertices), unused vertices dropped.
fn compact(mesh: &TriMesh, indices: &[u32]) -> TriMesh {
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let faces = indices
        .chunks(3)
        .map(|f| {
            let mut face = [0u32; 3];
            for (slot, &i) in face.iter_mut().zip(f) {
                if new_index[i as usize] == u32::MAX {
                    new_index[i as usize] = vertices.len() as u32;
                    vertices.push(mesh.vertices[i as usize]);
                }
                *slot = new_index[i as usize];
            }
            face
        })
        .collect();
    TriMesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_decimated_sphere_is_closed_smaller_and_close() {
        let s = TriMesh::icosphere(1.0, DVec3::ZERO, 5);
        let d = decimate(&s, 0.1).unwrap();
        let ratio = d.faces.len() as f64 / s.faces.len() as f64;
        assert!((0.08..=0.13).contains(&ratio), "{ratio}");
        assert!(d.edge_report().is_closed());
        let (v0, v1) = (s.mass_properties().volume, d.mass_properties().volume);
        assert!(v1 < v0 && v1 > 0.97 * v0, "{v1} vs {v0}");
    }

    #[test]
    fn fins_are_removed_in_pairs() {
        let kept = without_fins(&[0, 1, 2, 2, 1, 0, 0, 2, 3, 1, 3, 2]);
        assert_eq!(kept, vec![0, 2, 3, 1, 3, 2]);
    }
}

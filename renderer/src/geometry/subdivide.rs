//! Midpoint subdivision of triangle meshes: every triangle into four, new vertices at the edge
//! midpoints. The geometry is kept exactly (the new vertices lie on the old faces), so a coarse
//! mesh can be refined to carry another shape's detail (as morphing does) or displaced by
//! procedural surface detail without changing its shape first.

use glam::DVec3;

use crate::geometry::TriMesh;

/// Midpoint subdivision (each triangle into four, new vertices at edge midpoints), which keeps
/// the geometry exactly, repeated while the mesh has fewer than `target_faces / 2` faces, so the
/// result has between `target_faces / 2` and `2 · target_faces` faces (unless already larger).
pub fn refine(mesh: &TriMesh, target_faces: usize) -> TriMesh {
    let mut m = mesh.clone();
    while target_faces > 0 && m.faces.len() < target_faces / 2 {
        m = subdivide(&m);
    }
    m
}

/// One round of midpoint subdivision.
pub fn subdivide(mesh: &TriMesh) -> TriMesh {
    use std::collections::HashMap;
    let mut vertices = mesh.vertices.clone();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.faces.len() * 2);
    let mut faces = Vec::with_capacity(mesh.faces.len() * 4);
    let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<DVec3>| -> u32 {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            vertices.push(0.5 * (vertices[a as usize] + vertices[b as usize]));
            (vertices.len() - 1) as u32
        })
    };
    for &[a, b, c] in &mesh.faces {
        let ab = midpoint(a, b, &mut vertices);
        let bc = midpoint(b, c, &mut vertices);
        let ca = midpoint(c, a, &mut vertices);
        faces.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
    }
    TriMesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> TriMesh {
        TriMesh {
            vertices: vec![
                DVec3::new(1.0, 1.0, 1.0),
                DVec3::new(1.0, -1.0, -1.0),
                DVec3::new(-1.0, 1.0, -1.0),
                DVec3::new(-1.0, -1.0, 1.0),
            ],
            faces: vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
        }
    }

    #[test]
    fn subdivision_quadruples_faces_shares_edges_and_keeps_volume() {
        let t = tetrahedron();
        let s = subdivide(&t);
        assert_eq!(s.faces.len(), 16);
        // V − E + F = 2: 4 + 6 midpoints, shared between the two faces of each edge.
        assert_eq!(s.vertices.len(), 10);
        let (v0, v1) = (t.mass_properties().volume, s.mass_properties().volume);
        assert!((v0 - v1).abs() < 1e-12 * v0.abs(), "{v0} vs {v1}");
    }

    #[test]
    fn refine_stops_within_a_factor_two_of_the_target() {
        let r = refine(&tetrahedron(), 1000);
        assert!((500..=2000).contains(&r.faces.len()), "{}", r.faces.len());
        assert!(r.edge_report().is_closed());
        assert_eq!(refine(&tetrahedron(), 0).faces.len(), 4);
    }
}

//! Closed triangle meshes: checking, mass properties and the measures every shape needs (the
//! readers and writers of mesh files are the `format` module's).
//!
//! Vertices are kept in `f64` so that the mass properties (volume centroid, inertia tensor) of a
//! mesh in kilometres are exact to far below a pixel; the BVH works on an `f32` copy.

use std::collections::HashMap;
use std::path::Path;

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::error::{RenderError, Result};

/// The largest coordinate a mesh vertex may have, in any unit: far beyond any body, and small
/// enough that the BVH's `f32` copy (and its squared extents) stay finite.
pub const MAX_COORDINATE: f64 = 1e12;

/// A triangle mesh, counter-clockwise winding seen from outside (outward normals).
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Triangles as indices into `vertices`.
    pub faces: Vec<[u32; 3]>,
}

/// What loading or checking a mesh found that the user should know about.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MeshReport {
    /// Faces dropped because they had zero area or repeated a vertex.
    pub degenerate_faces_dropped: usize,
    /// Edges used by exactly one face (holes in the surface).
    pub boundary_edges: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
}

impl MeshReport {
    /// True when every edge is shared by exactly two faces, so the mesh bounds a volume.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0
    }

    /// Human-readable warnings (empty when there is nothing to say).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.degenerate_faces_dropped > 0 {
            w.push(format!(
                "dropped {} degenerate face(s)",
                self.degenerate_faces_dropped
            ));
        }
        if !self.is_closed() {
            w.push(format!(
                "mesh is not closed ({} boundary edge(s), {} non-manifold edge(s)): \
                 its volume centroid is not a true centre of mass",
                self.boundary_edges, self.non_manifold_edges
            ));
        }
        w
    }
}

/// Volume, centre of mass and inertia of the solid a closed mesh bounds (uniform unit density).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Signed volume: positive for outward-facing (counter-clockwise) winding.
    pub volume: f64,
    /// Volume centroid, i.e. the centre of mass for uniform density.
    pub centroid: DVec3,
    /// Inertia tensor about the centroid, for unit density (columns are the tensor's columns).
    pub inertia: DMat3,
}

/// The tetrahedron of the origin, the unit points on x and y, and `(0, 0, apex_z)`, faces
/// wound outward: the smallest closed mesh, for the mesh readers' and writers' tests.
#[cfg(test)]
pub(crate) fn corner_tetrahedron(apex_z: f64) -> TriMesh {
    TriMesh {
        vertices: vec![
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 0.0, apex_z),
        ],
        faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

impl TriMesh {
    /// Builds a mesh, checking that every vertex is finite and within ±[`MAX_COORDINATE`] and
    /// every index in range, and
    /// dropping degenerate faces. `origin` names the source in error messages.
    pub fn new(
        vertices: Vec<DVec3>,
        faces: Vec<[u32; 3]>,
        origin: &Path,
    ) -> Result<(TriMesh, MeshReport)> {
        if let Some(i) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(RenderError::mesh(
                origin,
                format!("vertex {} is not finite: {:?}", i + 1, vertices[i]),
            ));
        }
        if let Some(i) = vertices
            .iter()
            .position(|v| v.abs().max_element() > MAX_COORDINATE)
        {
            return Err(RenderError::mesh(
                origin,
                format!(
                    "vertex {} is out of range: {:?} (coordinates must be within ±{MAX_COORDINATE:e})",
                    i + 1,
                    vertices[i]
                ),
            ));
        }
        let n = vertices.len();
        if let Some((fi, f)) = faces
            .iter()
            .enumerate()
            .find(|(_, f)| f.iter().any(|&i| i as usize >= n))
        {
            return Err(RenderError::mesh(
                origin,
                format!(
                    "face {} refers to vertex {} but the mesh has {} vertices",
                    fi + 1,
                    f.iter().map(|&i| i as usize + 1).max().unwrap_or(0),
                    n
                ),
            ));
        }
        let before = faces.len();
        let faces: Vec<[u32; 3]> = faces
            .into_iter()
            .filter(|f| {
                let [a, b, c] = f.map(|i| vertices[i as usize]);
                f[0] != f[1] && f[1] != f[2] && f[0] != f[2] && (b - a).cross(c - a).length() > 0.0
            })
            .collect();
        if faces.is_empty() {
            return Err(RenderError::mesh(
                origin,
                "mesh has no (non-degenerate) faces",
            ));
        }
        let mesh = TriMesh { vertices, faces };
        let mut report = mesh.edge_report();
        report.degenerate_faces_dropped = before - mesh.faces.len();
        Ok((mesh, report))
    }

    /// Counts boundary and non-manifold edges: the faces' edges, as unordered vertex pairs,
    /// sorted in parallel and counted by runs (a hash map of every edge took seconds on
    /// million-face models).
    pub fn edge_report(&self) -> MeshReport {
        let mut edges: Vec<u64> = self
            .faces
            .par_iter()
            .flat_map_iter(|f| {
                (0..3).map(move |k| {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    (u64::from(a.min(b)) << 32) | u64::from(a.max(b))
                })
            })
            .collect();
        edges.par_sort_unstable();
        let (mut boundary_edges, mut non_manifold_edges) = (0, 0);
        for run in edges.chunk_by(|a, b| a == b) {
            match run.len() {
                1 => boundary_edges += 1,
                2 => {}
                _ => non_manifold_edges += 1,
            }
        }
        MeshReport {
            degenerate_faces_dropped: 0,
            boundary_edges,
            non_manifold_edges,
        }
    }

    /// The three corners of face `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [DVec3; 3] {
        self.faces[i].map(|k| self.vertices[k as usize])
    }

    /// Unit outward normal of face `i` (from the winding).
    pub fn face_normal(&self, i: usize) -> DVec3 {
        let [a, b, c] = self.triangle(i);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Area-weighted vertex normals, for smooth shading.
    pub fn vertex_normals(&self) -> Vec<DVec3> {
        let mut n = vec![DVec3::ZERO; self.vertices.len()];
        for f in &self.faces {
            let [a, b, c] = f.map(|k| self.vertices[k as usize]);
            let w = (b - a).cross(c - a);
            for &k in f {
                n[k as usize] += w;
            }
        }
        n.into_iter().map(|v| v.normalize_or_zero()).collect()
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.faces.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Largest distance of a vertex from `p` (the radius of the bounding sphere about `p`).
    pub fn max_distance_from(&self, p: DVec3) -> f64 {
        self.vertices
            .iter()
            .map(|v| v.distance(p))
            .fold(0.0, f64::max)
    }

    /// Applies `f` to every vertex.
    pub fn map_vertices(&mut self, f: impl Fn(DVec3) -> DVec3) {
        for v in &mut self.vertices {
            *v = f(*v);
        }
    }

    /// Reverses the winding of every face (turns normals inside out).
    pub fn flip_winding(&mut self) {
        for f in &mut self.faces {
            f.swap(1, 2);
        }
    }

    /// Volume, volume centroid and inertia tensor of the enclosed solid (uniform unit density).
    ///
    /// Exact polyhedral integrals over signed tetrahedra (D. Eberly, "Polyhedral Mass
    /// Properties (Revisited)", 2002), evaluated about the bounding-box centre to keep
    /// precision for meshes far from the origin.
    pub fn mass_properties(&self) -> MassProperties {
        let (lo, hi) = self.vertices.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        let reference = 0.5 * (lo + hi);
        let mut intg = [0.0f64; 10];
        for f in &self.faces {
            let [p0, p1, p2] = f.map(|k| self.vertices[k as usize] - reference);
            let d = (p1 - p0).cross(p2 - p0);
            let sx = subexpressions(p0.x, p1.x, p2.x);
            let sy = subexpressions(p0.y, p1.y, p2.y);
            let sz = subexpressions(p0.z, p1.z, p2.z);
            intg[0] += d.x * sx.f1;
            intg[1] += d.x * sx.f2;
            intg[2] += d.y * sy.f2;
            intg[3] += d.z * sz.f2;
            intg[4] += d.x * sx.f3;
            intg[5] += d.y * sy.f3;
            intg[6] += d.z * sz.f3;
            intg[7] += d.x * (p0.y * sx.g[0] + p1.y * sx.g[1] + p2.y * sx.g[2]);
            intg[8] += d.y * (p0.z * sy.g[0] + p1.z * sy.g[1] + p2.z * sy.g[2]);
            intg[9] += d.z * (p0.x * sz.g[0] + p1.x * sz.g[1] + p2.x * sz.g[2]);
        }
        const MULT: [f64; 10] = [
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 24.0,
            1.0 / 24.0,
            1.0 / 60.0,
            1.0 / 60.0,
            1.0 / 60.0,
            1.0 / 120.0,
            1.0 / 120.0,
            1.0 / 120.0,
        ];
        for (v, m) in intg.iter_mut().zip(MULT) {
            *v *= m;
        }
        let volume = intg[0];
        let c = DVec3::new(intg[1], intg[2], intg[3]) / volume;
        let ixx = intg[5] + intg[6] - volume * (c.y * c.y + c.z * c.z);
        let iyy = intg[4] + intg[6] - volume * (c.z * c.z + c.x * c.x);
        let izz = intg[4] + intg[5] - volume * (c.x * c.x + c.y * c.y);
        let ixy = -(intg[7] - volume * c.x * c.y);
        let iyz = -(intg[8] - volume * c.y * c.z);
        let ixz = -(intg[9] - volume * c.z * c.x);
        MassProperties {
            volume,
            centroid: c + reference,
            inertia: DMat3::from_cols(
                DVec3::new(ixx, ixy, ixz),
                DVec3::new(ixy, iyy, iyz),
                DVec3::new(ixz, iyz, izz),
            ),
        }
    }

    /// A UV sphere-like icosphere of radius `radius` about `center`: `subdivisions` rounds of
    /// midpoint subdivision of an icosahedron, projected to the sphere (20·4^n faces).
    pub fn icosphere(radius: f64, center: DVec3, subdivisions: u32) -> TriMesh {
        let t = (1.0 + 5.0f64.sqrt()) / 2.0;
        let mut vertices: Vec<DVec3> = [
            (-1.0, t, 0.0),
            (1.0, t, 0.0),
            (-1.0, -t, 0.0),
            (1.0, -t, 0.0),
            (0.0, -1.0, t),
            (0.0, 1.0, t),
            (0.0, -1.0, -t),
            (0.0, 1.0, -t),
            (t, 0.0, -1.0),
            (t, 0.0, 1.0),
            (-t, 0.0, -1.0),
            (-t, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
        .collect();
        let mut faces: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::with_capacity(faces.len() * 4);
            let mut mid = |a: u32, b: u32, vertices: &mut Vec<DVec3>| -> u32 {
                *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let m = (vertices[a as usize] + vertices[b as usize]).normalize();
                    vertices.push(m);
                    (vertices.len() - 1) as u32
                })
            };
            for [a, b, c] in faces {
                let ab = mid(a, b, &mut vertices);
                let bc = mid(b, c, &mut vertices);
                let ca = mid(c, a, &mut vertices);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            faces = next;
        }
        let vertices = vertices.into_iter().map(|v| center + radius * v).collect();
        TriMesh { vertices, faces }
    }
}

struct Subexpressions {
    f1: f64,
    f2: f64,
    f3: f64,
    g: [f64; 3],
}

#[inline]
fn subexpressions(w0: f64, w1: f64, w2: f64) -> Subexpressions {
    let temp0 = w0 + w1;
    let f1 = temp0 + w2;
    let temp1 = w0 * w0;
    let temp2 = temp1 + w1 * temp0;
    let f2 = temp2 + w2 * f1;
    let f3 = w0 * temp1 + w1 * temp2 + w2 * f2;
    Subexpressions {
        f1,
        f2,
        f3,
        g: [
            f2 + w0 * (f1 + w0),
            f2 + w1 * (f1 + w1),
            f2 + w2 * (f1 + w2),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(lo: DVec3, hi: DVec3) -> TriMesh {
        let v = |x: usize, y: usize, z: usize| {
            DVec3::new(
                if x == 1 { hi.x } else { lo.x },
                if y == 1 { hi.y } else { lo.y },
                if z == 1 { hi.z } else { lo.z },
            )
        };
        let vertices = (0..8)
            .map(|i| v(i & 1, (i >> 1) & 1, (i >> 2) & 1))
            .collect();
        // Each quad listed counter-clockwise seen from outside.
        let quads = [
            [0, 2, 3, 1], // z = lo
            [4, 5, 7, 6], // z = hi
            [0, 1, 5, 4], // y = lo
            [2, 6, 7, 3], // y = hi
            [0, 4, 6, 2], // x = lo
            [1, 3, 7, 5], // x = hi
        ];
        let faces = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh { vertices, faces }
    }

    #[test]
    fn box_mass_properties_are_exact() {
        let lo = DVec3::new(10.0, -3.0, 2.0);
        let size = DVec3::new(2.0, 4.0, 6.0);
        let m = cube(lo, lo + size).mass_properties();
        let v = size.x * size.y * size.z;
        assert!((m.volume - v).abs() < 1e-9 * v);
        assert!((m.centroid - (lo + 0.5 * size)).length() < 1e-12);
        let ixx = v * (size.y.powi(2) + size.z.powi(2)) / 12.0;
        let iyy = v * (size.x.powi(2) + size.z.powi(2)) / 12.0;
        let izz = v * (size.x.powi(2) + size.y.powi(2)) / 12.0;
        let i = m.inertia;
        assert!((i.x_axis.x - ixx).abs() < 1e-9 * ixx);
        assert!((i.y_axis.y - iyy).abs() < 1e-9 * iyy);
        assert!((i.z_axis.z - izz).abs() < 1e-9 * izz);
        assert!(i.x_axis.y.abs() < 1e-9 && i.x_axis.z.abs() < 1e-9 && i.y_axis.z.abs() < 1e-9);
    }

    #[test]
    fn inside_out_mesh_has_negative_volume() {
        let mut m = cube(DVec3::ZERO, DVec3::ONE);
        m.flip_winding();
        assert!((m.mass_properties().volume + 1.0).abs() < 1e-12);
    }

    #[test]
    fn icosphere_is_closed_and_converges_to_sphere_volume() {
        let m = TriMesh::icosphere(2.0, DVec3::new(1.0, 2.0, 3.0), 5);
        assert!(m.edge_report().is_closed());
        let p = m.mass_properties();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
        assert!((p.volume - exact).abs() / exact < 2e-3, "{}", p.volume);
        assert!((p.centroid - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-9);
    }

    #[test]
    fn open_mesh_and_degenerate_faces_are_reported() {
        let m = cube(DVec3::ZERO, DVec3::ONE);
        let mut faces = m.faces.clone();
        faces.pop();
        faces.push([0, 0, 1]);
        let (mesh, report) = TriMesh::new(m.vertices.clone(), faces, Path::new("t")).unwrap();
        assert_eq!(mesh.faces.len(), 11);
        assert_eq!(report.degenerate_faces_dropped, 1);
        assert_eq!(report.boundary_edges, 3);
        assert!(!report.is_closed());
        assert_eq!(report.warnings().len(), 2);
    }

    #[test]
    fn bad_vertices_and_indices_are_errors() {
        let m = cube(DVec3::ZERO, DVec3::ONE);
        let mut v = m.vertices.clone();
        v[3].y = f64::NAN;
        let e = TriMesh::new(v, m.faces.clone(), Path::new("bad.obj")).unwrap_err();
        assert!(e.to_string().contains("bad.obj") && e.to_string().contains("not finite"));
        let mut f = m.faces.clone();
        f[2][1] = 99;
        let e = TriMesh::new(m.vertices.clone(), f, Path::new("bad.obj")).unwrap_err();
        assert!(e.to_string().contains("refers to vertex 100"), "{e}");
    }
}

//! The morphing operator ⊕ of the study (its equation 6):
//! `S_w = w·S1 ⊕ (1 − w)·S2`.
//!
//! Each vertex of S1 is projected onto the surface of S2, then moved linearly between its
//! position on S1 (weight `w`) and its projection (weight `1 − w`). The result has S1's
//! topology, so it is closed whenever S1 is. Both shapes are expected in a common frame (both
//! normalised, sharing the centre of mass at the origin).
//!
//! Projection ([`Projection`]):
//! - `radial` (default): along the ray from the common centre of mass through the vertex, to
//!   the *outermost* intersection with S2 (found by casting from far outside back towards the
//!   centre and taking the first hit). Robust for the bodies of the study; overhangs of S2 are
//!   bridged. A vertex whose ray misses S2 falls back to the nearest surface point (counted).
//! - `nearest`: the nearest point of S2's surface.
//!
//! Where the outermost hit jumps between two lobes (67P's neck), neighbouring vertices land far
//! apart. [`relax_stretched`] detects faces stretched far beyond their size on S1 and smooths the
//! displacement field `P − S1` there with a few Laplacian steps.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use renderer::geometry::ClosestPoint;
use renderer::geometry::bvh::to_f32;
use renderer::geometry::{MeshBvh, TriMesh};

/// How a vertex of S1 is carried onto S2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Along the ray from the centre of mass, outermost intersection.
    #[default]
    Radial,
    /// Nearest surface point.
    Nearest,
}

/// Settings of the morphing operator.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MorphOptions {
    /// The projection onto S2.
    #[serde(default)]
    pub projection: Projection,
    /// A face is "stretched" (torn by the projection) when its stretch, longest edge after
    /// projection over longest edge on S1, exceeds `stretch_limit` times the median stretch of
    /// the faces sharing a vertex with it: a jump of the projection, not the smooth stretching
    /// of mapping one shape onto another. 0 disables relaxation.
    #[serde(default = "default_stretch_limit")]
    pub stretch_limit: f64,
    /// Laplacian smoothing steps of the displacement field on the stretched region (at least;
    /// see [`relax_stretched`]).
    #[serde(default = "default_relax_iterations")]
    pub relax_iterations: u32,
    /// Rings of neighbouring vertices added around the stretched faces before smoothing (at
    /// least; see [`relax_stretched`]).
    #[serde(default = "default_relax_rings")]
    pub relax_rings: u32,
}

fn default_stretch_limit() -> f64 {
    4.0
}
fn default_relax_iterations() -> u32 {
    10
}
fn default_relax_rings() -> u32 {
    2
}

impl Default for MorphOptions {
    fn default() -> Self {
        MorphOptions {
            projection: Projection::Radial,
            stretch_limit: default_stretch_limit(),
            relax_iterations: default_relax_iterations(),
            relax_rings: default_relax_rings(),
        }
    }
}

/// S2 prepared for projection: its mesh, a ray BVH and a closest-point BVH.
pub struct Target {
    /// The mesh (in the common frame).
    pub mesh: TriMesh,
    bvh: MeshBvh,
    closest: ClosestPoint,
    radius: f64,
}

impl Target {
    /// Prepares `mesh` as a projection target.
    pub fn new(mesh: TriMesh) -> Target {
        let bvh = MeshBvh::build(&mesh);
        let closest = ClosestPoint::build(&mesh);
        let radius = mesh.max_distance_from(DVec3::ZERO);
        Target {
            mesh,
            bvh,
            closest,
            radius,
        }
    }

    /// The closest-point structure of the surface.
    pub fn closest(&self) -> &ClosestPoint {
        &self.closest
    }

    /// Distance from `p` to the nearest point of the surface.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.closest.query(p).distance
    }

    /// The nearest surface point to `p`.
    pub fn nearest(&self, p: DVec3) -> DVec3 {
        self.closest.query(p).point
    }

    /// The outermost intersection of the ray from the origin through `p`, if any.
    ///
    /// The BVH is `f32`; the hit is then recomputed in `f64` against the plane of the face
    /// hit, so the point lies on S2 to double precision.
    pub fn radial(&self, p: DVec3) -> Option<DVec3> {
        let len = p.length();
        if len.is_nan() || len <= 1e-12 * self.radius.max(1e-300) {
            return None;
        }
        let u = p / len;
        let far = 1.5 * self.radius + 1e-3 * self.radius.max(1e-9);
        let o = u * far;
        let d = -u;
        // A ray through an edge or vertex of S2 can slip between faces in f32: retry from
        // origins moved sideways by 1e-6 of the size (the f64 refinement below still uses the
        // exact radial ray, against the plane of the face found).
        let side = u.any_orthonormal_vector();
        let side2 = u.cross(side);
        let hit = [DVec3::ZERO, side, side2, -side, -side2]
            .iter()
            .find_map(|&s| {
                let o2 = o + s * (1e-6 * self.radius);
                self.bvh.closest_hit(to_f32(o2), to_f32(d), 0.0, far as f32)
            })?;
        let [a, b, c] = self.mesh.triangle(hit.face as usize);
        let n = (b - a).cross(c - a);
        let denom = n.dot(d);
        let t = if denom.abs() > 1e-12 * n.length() {
            n.dot(a - o) / denom
        } else {
            hit.t as f64
        };
        Some(o + t * d)
    }
}

/// What happened while morphing, for the quality record.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MorphStats {
    /// Vertices whose radial ray missed S2 and were projected to the nearest point instead.
    pub radial_misses: usize,
    /// Faces found stretched beyond the limit after projection (whose displacement was relaxed).
    pub relaxed_faces: usize,
    /// Vertices whose displacement was smoothed.
    pub relaxed_vertices: usize,
    /// Faces still stretched beyond the limit after relaxation.
    pub stretched_after: usize,
    /// Faces of the morph whose normal points against the same face's normal on S1.
    pub flipped_faces: usize,
    /// Volume enclosed by S1's topology on the projections (the morph at `w = 0`, after
    /// relaxation); compare with S2's volume.
    pub projected_volume: f64,
}

/// Projects every vertex of `s1` onto `target`; returns the projections and the number of
/// radial misses (always 0 for nearest-point projection).
pub fn project(s1: &TriMesh, target: &Target, projection: Projection) -> (Vec<DVec3>, usize) {
    use rayon::prelude::*;
    let out: Vec<(DVec3, bool)> = s1
        .vertices
        .par_iter()
        .with_min_len(1024)
        .map(|&v| match projection {
            Projection::Nearest => (target.nearest(v), false),
            Projection::Radial => match target.radial(v) {
                Some(p) => (p, false),
                None => (target.nearest(v), true),
            },
        })
        .collect();
    let misses = out.iter().filter(|x| x.1).count();
    (out.into_iter().map(|x| x.0).collect(), misses)
}

/// Vertex adjacency (compressed rows): the neighbours of vertex `i` are
/// `neighbours[offsets[i]..offsets[i + 1]]`.
pub struct Adjacency {
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
}

impl Adjacency {
    /// Builds the vertex adjacency of `mesh` (each edge once per direction).
    pub fn new(mesh: &TriMesh) -> Adjacency {
        let n = mesh.vertices.len();
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(mesh.faces.len() * 6);
        for f in &mesh.faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                pairs.push((a, b));
                pairs.push((b, a));
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0usize; n + 1];
        for &(a, _) in &pairs {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        Adjacency {
            offsets,
            neighbours: pairs.into_iter().map(|p| p.1).collect(),
        }
    }

    /// The neighbours of vertex `i`.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.neighbours[self.offsets[i]..self.offsets[i + 1]]
    }
}

fn longest_edge(v: &[DVec3], f: &[u32; 3]) -> f64 {
    let [a, b, c] = f.map(|k| v[k as usize]);
    a.distance(b).max(b.distance(c)).max(c.distance(a))
}

/// Per-face stretch (longest edge on `projected` over longest edge on S1).
fn stretch_ratios(s1: &TriMesh, projected: &[DVec3]) -> Vec<f64> {
    s1.faces
        .iter()
        .map(|f| longest_edge(projected, f) / longest_edge(&s1.vertices, f).max(1e-300))
        .collect()
}

/// For each face, the median stretch of the faces sharing a vertex with it (itself included).
fn local_medians(s1: &TriMesh, ratios: &[f64]) -> Vec<f64> {
    let n = s1.vertices.len();
    let mut offsets = vec![0usize; n + 1];
    for f in &s1.faces {
        for &k in f {
            offsets[k as usize + 1] += 1;
        }
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut around = vec![0u32; offsets[n]];
    for (fi, f) in s1.faces.iter().enumerate() {
        for &k in f {
            around[fill[k as usize]] = fi as u32;
            fill[k as usize] += 1;
        }
    }
    let mut local: Vec<f64> = Vec::with_capacity(32);
    let mut ids: Vec<u32> = Vec::with_capacity(32);
    s1.faces
        .iter()
        .map(|f| {
            ids.clear();
            for &k in f {
                ids.extend_from_slice(&around[offsets[k as usize]..offsets[k as usize + 1]]);
            }
            ids.sort_unstable();
            ids.dedup();
            local.clear();
            local.extend(ids.iter().map(|&g| ratios[g as usize]));
            let mid = local.len() / 2;
            *local.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
        })
        .collect()
}

/// Largest number of rings the relaxed region grows by, and of smoothing steps.
const MAX_RINGS: u32 = 8;
const MAX_ITERATIONS: u32 = 64;

/// Detects faces torn by the projection and smooths the displacement `P − S1` over them, the
/// rest of the field held fixed.
///
/// A face is torn when its stretch exceeds `stretch_limit` × the median stretch around it
/// ([`MorphOptions::stretch_limit`]). The jump across a tear can span many faces of S1 (at
/// 67P's neck, a few tenths of the size against edges of a hundredth), so the region grows by
/// `max(relax_rings, ⌈jump / median edge⌉)` rings (the jump: the median longest edge of the
/// torn faces; at most 8 rings) and is smoothed with `max(relax_iterations, rings²)`
/// Gauss–Seidel Laplacian steps (at most 64), enough for the displacement to spread over the
/// region rather than stay a wall, while the rest of S2's shape is kept. Returns (torn faces,
/// relaxed vertices, faces still stretched beyond the limit against the medians measured
/// before relaxation).
pub fn relax_stretched(
    s1: &TriMesh,
    projected: &mut [DVec3],
    opts: &MorphOptions,
) -> (usize, usize, usize) {
    if opts.stretch_limit <= 0.0 || s1.faces.is_empty() {
        return (0, 0, 0);
    }
    let ratios = stretch_ratios(s1, projected);
    let medians = local_medians(s1, &ratios);
    let torn: Vec<usize> = (0..s1.faces.len())
        .filter(|&f| ratios[f] > opts.stretch_limit * medians[f])
        .collect();
    if torn.is_empty() {
        return (0, 0, 0);
    }
    let mut edges: Vec<f64> = s1
        .faces
        .iter()
        .map(|f| longest_edge(&s1.vertices, f))
        .collect();
    let mid = edges.len() / 2;
    let edge = *edges.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    let mut jumps: Vec<f64> = torn
        .iter()
        .map(|&f| longest_edge(projected, &s1.faces[f]))
        .collect();
    let mid = jumps.len() / 2;
    let jump = *jumps.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    let rings = ((jump / edge.max(1e-300)).ceil() as u32)
        .max(opts.relax_rings)
        .min(MAX_RINGS);
    let iterations = opts.relax_iterations.max(rings * rings).min(MAX_ITERATIONS);
    let adj = Adjacency::new(s1);
    let n = s1.vertices.len();
    let mut in_region = vec![false; n];
    for &f in &torn {
        for &k in &s1.faces[f] {
            in_region[k as usize] = true;
        }
    }
    for _ in 0..rings {
        let grow: Vec<usize> = (0..n)
            .filter(|&i| !in_region[i] && adj.of(i).iter().any(|&j| in_region[j as usize]))
            .collect();
        for i in grow {
            in_region[i] = true;
        }
    }
    let region: Vec<usize> = (0..n).filter(|&i| in_region[i]).collect();
    let mut disp: Vec<DVec3> = projected
        .iter()
        .zip(&s1.vertices)
        .map(|(p, v)| *p - *v)
        .collect();
    for _ in 0..iterations {
        for &i in &region {
            let nb = adj.of(i);
            if !nb.is_empty() {
                disp[i] = nb.iter().map(|&j| disp[j as usize]).sum::<DVec3>() / nb.len() as f64;
            }
        }
    }
    for &i in &region {
        projected[i] = s1.vertices[i] + disp[i];
    }
    let after = stretch_ratios(s1, projected);
    let still = (0..s1.faces.len())
        .filter(|&f| after[f] > opts.stretch_limit * medians[f])
        .count();
    (torn.len(), region.len(), still)
}

/// `w·S1 ⊕ (1 − w)·S2`: the morph of `s1` towards `target` with weight `w` on S1.
///
/// At `w = 1` the result is S1 exactly; at `w = 0` every vertex lies on S2 (up to the
/// relaxation of stretched faces, which moves only vertices of faces the projection tore).
pub fn morph(s1: &TriMesh, target: &Target, w: f64, opts: &MorphOptions) -> (TriMesh, MorphStats) {
    let (mut projected, radial_misses) = project(s1, target, opts.projection);
    let (relaxed_faces, relaxed_vertices, stretched_after) =
        relax_stretched(s1, &mut projected, opts);
    let projected_volume = TriMesh {
        vertices: projected.clone(),
        faces: s1.faces.clone(),
    }
    .mass_properties()
    .volume;
    let vertices: Vec<DVec3> = s1
        .vertices
        .iter()
        .zip(&projected)
        .map(|(&v, &p)| w * v + (1.0 - w) * p)
        .collect();
    let mesh = TriMesh {
        vertices,
        faces: s1.faces.clone(),
    };
    let flipped_faces = (0..mesh.faces.len())
        .filter(|&i| mesh.face_normal(i).dot(s1.face_normal(i)) < 0.0)
        .count();
    (
        mesh,
        MorphStats {
            radial_misses,
            relaxed_faces,
            relaxed_vertices,
            stretched_after,
            flipped_faces,
            projected_volume,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(r: f64, n: u32) -> TriMesh {
        TriMesh::icosphere(r, DVec3::ZERO, n)
    }

    #[test]
    fn weight_one_returns_s1_exactly() {
        let mut s1 = sphere(1.0, 3);
        s1.map_vertices(|p| p * DVec3::new(1.0, 0.7, 0.4));
        let target = Target::new(sphere(0.8, 2));
        let (m, _) = morph(&s1, &target, 1.0, &MorphOptions::default());
        assert_eq!(m, s1);
    }

    #[test]
    fn weight_zero_lies_on_s2() {
        let mut s1 = sphere(1.0, 3);
        s1.map_vertices(|p| p * DVec3::new(1.0, 0.8, 0.6));
        let mut s2 = sphere(1.0, 3);
        s2.map_vertices(|p| p * DVec3::new(0.8, 1.0, 0.7) * (1.0 + 0.1 * (5.0 * p.x).sin()));
        let target = Target::new(s2);
        let size = target.radius;
        for projection in [Projection::Radial, Projection::Nearest] {
            let opts = MorphOptions {
                projection,
                ..MorphOptions::default()
            };
            let (m, stats) = morph(&s1, &target, 0.0, &opts);
            assert_eq!(stats.radial_misses, 0);
            // Nothing is torn here, so no vertex is moved off S2 by the relaxation.
            assert_eq!(stats.relaxed_faces, 0, "{projection:?}");
            let worst = m
                .vertices
                .iter()
                .map(|&v| target.distance(v))
                .fold(0.0, f64::max);
            assert!(worst <= 1e-6 * size, "{projection:?}: {worst}");
            assert_eq!(m.faces, s1.faces);
        }
    }

    #[test]
    fn concentric_spheres_morph_to_the_interpolated_radius() {
        let (a, b) = (1.0, 0.6);
        // Same tessellation: radial rays pass through S2's vertices, so the result is exact.
        let s1 = sphere(a, 3);
        let target = Target::new(sphere(b, 3));
        for w in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let (m, _) = morph(&s1, &target, w, &MorphOptions::default());
            let r = w * a + (1.0 - w) * b;
            for v in &m.vertices {
                assert!(
                    (v.length() - r).abs() < 1e-9,
                    "w {w}: {} vs {r}",
                    v.length()
                );
            }
        }
        // Different tessellations: within S2's chordal error (≈ r·(1 − cos θ) of its faces).
        let target = Target::new(sphere(b, 4));
        let (m, _) = morph(&sphere(a, 2), &target, 0.5, &MorphOptions::default());
        for v in &m.vertices {
            assert!((v.length() - 0.8).abs() < 0.5 * b * 3e-3, "{}", v.length());
        }
    }

    #[test]
    fn torn_faces_are_detected_and_relaxed() {
        // Pull one vertex far out in the projection: its faces are stretched, relaxation
        // spreads the displacement and the tear shrinks.
        let s1 = sphere(1.0, 3);
        let mut p: Vec<DVec3> = s1.vertices.clone();
        p[0] *= 3.0;
        let before = p[0];
        let (faces, verts, after) = relax_stretched(&s1, &mut p, &MorphOptions::default());
        assert!(faces >= 5, "{faces}");
        assert!(verts > faces / 2);
        assert!(after < faces);
        assert!(p[0].length() < before.length());
    }
}

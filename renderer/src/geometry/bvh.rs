//! Ray queries against a triangle mesh through an obvhs BVH2.
//!
//! Triangles are stored once more in the BVH's leaf order (so a leaf's primitives are
//! contiguous in memory), as a corner and two edges in `f32`, ready for the Möller–Trumbore test.

use std::time::Duration;

use glam::{DVec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

use super::mesh::TriMesh;

#[derive(Clone, Copy, Debug)]
struct PreparedTriangle {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

/// A ray–triangle hit: distance, the face (index into the mesh's faces) and barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Index of the face in the original mesh.
    pub face: u32,
    /// Barycentric weight of the face's second vertex.
    pub b1: f32,
    /// Barycentric weight of the face's third vertex.
    pub b2: f32,
    /// The hit point, rebuilt from the barycentrics on the triangle (far more accurate than
    /// `origin + t·dir` when the ray comes from far away).
    pub position: Vec3A,
}

/// A BVH over a mesh's triangles, answering closest-hit and occlusion queries.
pub struct MeshBvh {
    bvh: Bvh2,
    triangles: Vec<PreparedTriangle>,
    face_of: Vec<u32>,
}

impl MeshBvh {
    /// Builds the BVH (obvhs PLOC builder, "medium" quality).
    pub fn build(mesh: &TriMesh) -> MeshBvh {
        let tris: Vec<Triangle> = (0..mesh.faces.len())
            .map(|i| {
                let [a, b, c] = mesh.triangle(i).map(to_f32);
                Triangle {
                    v0: a,
                    v1: b,
                    v2: c,
                }
            })
            .collect();
        let bvh = build_bvh2_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let face_of = bvh.primitive_indices.clone();
        let triangles = face_of
            .iter()
            .map(|&f| {
                let t = &tris[f as usize];
                PreparedTriangle {
                    v0: t.v0,
                    e1: t.v1 - t.v0,
                    e2: t.v2 - t.v0,
                }
            })
            .collect();
        MeshBvh {
            bvh,
            triangles,
            face_of,
        }
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.face_of.len()
    }

    /// True when the BVH indexes no triangle.
    pub fn is_empty(&self) -> bool {
        self.face_of.is_empty()
    }

    /// The closest hit along `origin + t·dir`, `tmin < t < tmax` (`dir` need not be unit).
    #[inline]
    pub fn closest_hit(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> Option<TriangleHit> {
        let ray = Ray::new(origin, dir, tmin, tmax);
        let mut hit = RayHit::none();
        let mut bary = (0.0f32, 0.0f32);
        let mut best_slot = u32::MAX;
        let tris = &self.triangles;
        self.bvh
            .ray_traverse(ray, &mut hit, |r, slot| match intersect(&tris[slot], r) {
                Some((t, b1, b2)) if t < r.tmax => {
                    bary = (b1, b2);
                    best_slot = slot as u32;
                    t
                }
                _ => f32::INFINITY,
            });
        (best_slot != u32::MAX && hit.t < tmax).then(|| {
            let tri = &tris[best_slot as usize];
            TriangleHit {
                t: hit.t,
                face: self.face_of[best_slot as usize],
                b1: bary.0,
                b2: bary.1,
                position: tri.v0 + bary.0 * tri.e1 + bary.1 * tri.e2,
            }
        })
    }

    /// True when nothing blocks the segment `origin + t·dir`, `tmin < t < tmax`.
    #[inline]
    pub fn unoccluded(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> bool {
        let ray = Ray::new(origin, dir, tmin, tmax);
        let tris = &self.triangles;
        self.bvh.ray_traverse_miss(ray, |r, slot| {
            intersect(&tris[slot], r).map_or(f32::INFINITY, |h| h.0)
        })
    }
}

/// Converts a point to the BVH's precision.
#[inline]
pub fn to_f32(v: DVec3) -> Vec3A {
    Vec3A::new(v.x as f32, v.y as f32, v.z as f32)
}

/// Möller–Trumbore, two-sided; returns `(t, b1, b2)` for `tmin < t < tmax`.
#[inline(always)]
fn intersect(tri: &PreparedTriangle, ray: &Ray) -> Option<(f32, f32, f32)> {
    let p = ray.direction.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = ray.origin - tri.v0;
    let b1 = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(tri.e1);
    let b2 = ray.direction.dot(q) * inv_det;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv_det;
    (t > ray.tmin && t < ray.tmax).then_some((t, b1, b2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_hit_an_icosphere_where_a_sphere_would_be() {
        let mesh = TriMesh::icosphere(1.0, DVec3::ZERO, 4);
        let bvh = MeshBvh::build(&mesh);
        assert_eq!(bvh.len(), mesh.faces.len());
        for k in 0..200 {
            let a = k as f32 * 0.7;
            let origin = Vec3A::new(5.0 * a.cos(), 5.0 * a.sin(), 0.3 * (a * 1.3).sin());
            let dir = (-origin).normalize();
            let hit = bvh
                .closest_hit(origin, dir, 0.0, f32::INFINITY)
                .expect("a ray through the centre hits");
            assert!(
                (hit.t - (origin.length() - 1.0)).abs() < 2e-3,
                "t = {}",
                hit.t
            );
            let [p0, p1, p2] = mesh.triangle(hit.face as usize).map(to_f32);
            let p = p0 + hit.b1 * (p1 - p0) + hit.b2 * (p2 - p0);
            assert!((p - (origin + hit.t * dir)).length() < 1e-5);
            assert!(!bvh.unoccluded(origin, dir, 0.0, f32::INFINITY));
            assert!(bvh.unoccluded(origin, -dir, 0.0, f32::INFINITY));
            assert!(bvh.unoccluded(origin, dir, 0.0, hit.t * 0.99));
        }
    }
}

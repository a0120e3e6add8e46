//! Ray queries against a triangle mesh through an obvhs BVH2.
//!
//! Triangles are stored once more in the BVH's leaf order (so a leaf's primitives are
//! contiguous in memory), as a corner and two edges in `f32`, ready for the Möller–Trumbore test.
//!
//! The parts, each below the ones that use it: [`rules`] (the prepared triangle, slab test,
//! culling margin and tie rule every path shares) and [`stack`]; [`lanes`] (the SIMD lanes and
//! the lane-wise triangle test) and [`mode`] (which traversal and lanes a query takes); then
//! the three traversals, [`binary`] (one ray, the reference), [`packet`] (eight rays through
//! the binary tree) and [`wide`] (one ray through the 8-wide tree); [`MeshBvh`] on top.

pub mod binary;
pub mod lanes;
pub mod mode;
pub mod packet;
pub mod rules;
pub mod stack;
pub mod wide;

#[cfg(test)]
mod packet_tests;
#[cfg(test)]
mod wide_tests;

use std::time::Duration;

use glam::Vec3A;
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::triangle::Triangle;

use super::mesh::TriMesh;
use binary::traverse;
use lanes::LANES;
use mode::{SimdLevel, TraceMode, trace_mode};
use packet::{PacketHits, RayPacket};
use rules::{Best, NO_SLOT, PreparedTriangle, ScalarRay, intersect, replaces};
pub use rules::{TriangleHit, to_f32};
use wide::WideBvh;

/// A BVH over a mesh's triangles, answering closest-hit and occlusion queries for single rays
/// (through an 8-wide tree, [`super::wide`], or the binary one) and for packets of [`LANES`]
/// rays (through the binary tree, [`super::packet`]).
///
/// The tree is obvhs' BVH2, collapsed once more into the wide tree; traversal is ours, the
/// same rules on every path: a box is entered when the slab test passes with
/// `t_max · CULL_MARGIN`, a hit replaces the best one when it is nearer, or equally near and in
/// a lower leaf slot. The closest hit is then the least `(t, slot)` over all triangles whatever
/// the visiting order, so the paths agree bit for bit.
pub struct MeshBvh {
    bvh: Bvh2,
    wide: WideBvh,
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
        let triangles: Vec<PreparedTriangle> = face_of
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
        let wide = WideBvh::from_bvh2(&bvh.nodes, &triangles);
        MeshBvh {
            bvh,
            wide,
            triangles,
            face_of,
        }
    }

    /// The wide tree and the triangles it indexes (for its tests).
    #[cfg(test)]
    pub(crate) fn wide_tree(&self) -> (&WideBvh, &[PreparedTriangle]) {
        (&self.wide, &self.triangles)
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.face_of.len()
    }

    /// True when the BVH indexes no triangle.
    pub fn is_empty(&self) -> bool {
        self.face_of.is_empty()
    }

    /// The hit record for the triangle in leaf slot `slot`; `None` for [`NO_SLOT`] (no hit).
    #[inline]
    fn hit_record(&self, slot: u32, t: f32, b1: f32, b2: f32) -> Option<TriangleHit> {
        (slot != NO_SLOT).then(|| {
            let tri = &self.triangles[slot as usize];
            TriangleHit {
                t,
                face: self.face_of[slot as usize],
                b1,
                b2,
                position: tri.v0 + b1 * tri.e1 + b2 * tri.e2,
            }
        })
    }

    /// The closest hit along `origin + t·dir`, `tmin < t < tmax` (`dir` need not be unit),
    /// through the tree of the process's [`trace_mode`]: the wide one with its kernels, or the
    /// binary one in [`TraceMode::SingleRay`].
    #[inline]
    pub fn closest_hit(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> Option<TriangleHit> {
        match trace_mode() {
            TraceMode::Packets(level) => self.closest_hit_wide(level, origin, dir, tmin, tmax),
            TraceMode::SingleRay => self.closest_hit_binary(origin, dir, tmin, tmax),
        }
    }

    /// [`MeshBvh::closest_hit`] with an explicit SIMD level (downgraded to what this CPU
    /// supports).
    #[inline]
    pub fn closest_hit_wide(
        &self,
        level: SimdLevel,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> Option<TriangleHit> {
        let ray = ScalarRay::new(origin, dir, tmin);
        let best = self.wide.closest(level.usable(), &ray, tmax);
        self.hit_record(best.slot, best.t, best.b1, best.b2)
    }

    /// [`MeshBvh::closest_hit`] through the binary tree, one box pair at a time: the reference
    /// the wide and packet paths are tested and measured against.
    pub fn closest_hit_binary(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> Option<TriangleHit> {
        let ray = ScalarRay::new(origin, dir, tmin);
        let mut best = Best::none(tmax);
        let tris = &self.triangles;
        traverse(&self.bvh.nodes, &ray, &mut best, |node, best| {
            for slot in node.first_index..node.first_index + node.prim_count {
                if let Some((t, b1, b2)) = intersect(&tris[slot as usize], &ray)
                    && replaces(t, slot, best.t, best.slot)
                {
                    *best = Best { t, slot, b1, b2 };
                }
            }
            true
        });
        self.hit_record(best.slot, best.t, best.b1, best.b2)
    }

    /// True when nothing blocks the segment `origin + t·dir`, `tmin < t < tmax`, through the
    /// tree of the process's [`trace_mode`] (as [`MeshBvh::closest_hit`]).
    #[inline]
    pub fn unoccluded(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> bool {
        match trace_mode() {
            TraceMode::Packets(level) => self.unoccluded_wide(level, origin, dir, tmin, tmax),
            TraceMode::SingleRay => self.unoccluded_binary(origin, dir, tmin, tmax),
        }
    }

    /// [`MeshBvh::unoccluded`] with an explicit SIMD level.
    #[inline]
    pub fn unoccluded_wide(
        &self,
        level: SimdLevel,
        origin: Vec3A,
        dir: Vec3A,
        tmin: f32,
        tmax: f32,
    ) -> bool {
        let ray = ScalarRay::new(origin, dir, tmin);
        self.wide.unoccluded(level.usable(), &ray, tmax)
    }

    /// [`MeshBvh::unoccluded`] through the binary tree (the reference, as
    /// [`MeshBvh::closest_hit_binary`]).
    pub fn unoccluded_binary(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> bool {
        let ray = ScalarRay::new(origin, dir, tmin);
        // The limit stays `tmax`: an occlusion query culls by the segment, not by hits.
        let mut best = Best::none(tmax);
        let tris = &self.triangles;
        let mut blocked = false;
        traverse(&self.bvh.nodes, &ray, &mut best, |node, _| {
            for slot in node.first_index..node.first_index + node.prim_count {
                if let Some((t, _, _)) = intersect(&tris[slot as usize], &ray)
                    && t < tmax
                {
                    blocked = true;
                    return false;
                }
            }
            true
        });
        !blocked
    }

    /// The closest hit of each active lane of `packet` (`None` for misses and inactive lanes):
    /// the same answers, bit for bit, as [`MeshBvh::closest_hit`] on each lane's ray. Uses the
    /// SIMD level [`SimdLevel::selected`].
    pub fn closest_hit_packet(&self, packet: &RayPacket) -> [Option<TriangleHit>; LANES] {
        self.closest_hit_packet_with(SimdLevel::selected(), packet)
    }

    /// [`MeshBvh::closest_hit_packet`] with an explicit SIMD level (downgraded to what this
    /// CPU supports).
    pub fn closest_hit_packet_with(
        &self,
        level: SimdLevel,
        packet: &RayPacket,
    ) -> [Option<TriangleHit>; LANES] {
        let hits: PacketHits = packet::closest(level, &self.bvh.nodes, &self.triangles, packet);
        std::array::from_fn(|l| self.hit_record(hits.slot[l], hits.t[l], hits.b1[l], hits.b2[l]))
    }

    /// Bit `l` set when lane `l` of `packet` is active and nothing blocks its segment: the same
    /// answers as [`MeshBvh::unoccluded`] on each lane's ray. Uses [`SimdLevel::selected`].
    pub fn unoccluded_packet(&self, packet: &RayPacket) -> u32 {
        self.unoccluded_packet_with(SimdLevel::selected(), packet)
    }

    /// [`MeshBvh::unoccluded_packet`] with an explicit SIMD level.
    pub fn unoccluded_packet_with(&self, level: SimdLevel, packet: &RayPacket) -> u32 {
        packet::unoccluded(level, &self.bvh.nodes, &self.triangles, packet)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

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

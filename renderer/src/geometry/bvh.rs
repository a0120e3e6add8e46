//! Ray queries against a triangle mesh through an obvhs BVH2.
//!
//! Triangles are stored once more in the BVH's leaf order (so a leaf's primitives are
//! contiguous in memory), as a corner and two edges in `f32`, ready for the Möller–Trumbore test.

use std::mem::MaybeUninit;
use std::time::Duration;

use glam::{DVec3, Vec3A, Vec3Swizzles};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::triangle::Triangle;

use super::mesh::TriMesh;
use super::packet::{self, LANES, PacketHits, RayPacket, SimdLevel, TraceMode, trace_mode};
use super::wide::WideBvh;

/// A triangle as the intersection tests read it: a corner and the two edges from it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PreparedTriangle {
    pub(crate) v0: Vec3A,
    pub(crate) e1: Vec3A,
    pub(crate) e2: Vec3A,
}

/// Relative margin on a ray's current `t_max` when culling boxes: a box is entered when its
/// entry distance is at most `t_max · CULL_MARGIN`. Rounding in the slab test and in
/// Möller–Trumbore can put a box's computed entry a few ulps beyond a hit inside it; without
/// the margin, whether that box is culled would depend on which hit at (nearly) the same
/// distance was found first, i.e. on the visiting order, and the packet and single-ray paths
/// (which visit in different orders) could disagree.
pub(crate) const CULL_MARGIN: f32 = 1.0 + 1.0 / 4096.0;

/// Marks "no hit yet" in a slot field.
pub(crate) const NO_SLOT: u32 = u32::MAX;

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

/// The best hit found so far along one ray.
#[derive(Clone, Copy)]
pub(crate) struct Best {
    pub(crate) t: f32,
    pub(crate) slot: u32,
    pub(crate) b1: f32,
    pub(crate) b2: f32,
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

    /// The hit record for the triangle in leaf slot `slot`.
    #[inline]
    fn hit_record(&self, slot: u32, t: f32, b1: f32, b2: f32) -> TriangleHit {
        let tri = &self.triangles[slot as usize];
        TriangleHit {
            t,
            face: self.face_of[slot as usize],
            b1,
            b2,
            position: tri.v0 + b1 * tri.e1 + b2 * tri.e2,
        }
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
        (best.slot != NO_SLOT).then(|| self.hit_record(best.slot, best.t, best.b1, best.b2))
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
        let mut best = Best {
            t: tmax,
            slot: NO_SLOT,
            b1: 0.0,
            b2: 0.0,
        };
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
        (best.slot != NO_SLOT).then(|| self.hit_record(best.slot, best.t, best.b1, best.b2))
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
        let mut best = Best {
            t: tmax,
            slot: NO_SLOT,
            b1: 0.0,
            b2: 0.0,
        };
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
        std::array::from_fn(|l| {
            (hits.slot[l] != NO_SLOT)
                .then(|| self.hit_record(hits.slot[l], hits.t[l], hits.b1[l], hits.b2[l]))
        })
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

/// Converts a point to the BVH's precision.
#[inline]
pub fn to_f32(v: DVec3) -> Vec3A {
    Vec3A::new(v.x as f32, v.y as f32, v.z as f32)
}

/// `1/x`, kept finite for (near-)zero components (as obvhs does), so slab tests never meet
/// `0 · ∞`.
#[inline(always)]
pub(crate) fn safe_inverse(x: f32) -> f32 {
    if x.abs() <= f32::EPSILON {
        x.signum() / f32::EPSILON
    } else {
        1.0 / x
    }
}

/// One ray as the scalar traversal reads it.
pub(crate) struct ScalarRay {
    pub(crate) origin: Vec3A,
    pub(crate) dir: Vec3A,
    pub(crate) inv: Vec3A,
    pub(crate) tmin: f32,
}

impl ScalarRay {
    #[inline(always)]
    pub(crate) fn new(origin: Vec3A, dir: Vec3A, tmin: f32) -> ScalarRay {
        ScalarRay {
            origin,
            dir,
            inv: Vec3A::new(
                safe_inverse(dir.x),
                safe_inverse(dir.y),
                safe_inverse(dir.z),
            ),
            tmin,
        }
    }
}

/// Slab test: whether the ray enters the box at or before `limit` (and the box is not behind
/// it), and the entry distance. The packet kernels compute the same expressions per lane.
#[inline(always)]
fn box_test(node: &Bvh2Node, ray: &ScalarRay, limit: f32) -> (bool, f32) {
    let b = node.aabb();
    let t1 = (b.min - ray.origin) * ray.inv;
    let t2 = (b.max - ray.origin) * ray.inv;
    let tnear = t1.min(t2).max_element();
    let tfar = t1.max(t2).min_element();
    (tfar >= tnear && tfar >= 0.0 && tnear <= limit, tnear)
}

/// Whether a hit at `t` in leaf slot `slot` replaces the best so far (`best_slot` is
/// [`NO_SLOT`] while there is none, `best_t` then being the query's `tmax`): nearer wins, and
/// of equally near hits the lower slot.
#[inline(always)]
pub(crate) fn replaces(t: f32, slot: u32, best_t: f32, best_slot: u32) -> bool {
    t < best_t || (t == best_t && best_slot != NO_SLOT && slot < best_slot)
}

/// A traversal stack: a fixed array (left uninitialised: it is written before it is read),
/// spilling to the heap only for unusually deep trees.
pub(crate) struct Stack<T: Copy> {
    items: [MaybeUninit<T>; 64],
    len: usize,
    spill: Vec<T>,
}

impl<T: Copy> Stack<T> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Stack {
            items: [const { MaybeUninit::uninit() }; 64],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, v: T) {
        if self.len < self.items.len() {
            self.items[self.len].write(v);
        } else {
            self.spill.push(v);
        }
        self.len += 1;
    }

    #[inline(always)]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        if self.len < self.items.len() {
            // SAFETY: slots below `len` (at most the array's length) were written by `push`.
            Some(unsafe { self.items[self.len].assume_init() })
        } else {
            self.spill.pop()
        }
    }
}

/// Depth-first traversal, nearer child first. `leaf` tests a leaf's triangles, may lower
/// `best.t` (which culls by `best.t · CULL_MARGIN`), and returns false to stop.
#[inline(always)]
fn traverse(
    nodes: &[Bvh2Node],
    ray: &ScalarRay,
    best: &mut Best,
    mut leaf: impl FnMut(&Bvh2Node, &mut Best) -> bool,
) {
    let Some(root) = nodes.first() else {
        return;
    };
    if !box_test(root, ray, best.t * CULL_MARGIN).0 {
        return;
    }
    if root.is_leaf() {
        leaf(root, best);
        return;
    }
    let mut stack: Stack<(u32, f32)> = Stack::new();
    let mut current = root.first_index as usize;
    loop {
        let limit = best.t * CULL_MARGIN;
        let (a, b) = (&nodes[current], &nodes[current + 1]);
        let (hit_a, ta) = box_test(a, ray, limit);
        let (hit_b, tb) = box_test(b, ray, limit);
        // Nearer entered child first; misses sort last.
        let key_a = if hit_a { ta } else { f32::INFINITY };
        let key_b = if hit_b { tb } else { f32::INFINITY };
        let swap = key_b < key_a;
        let (near, far) = if swap { (b, a) } else { (a, b) };
        let (hit_near, hit_far) = if swap { (hit_b, hit_a) } else { (hit_a, hit_b) };
        let t_far = if swap { ta } else { tb };
        let mut next = None;
        if hit_near {
            if near.is_leaf() {
                if !leaf(near, best) {
                    return;
                }
            } else {
                next = Some(near.first_index as usize);
            }
        }
        if hit_far && t_far <= best.t * CULL_MARGIN {
            if far.is_leaf() {
                if !leaf(far, best) {
                    return;
                }
            } else if next.is_none() {
                next = Some(far.first_index as usize);
            } else {
                stack.push((far.first_index, t_far));
            }
        }
        current = match next {
            Some(n) => n,
            None => loop {
                match stack.pop() {
                    None => return,
                    Some((n, t)) if t <= best.t * CULL_MARGIN => break n as usize,
                    Some(_) => {}
                }
            },
        };
    }
}

/// `a × b` as `(a.zxy·b − a·b.zxy).zxy`: each component one subtraction of two products
/// (`a.y·b.z − a.z·b.y`, …), never fused, the values the packet kernels compute per lane.
#[inline(always)]
fn cross(a: Vec3A, b: Vec3A) -> Vec3A {
    (a.zxy() * b - a * b.zxy()).zxy()
}

/// `a · b` as `(x + y) + z` of the products, never fused.
#[inline(always)]
fn dot(a: Vec3A, b: Vec3A) -> f32 {
    let m = a * b;
    m.x + m.y + m.z
}

/// Möller–Trumbore, two-sided; returns `(t, b1, b2)` for `t > tmin` (the caller compares with
/// its `t_max`). The packet kernels evaluate the same expressions and predicates per lane.
#[inline(always)]
pub(crate) fn intersect(tri: &PreparedTriangle, ray: &ScalarRay) -> Option<(f32, f32, f32)> {
    let p = cross(ray.dir, tri.e2);
    let det = dot(tri.e1, p);
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = ray.origin - tri.v0;
    let b1 = dot(s, p) * inv_det;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = cross(s, tri.e1);
    let b2 = dot(ray.dir, q) * inv_det;
    if !(b2 >= 0.0 && b1 + b2 <= 1.0) {
        return None;
    }
    let t = dot(tri.e2, q) * inv_det;
    (t > ray.tmin).then_some((t, b1, b2))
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

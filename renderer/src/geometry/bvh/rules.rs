//! The rules every traversal of a mesh BVH shares, single ray, packet or wide: the prepared
//! triangle and the scalar ray they read, the slab test, the culling margin, the tie rule
//! between equally near hits, and the scalar Möller–Trumbore test. The lane kernels
//! (the `lanes` module) evaluate these same expressions lane by lane, so every path answers bit
//! for bit what the binary single-ray traversal answers.

use glam::{DVec3, Vec3A, Vec3Swizzles};
use obvhs::bvh2::node::Bvh2Node;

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

/// The best hit found so far along one ray.
#[derive(Clone, Copy)]
pub(crate) struct Best {
    pub(crate) t: f32,
    pub(crate) slot: u32,
    pub(crate) b1: f32,
    pub(crate) b2: f32,
}

impl Best {
    /// No hit yet; hits beyond `tmax` are culled.
    #[inline]
    pub(crate) fn none(tmax: f32) -> Best {
        Best {
            t: tmax,
            slot: NO_SLOT,
            b1: 0.0,
            b2: 0.0,
        }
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
pub(crate) fn box_test(node: &Bvh2Node, ray: &ScalarRay, limit: f32) -> (bool, f32) {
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

/// `a × b` as `(a.zxy·b − a·b.zxy).zxy`: each component one subtraction of two products
/// (`a.y·b.z − a.z·b.y`, …), never fused, the values the packet kernels compute per lane.
#[inline(always)]
pub(crate) fn cross(a: Vec3A, b: Vec3A) -> Vec3A {
    (a.zxy() * b - a * b.zxy()).zxy()
}

/// `a · b` as `(x + y) + z` of the products, never fused.
#[inline(always)]
pub(crate) fn dot(a: Vec3A, b: Vec3A) -> f32 {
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

//! Packets of [`LANES`] rays traced together through a mesh BVH (obvhs' BVH2 node array).
//!
//! Camera rays of a pixel or a tile row, and shadow rays toward a delta (or small-disc) Sun,
//! are nearly parallel and start close together: they visit nearly the same nodes. A packet
//! keeps its rays in SoA form (`x[8]`, `y[8]`, …) and walks the tree once for all of them:
//!
//! - at each inner node both children's boxes are slab-tested for all lanes at once
//!   (`t = (b − o) · d⁻¹` per axis, entry `max(min(t₁, t₂))`, exit `min(max(t₁, t₂))`), and a
//!   child is entered with the mask of lanes that pass, `exit ≥ entry`, `exit ≥ 0` and
//!   `entry ≤ t_max · CULL_MARGIN` (each lane with its own current `t_max`);
//! - the child most lanes reach first is visited first; the other is pushed with its mask;
//! - in a leaf every triangle is tested (Möller–Trumbore) for all lanes of the leaf's mask at
//!   once; a lane's best hit is replaced by a nearer one, or an equally near one in a lower
//!   leaf slot;
//! - occlusion queries retire lanes as they find a blocker and stop when none is left.
//!
//! Each lane evaluates exactly the expressions of the single-ray path in
//! [`super::rules`] (the same operations in the same order, no fused multiply–add on either),
//! and both paths apply the same culling and tie rules, under which the closest hit is the
//! least `(t, slot)` whatever the visiting order: a packet answers, bit for bit, what its lanes
//! would answer one by one.
//!
//! The SIMD width is chosen at run time: AVX2 (one 8-lane register), SSE4.1 (two 4-lane
//! registers) or portable scalar code, the best the CPU has unless the environment variable
//! `SHAPECUBE_SIMD` says otherwise (read once; see [`TraceMode::parse`]), or
//! [`set_trace_mode`] is called. Non-x86 targets use the portable code.

use glam::Vec3A;
use obvhs::bvh2::node::Bvh2Node;

pub use super::lanes::LANES;
use super::lanes::{Lanes, Portable, lanes_of, moller_trumbore, splat3};
pub use super::mode::{SIMD_ENV, SimdLevel, TraceMode, set_trace_mode, trace_mode};
use super::rules::{CULL_MARGIN, NO_SLOT, PreparedTriangle};
use super::stack::Stack;

/// A packet of up to [`LANES`] rays in SoA form; lanes not set are inactive.
#[derive(Clone, Copy, Debug)]
pub struct RayPacket {
    origin: [[f32; LANES]; 3],
    dir: [[f32; LANES]; 3],
    tmin: [f32; LANES],
    tmax: [f32; LANES],
    pub(super) active: u32,
}

impl Default for RayPacket {
    fn default() -> Self {
        RayPacket {
            origin: [[0.0; LANES]; 3],
            // Inactive lanes get a harmless direction (finite inverse) and an empty interval.
            dir: [[0.0; LANES], [0.0; LANES], [1.0; LANES]],
            tmin: [0.0; LANES],
            tmax: [0.0; LANES],
            active: 0,
        }
    }
}

impl RayPacket {
    /// A packet with every lane inactive.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets lane `lane` to the ray `origin + t·dir`, `tmin < t < tmax`, and activates it.
    #[inline]
    pub fn set(&mut self, lane: usize, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) {
        for k in 0..3 {
            self.origin[k][lane] = origin[k];
            self.dir[k][lane] = dir[k];
        }
        self.tmin[lane] = tmin;
        self.tmax[lane] = tmax;
        self.active |= 1 << lane;
    }

    /// Bit `l` set when lane `l` holds a ray.
    pub fn active(&self) -> u32 {
        self.active
    }

    /// Lane `lane`'s ray: origin, direction, `tmin`, `tmax` (meaningless when inactive).
    pub fn ray(&self, lane: usize) -> (Vec3A, Vec3A, f32, f32) {
        (
            Vec3A::new(
                self.origin[0][lane],
                self.origin[1][lane],
                self.origin[2][lane],
            ),
            Vec3A::new(self.dir[0][lane], self.dir[1][lane], self.dir[2][lane]),
            self.tmin[lane],
            self.tmax[lane],
        )
    }
}

/// Per-lane closest hits in leaf-slot terms (`slot` is [`NO_SLOT`] for no hit).
pub(crate) struct PacketHits {
    pub(crate) t: [f32; LANES],
    pub(crate) b1: [f32; LANES],
    pub(crate) b2: [f32; LANES],
    pub(crate) slot: [u32; LANES],
}

/// Closest hits of a packet's active lanes.
pub(crate) fn closest(
    level: SimdLevel,
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> PacketHits {
    match level.usable() {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has AVX2.
        SimdLevel::Avx2 => unsafe { x86::closest_avx(nodes, tris, p) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has SSE4.1.
        SimdLevel::Sse41 => unsafe { x86::closest_sse41(nodes, tris, p) },
        _ => closest_kernel::<Portable>(nodes, tris, p),
    }
}

/// Bit `l` set when lane `l` is active and unoccluded.
pub(crate) fn unoccluded(
    level: SimdLevel,
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> u32 {
    match level.usable() {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has AVX2.
        SimdLevel::Avx2 => unsafe { x86::unoccluded_avx(nodes, tris, p) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has SSE4.1.
        SimdLevel::Sse41 => unsafe { x86::unoccluded_sse41(nodes, tris, p) },
        _ => unoccluded_kernel::<Portable>(nodes, tris, p),
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod x86 {
    //! The packet kernels compiled for SSE4.1 and AVX2 (the lane methods inline into them).

    use obvhs::bvh2::node::Bvh2Node;

    use crate::geometry::bvh::lanes::x86::{Avx, Sse41};
    use crate::geometry::bvh::packet::{PacketHits, RayPacket, closest_kernel, unoccluded_kernel};
    use crate::geometry::bvh::rules::PreparedTriangle;

    #[target_feature(enable = "avx2")]
    pub(super) fn closest_avx(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> PacketHits {
        closest_kernel::<Avx>(nodes, tris, p)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn unoccluded_avx(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> u32 {
        unoccluded_kernel::<Avx>(nodes, tris, p)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn closest_sse41(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> PacketHits {
        closest_kernel::<Sse41>(nodes, tris, p)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn unoccluded_sse41(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> u32 {
        unoccluded_kernel::<Sse41>(nodes, tris, p)
    }
}

/// A packet's rays as lane vectors.
struct Rays<V> {
    o: [V; 3],
    d: [V; 3],
    inv: [V; 3],
    tmin: V,
    /// Per axis, the index (into a box read as `[min.x, min.y, min.z, _, max.x, …]`) of the
    /// plane every active lane meets first: `min` for a positive direction, `max` for a
    /// negative one. Used only when all active lanes agree on the signs ([`ordered`]).
    near: [usize; 3],
    /// The first active lane's origin; all lanes' when [`shared_origin`] says so.
    o0: [f32; 3],
}

/// True when every active lane starts at the same point (camera packets): the slab test then
/// subtracts the origin from each plane once, in scalar, the same value every lane would get
/// (up to the sign of a zero, which no comparison sees).
#[inline(always)]
fn shared_origin<V: Lanes>(r: &Rays<V>, active: u32) -> bool {
    let same = r.o[0]
        .eq(V::splat(r.o0[0]))
        .and(r.o[1].eq(V::splat(r.o0[1])))
        .and(r.o[2].eq(V::splat(r.o0[2])));
    same.bits() & active == active
}

/// True when, on every axis, the active lanes' directions (their inverses) have one sign.
/// The slab test can then take each lane's entry and exit planes from that sign instead of
/// `min`/`max` of the two: the values are identical (rounding is monotonic, so
/// `(min − o)·d⁻¹ ≤ (max − o)·d⁻¹` for `d⁻¹ > 0`), with a third fewer operations.
#[inline(always)]
fn ordered<V: Lanes>(r: &Rays<V>, active: u32) -> bool {
    let zero = V::splat(0.0);
    let (nx, ny, nz) = (
        r.inv[0].lt(zero).bits() & active,
        r.inv[1].lt(zero).bits() & active,
        r.inv[2].lt(zero).bits() & active,
    );
    (nx == 0 || nx == active) && (ny == 0 || ny == active) && (nz == 0 || nz == active)
}

#[inline(always)]
fn rays<V: Lanes>(p: &RayPacket) -> Rays<V> {
    let first = p.active.trailing_zeros().min(LANES as u32 - 1) as usize;
    let d = [V::load(&p.dir[0]), V::load(&p.dir[1]), V::load(&p.dir[2])];
    Rays {
        o: [
            V::load(&p.origin[0]),
            V::load(&p.origin[1]),
            V::load(&p.origin[2]),
        ],
        d,
        inv: [
            d[0].safe_inverse(),
            d[1].safe_inverse(),
            d[2].safe_inverse(),
        ],
        tmin: V::load(&p.tmin),
        near: std::array::from_fn(|k| {
            if p.dir[k][first].is_sign_negative() {
                4 + k
            } else {
                k
            }
        }),
        o0: std::array::from_fn(|k| p.origin[k][first]),
    }
}

/// The slab test of [`super::rules`]' single-ray path, per lane: the entry distances and the
/// bits of the lanes that enter the box at or before their `limit`. `ORDERED`: see
/// [`ordered`].
#[inline(always)]
fn box_test<V: Lanes, const ORDERED: bool, const SHARED: bool>(
    node: &Bvh2Node,
    r: &Rays<V>,
    limit: V,
) -> (V, u32) {
    let b = node.aabb();
    if ORDERED {
        // SAFETY: `Aabb` is `repr(C)` of two 16-byte `Vec3A` (x, y, z, then padding), so
        // indices 0–2 are `min.x..z` and 4–6 `max.x..z`; `near` holds only those.
        // (No closures here: they would be compiled without the kernel's target features.)
        let f = (b as *const obvhs::aabb::Aabb).cast::<f32>();
        let [nx, ny, nz] = r.near;
        let (pnx, pny, pnz, pfx, pfy, pfz) = unsafe {
            (
                *f.add(nx),
                *f.add(ny),
                *f.add(nz),
                *f.add(nx ^ 4),
                *f.add(ny ^ 4),
                *f.add(nz ^ 4),
            )
        };
        let (tn, tf) = if SHARED {
            let [ox, oy, oz] = r.o0;
            (
                [
                    V::splat(pnx - ox).mul(r.inv[0]),
                    V::splat(pny - oy).mul(r.inv[1]),
                    V::splat(pnz - oz).mul(r.inv[2]),
                ],
                [
                    V::splat(pfx - ox).mul(r.inv[0]),
                    V::splat(pfy - oy).mul(r.inv[1]),
                    V::splat(pfz - oz).mul(r.inv[2]),
                ],
            )
        } else {
            (
                [
                    V::splat(pnx).sub(r.o[0]).mul(r.inv[0]),
                    V::splat(pny).sub(r.o[1]).mul(r.inv[1]),
                    V::splat(pnz).sub(r.o[2]).mul(r.inv[2]),
                ],
                [
                    V::splat(pfx).sub(r.o[0]).mul(r.inv[0]),
                    V::splat(pfy).sub(r.o[1]).mul(r.inv[1]),
                    V::splat(pfz).sub(r.o[2]).mul(r.inv[2]),
                ],
            )
        };
        let tnear = tn[0].max(tn[1]).max(tn[2]);
        let tfar = tf[0].min(tf[1]).min(tf[2]);
        let hit = tfar
            .ge(tnear)
            .and(tfar.ge(V::splat(0.0)))
            .and(tnear.le(limit));
        return (tnear, hit.bits());
    }
    let t1x = V::splat(b.min.x).sub(r.o[0]).mul(r.inv[0]);
    let t1y = V::splat(b.min.y).sub(r.o[1]).mul(r.inv[1]);
    let t1z = V::splat(b.min.z).sub(r.o[2]).mul(r.inv[2]);
    let t2x = V::splat(b.max.x).sub(r.o[0]).mul(r.inv[0]);
    let t2y = V::splat(b.max.y).sub(r.o[1]).mul(r.inv[1]);
    let t2z = V::splat(b.max.z).sub(r.o[2]).mul(r.inv[2]);
    let tnear = t1x.min(t2x).max(t1y.min(t2y)).max(t1z.min(t2z));
    let tfar = t1x.max(t2x).min(t1y.max(t2y)).min(t1z.max(t2z));
    let hit = tfar
        .ge(tnear)
        .and(tfar.ge(V::splat(0.0)))
        .and(tnear.le(limit));
    (tnear, hit.bits())
}

/// Möller–Trumbore of [`super::rules`] per lane: `(t, b1, b2, valid)`, `valid` meaning a hit
/// with `t > tmin` (the caller compares with its `t_max`).
#[inline(always)]
fn intersect<V: Lanes>(tri: &PreparedTriangle, r: &Rays<V>) -> (V, V, V, V) {
    let (v0, e1, e2) = (
        splat3::<V>(tri.v0),
        splat3::<V>(tri.e1),
        splat3::<V>(tri.e2),
    );
    moller_trumbore(v0, e1, e2, &r.o, &r.d, r.tmin)
}

/// What a traversal asks of its query.
trait Query<V> {
    /// Per-lane culling distance.
    fn limit(&self) -> V;
    /// Lanes that still want nodes.
    fn live(&self) -> u32;
    /// Tests a leaf's triangles for the lanes in `mask`; false stops the traversal.
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool;
}

/// Depth-first masked traversal, the child most lanes enter first visited first.
#[inline(always)]
fn traverse<V: Lanes, Q: Query<V>, const ORDERED: bool, const SHARED: bool>(
    nodes: &[Bvh2Node],
    r: &Rays<V>,
    q: &mut Q,
) {
    let Some(root) = nodes.first() else {
        return;
    };
    let mask = box_test::<V, ORDERED, SHARED>(root, r, q.limit()).1 & q.live();
    if mask == 0 {
        return;
    }
    if root.is_leaf() {
        q.leaf(root, mask);
        return;
    }
    let mut stack: Stack<(u32, u32)> = Stack::new();
    let (mut current, mut mask) = (root.first_index as usize, mask);
    loop {
        let limit = q.limit();
        let (a, b) = (&nodes[current], &nodes[current + 1]);
        let (ta, ma) = box_test::<V, ORDERED, SHARED>(a, r, limit);
        let (tb, mb) = box_test::<V, ORDERED, SHARED>(b, r, limit);
        let (ma, mb) = (ma & mask, mb & mask);
        let both = ma & mb;
        // The child most lanes enter first, first (b when a is entered by none).
        let closer = tb.lt(ta).bits() & both;
        let b_first = (2 * closer.count_ones() > both.count_ones()) | (ma == 0);
        let ((near, m_near), (far, m_far, t_far)) = if b_first {
            ((b, mb), (a, ma, ta))
        } else {
            ((a, ma), (b, mb, tb))
        };
        let mut next = None;
        let mut m_far = m_far;
        if m_near != 0 {
            if near.is_leaf() {
                if !q.leaf(near, m_near) {
                    return;
                }
                // The leaf may have lowered some lanes' limits (or retired lanes).
                m_far &= t_far.le(q.limit()).bits() & q.live();
            } else {
                next = Some((near.first_index, m_near));
            }
        }
        if m_far != 0 {
            if far.is_leaf() {
                if !q.leaf(far, m_far) {
                    return;
                }
            } else if next.is_none() {
                next = Some((far.first_index, m_far));
            } else {
                stack.push((far.first_index, m_far));
            }
        }
        let (n, m) = match next {
            Some(x) => x,
            None => loop {
                let Some((n, m)) = stack.pop() else {
                    return;
                };
                let m = m & q.live();
                if m != 0 {
                    break (n, m);
                }
            },
        };
        current = n as usize;
        mask = m;
    }
}

/// Traverses with the slab test specialised for the packet (see [`ordered`],
/// [`shared_origin`]).
#[inline(always)]
fn dispatch<V: Lanes, Q: Query<V>>(nodes: &[Bvh2Node], r: &Rays<V>, q: &mut Q) {
    let active = q.live();
    match (ordered(r, active), shared_origin(r, active)) {
        (true, true) => traverse::<V, Q, true, true>(nodes, r, q),
        (true, false) => traverse::<V, Q, true, false>(nodes, r, q),
        _ => traverse::<V, Q, false, false>(nodes, r, q),
    }
}

/// Closest-hit query state.
struct Closest<'a, V> {
    tris: &'a [PreparedTriangle],
    rays: &'a Rays<V>,
    active: u32,
    best_t: V,
    b1: V,
    b2: V,
    limit: V,
    slot: [u32; LANES],
}

impl<V: Lanes> Query<V> for Closest<'_, V> {
    #[inline(always)]
    fn limit(&self) -> V {
        self.limit
    }

    #[inline(always)]
    fn live(&self) -> u32 {
        self.active
    }

    #[inline(always)]
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool {
        for slot in node.first_index..node.first_index + node.prim_count {
            let (t, b1, b2, valid) = intersect(&self.tris[slot as usize], self.rays);
            let mut take = valid.and(t.lt(self.best_t)).bits() & mask;
            let ties = valid.and(t.eq(self.best_t)).bits() & mask;
            for l in lanes_of(ties) {
                // `bvh::replaces`: an equally near hit in a lower slot than an existing one.
                if self.slot[l] != NO_SLOT && slot < self.slot[l] {
                    take |= 1 << l;
                }
            }
            if take != 0 {
                let m = V::from_bits(take);
                self.best_t = V::select(m, t, self.best_t);
                self.b1 = V::select(m, b1, self.b1);
                self.b2 = V::select(m, b2, self.b2);
                self.limit = self.best_t.mul(V::splat(CULL_MARGIN));
                for l in lanes_of(take) {
                    self.slot[l] = slot;
                }
            }
        }
        true
    }
}

#[inline(always)]
fn closest_kernel<V: Lanes>(
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> PacketHits {
    let rays = rays::<V>(p);
    let best_t = V::load(&p.tmax);
    let mut q = Closest {
        tris,
        rays: &rays,
        active: p.active & ((1 << LANES) - 1),
        best_t,
        b1: V::splat(0.0),
        b2: V::splat(0.0),
        limit: best_t.mul(V::splat(CULL_MARGIN)),
        slot: [NO_SLOT; LANES],
    };
    if q.active != 0 {
        dispatch(nodes, &rays, &mut q);
    }
    let mut out = PacketHits {
        t: [0.0; LANES],
        b1: [0.0; LANES],
        b2: [0.0; LANES],
        slot: q.slot,
    };
    q.best_t.store(&mut out.t);
    q.b1.store(&mut out.b1);
    q.b2.store(&mut out.b2);
    out
}

/// Occlusion query state.
struct Occlusion<'a, V> {
    tris: &'a [PreparedTriangle],
    rays: &'a Rays<V>,
    active: u32,
    blocked: u32,
    tmax: V,
    limit: V,
}

impl<V: Lanes> Query<V> for Occlusion<'_, V> {
    #[inline(always)]
    fn limit(&self) -> V {
        self.limit
    }

    #[inline(always)]
    fn live(&self) -> u32 {
        self.active & !self.blocked
    }

    #[inline(always)]
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool {
        let mut mask = mask & !self.blocked;
        for slot in node.first_index..node.first_index + node.prim_count {
            let (t, _, _, valid) = intersect(&self.tris[slot as usize], self.rays);
            let hit = valid.and(t.lt(self.tmax)).bits() & mask;
            if hit != 0 {
                self.blocked |= hit;
                mask &= !hit;
                if mask == 0 {
                    break;
                }
            }
        }
        self.live() != 0
    }
}

#[inline(always)]
fn unoccluded_kernel<V: Lanes>(
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> u32 {
    let rays = rays::<V>(p);
    let tmax = V::load(&p.tmax);
    let mut q = Occlusion {
        tris,
        rays: &rays,
        active: p.active & ((1 << LANES) - 1),
        blocked: 0,
        tmax,
        limit: tmax.mul(V::splat(CULL_MARGIN)),
    };
    if q.active != 0 {
        dispatch(nodes, &rays, &mut q);
    }
    q.active & !q.blocked
}

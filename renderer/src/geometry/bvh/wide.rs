//! An 8-wide BVH for single rays, collapsed from obvhs' BVH2: the tree every single-ray
//! query of a mesh goes through in packet mode (bounce rays and their shadow rays, which
//! scatter; camera rays and their Sun shadow rays go as packets through the binary tree).
//!
//! A packet pays for every lane at every node the union of its lanes visits; rays leaving a
//! surface in random directions share only the first few nodes, so one ray at a time is the
//! better unit for them. A binary tree then tests two boxes per step and pushes one; here a
//! node holds up to [`WIDTH`] children, whose boxes are slab-tested together in one SIMD
//! register (the ray splatted across the lanes, a child per lane), and the children entered
//! are visited nearest first, leaves before inner nodes: fewer steps, fewer unpredictable
//! branches, and the triangles of a leaf tested together too (rates in the README, "Speed").
//!
//! The children are the binary tree's own nodes (a node is opened into its two children,
//! largest box first, until there are [`WIDTH`]), with their exact boxes; a subtree of at most
//! [`WIDTH`] triangles is a leaf, its triangles in one pack tested in one register,
//! each lane only where the slab test passes its own binary leaf's box. So a triangle is tested
//! exactly when the binary tree would test it: a box's slab interval contains that of every box
//! inside it (rounding is monotonic), so a leaf that passes has ancestors that pass. The rest is
//! the binary tree's too: the same slab-test values ([`super::rules`]' expressions, each axis'
//! entry plane chosen by the direction's sign), its `t_max · CULL_MARGIN` culling, the same
//! triangles in the same slots, the same Möller–Trumbore per lane and the same tie rule. The
//! closest hit is the least `(t, slot)` whatever the visiting order, so the answers are those
//! of the binary tree's single-ray traversal, bit for bit (tested below on rays of every kind,
//! and through whole renders in `tests/packets.rs`, whose single-ray mode is the binary tree).

use obvhs::bvh2::node::Bvh2Node;

use super::lanes::{Lanes, Portable, moller_trumbore};
use super::mode::SimdLevel;
use super::rules::{Best, CULL_MARGIN, NO_SLOT, PreparedTriangle, ScalarRay, replaces};
use super::stack::Stack;

/// Children per node: one per lane of the packet kernels' registers.
pub const WIDTH: usize = super::lanes::LANES;

/// One node: its children's boxes in SoA form (a lane each) and what each child is.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WideNode {
    /// Per axis, the children's box minima.
    pub(super) min: [[f32; WIDTH]; 3],
    /// Per axis, the children's box maxima.
    pub(super) max: [[f32; WIDTH]; 3],
    /// An inner child's node index, or a leaf child's first [`TrianglePack`].
    pub(super) child: [u32; WIDTH],
    /// A leaf child's number of packs; 0 for an inner child.
    pub(super) count: [u32; WIDTH],
    /// Bit `i` set when child `i` exists.
    pub(super) present: u32,
    /// Bit `i` set when child `i` is a leaf.
    pub(super) leaves: u32,
}

impl WideNode {
    fn empty() -> WideNode {
        WideNode {
            min: [[f32::INFINITY; WIDTH]; 3],
            max: [[f32::NEG_INFINITY; WIDTH]; 3],
            child: [0; WIDTH],
            count: [0; WIDTH],
            present: 0,
            leaves: 0,
        }
    }
}

/// Up to [`WIDTH`] triangles of one leaf in SoA form (a lane each), tested against a ray
/// together: the triangles of [`super::rules::PreparedTriangle`] with their leaf slots and the
/// boxes of the binary leaves they come from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrianglePack {
    /// Per axis, the lane's binary leaf's box minimum.
    pub(super) min: [[f32; WIDTH]; 3],
    /// Per axis, the lane's binary leaf's box maximum.
    pub(super) max: [[f32; WIDTH]; 3],
    v0: [[f32; WIDTH]; 3],
    e1: [[f32; WIDTH]; 3],
    e2: [[f32; WIDTH]; 3],
    pub(super) slot: [u32; WIDTH],
    /// Bit `i` set when lane `i` holds a triangle.
    pub(super) present: u32,
}

/// The collapsed tree: node 0 is the root.
#[derive(Clone, Debug, Default)]
pub(crate) struct WideBvh {
    pub(super) nodes: Vec<WideNode>,
    pub(super) packs: Vec<TrianglePack>,
}

impl WideBvh {
    /// Collapses a BVH2 (obvhs' node array, children of an inner node at `first_index` and
    /// `first_index + 1`, leaves' triangles at `first_index..first_index + prim_count`).
    pub(crate) fn from_bvh2(nodes: &[Bvh2Node], tris: &[PreparedTriangle]) -> WideBvh {
        let mut wide = WideBvh::default();
        if let Some(root) = nodes.first()
            && (root.is_leaf() || nodes.len() >= 3)
        {
            let sizes = subtree_sizes(nodes);
            if root.is_leaf() || sizes[0] as usize <= WIDTH {
                let mut node = WideNode::empty();
                let (first, count) = wide.add_packs(nodes, tris, 0);
                set_child(&mut node, 0, root, first, count);
                wide.nodes.push(node);
            } else {
                wide.collapse(nodes, tris, &sizes, 0);
            }
        }
        wide
    }

    /// Packs the triangles of the BVH2 subtree at `index` (leaf order), [`WIDTH`] a pack;
    /// returns the first pack's index and the number of packs.
    fn add_packs(
        &mut self,
        bvh2: &[Bvh2Node],
        tris: &[PreparedTriangle],
        index: usize,
    ) -> (u32, u32) {
        // (slot, index of its binary leaf)
        let mut slots = Vec::new();
        let mut todo = vec![index];
        while let Some(i) = todo.pop() {
            let n = &bvh2[i];
            if n.is_leaf() {
                slots.extend((n.first_index..n.first_index + n.prim_count).map(|s| (s, i)));
            } else {
                todo.push(n.first_index as usize + 1);
                todo.push(n.first_index as usize);
            }
        }
        let first = self.packs.len() as u32;
        for chunk in slots.chunks(WIDTH) {
            let mut pack = TrianglePack {
                // Empty lanes: boxes no ray enters (and `present` excludes them anyway).
                min: [[f32::INFINITY; WIDTH]; 3],
                max: [[f32::NEG_INFINITY; WIDTH]; 3],
                v0: [[0.0; WIDTH]; 3],
                e1: [[0.0; WIDTH]; 3],
                e2: [[0.0; WIDTH]; 3],
                slot: [NO_SLOT; WIDTH],
                present: 0,
            };
            for (lane, &(slot, leaf)) in chunk.iter().enumerate() {
                let t = &tris[slot as usize];
                let b = bvh2[leaf].aabb();
                for axis in 0..3 {
                    pack.min[axis][lane] = b.min[axis];
                    pack.max[axis][lane] = b.max[axis];
                    pack.v0[axis][lane] = t.v0[axis];
                    pack.e1[axis][lane] = t.e1[axis];
                    pack.e2[axis][lane] = t.e2[axis];
                }
                pack.slot[lane] = slot;
                pack.present |= 1 << lane;
            }
            self.packs.push(pack);
        }
        (first, self.packs.len() as u32 - first)
    }

    /// Adds the wide node for the BVH2 inner node `index` (and, recursively, its subtree);
    /// returns its index.
    fn collapse(
        &mut self,
        bvh2: &[Bvh2Node],
        tris: &[PreparedTriangle],
        sizes: &[u32],
        index: usize,
    ) -> u32 {
        let me = self.nodes.len();
        self.nodes.push(WideNode::empty());
        let first = bvh2[index].first_index as usize;
        let mut kids: Vec<usize> = vec![first, first + 1];
        // A subtree of at most WIDTH triangles is one leaf (a pack); open the inner child
        // with the largest box until the node is full.
        let is_leaf = |n: usize| bvh2[n].is_leaf() || sizes[n] as usize <= WIDTH;
        while kids.len() < WIDTH {
            let Some((k, _)) = kids
                .iter()
                .enumerate()
                .filter(|(_, n)| !is_leaf(**n))
                .map(|(k, n)| (k, bvh2[*n].aabb().half_area()))
                .max_by(|a, b| a.1.total_cmp(&b.1))
            else {
                break;
            };
            let opened = bvh2[kids[k]].first_index as usize;
            kids[k] = opened;
            kids.push(opened + 1);
        }
        let mut node = WideNode::empty();
        for (i, &k) in kids.iter().enumerate() {
            let n = &bvh2[k];
            if is_leaf(k) {
                let (first, count) = self.add_packs(bvh2, tris, k);
                set_child(&mut node, i, n, first, count);
            } else {
                let inner = self.collapse(bvh2, tris, sizes, k);
                set_child(&mut node, i, n, inner, 0);
            }
        }
        self.nodes[me] = node;
        me as u32
    }

    /// The closest hit of `ray` with `tmin < t < tmax`, as `(t, slot, b1, b2)` in [`Best`]
    /// (`slot` [`NO_SLOT`] for none), with the kernels of `level`.
    #[inline]
    pub(crate) fn closest(&self, level: SimdLevel, ray: &ScalarRay, tmax: f32) -> Best {
        match level {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            // SAFETY: callers pass a level this CPU supports (`SimdLevel::usable`).
            SimdLevel::Avx2 => unsafe { x86::closest_avx(self, ray, tmax) },
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            // SAFETY: `usable` checked that the CPU has SSE4.1.
            SimdLevel::Sse41 => unsafe { x86::closest_sse41(self, ray, tmax) },
            _ => closest_kernel::<Portable>(self, ray, tmax),
        }
    }

    /// True when no triangle blocks `ray` with `tmin < t < tmax`, with the kernels of `level`.
    #[inline]
    pub(crate) fn unoccluded(&self, level: SimdLevel, ray: &ScalarRay, tmax: f32) -> bool {
        match level {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            // SAFETY: callers pass a level this CPU supports (`SimdLevel::usable`).
            SimdLevel::Avx2 => unsafe { x86::unoccluded_avx(self, ray, tmax) },
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            // SAFETY: `usable` checked that the CPU has SSE4.1.
            SimdLevel::Sse41 => unsafe { x86::unoccluded_sse41(self, ray, tmax) },
            _ => unoccluded_kernel::<Portable>(self, ray, tmax),
        }
    }
}

/// The number of triangles under each BVH2 node.
fn subtree_sizes(bvh2: &[Bvh2Node]) -> Vec<u32> {
    fn size(bvh2: &[Bvh2Node], i: usize, out: &mut [u32]) -> u32 {
        let n = &bvh2[i];
        out[i] = if n.is_leaf() {
            n.prim_count
        } else {
            let f = n.first_index as usize;
            size(bvh2, f, out) + size(bvh2, f + 1, out)
        };
        out[i]
    }
    let mut out = vec![0; bvh2.len()];
    size(bvh2, 0, &mut out);
    out
}

/// Writes child `i` of `node`: the BVH2 node `n`'s box, and `child`/`count` as
/// [`WideNode`] reads them.
fn set_child(node: &mut WideNode, i: usize, n: &Bvh2Node, child: u32, count: u32) {
    let b = n.aabb();
    for axis in 0..3 {
        node.min[axis][i] = b.min[axis];
        node.max[axis][i] = b.max[axis];
    }
    node.child[i] = child;
    node.count[i] = count;
    node.present |= 1 << i;
    if count > 0 {
        node.leaves |= 1 << i;
    }
}

/// The ray splatted across the lanes.
struct Splat<V> {
    /// Per axis, whether the direction's inverse is negative.
    negative: [bool; 3],
    o: [V; 3],
    d: [V; 3],
    inv: [V; 3],
    tmin: V,
}

#[inline(always)]
fn splat<V: Lanes>(ray: &ScalarRay) -> Splat<V> {
    Splat {
        negative: [ray.inv.x < 0.0, ray.inv.y < 0.0, ray.inv.z < 0.0],
        o: [
            V::splat(ray.origin.x),
            V::splat(ray.origin.y),
            V::splat(ray.origin.z),
        ],
        d: [
            V::splat(ray.dir.x),
            V::splat(ray.dir.y),
            V::splat(ray.dir.z),
        ],
        inv: [
            V::splat(ray.inv.x),
            V::splat(ray.inv.y),
            V::splat(ray.inv.z),
        ],
        tmin: V::splat(ray.tmin),
    }
}

/// The slab test of [`super::rules`] for every child of `node` at once: the entry distances and
/// the bits of the children entered at or before `limit`. The ray's direction has one sign per
/// axis, so each axis' entry plane is `min` for a positive direction and `max` for a negative
/// one: the values `min(t₁, t₂)` and `max(t₁, t₂)` would give, as rounding is monotonic.
#[inline(always)]
fn box_test<V: Lanes>(node: &WideNode, r: &Splat<V>, limit: f32) -> (V, u32) {
    let (tnear, hit) = slab_test(&node.min, &node.max, r, limit);
    (tnear, hit & node.present)
}

/// The slab test of a box per lane (`min`, `max` per axis): entry distances and the bits of the
/// lanes entered at or before `limit`.
#[inline(always)]
fn slab_test<V: Lanes>(
    min: &[[f32; WIDTH]; 3],
    max: &[[f32; WIDTH]; 3],
    r: &Splat<V>,
    limit: f32,
) -> (V, u32) {
    let [(nx, fx), (ny, fy), (nz, fz)] = [0, 1, 2].map(|axis| {
        if r.negative[axis] {
            (&max[axis], &min[axis])
        } else {
            (&min[axis], &max[axis])
        }
    });
    let tnx = V::load(nx).sub(r.o[0]).mul(r.inv[0]);
    let tny = V::load(ny).sub(r.o[1]).mul(r.inv[1]);
    let tnz = V::load(nz).sub(r.o[2]).mul(r.inv[2]);
    let tfx = V::load(fx).sub(r.o[0]).mul(r.inv[0]);
    let tfy = V::load(fy).sub(r.o[1]).mul(r.inv[1]);
    let tfz = V::load(fz).sub(r.o[2]).mul(r.inv[2]);
    let tnear = tnx.max(tny).max(tnz);
    let tfar = tfx.min(tfy).min(tfz);
    let hit = tfar
        .ge(tnear)
        .and(tfar.ge(V::splat(0.0)))
        .and(tnear.le(V::splat(limit)));
    (tnear, hit.bits())
}

/// A stack entry: an inner node with its box's entry distance.
#[derive(Clone, Copy)]
struct Entry {
    child: u32,
    t: f32,
}

/// Pushes the entered children of `node` (bits `mask`, entry distances `tnear`), farthest
/// first, so that the nearest is popped first.
#[inline(always)]
fn push_sorted<V: Lanes>(stack: &mut Stack<Entry>, node: &WideNode, tnear: V, mask: u32) {
    let mut t = [0.0f32; WIDTH];
    tnear.store(&mut t);
    let mut entries = [Entry { child: 0, t: 0.0 }; WIDTH];
    let mut n = 0;
    let mut m = mask;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        let e = Entry {
            child: node.child[i],
            t: t[i],
        };
        // Insertion sort, farthest first.
        let mut j = n;
        while j > 0 && entries[j - 1].t < e.t {
            entries[j] = entries[j - 1];
            j -= 1;
        }
        entries[j] = e;
        n += 1;
    }
    for e in &entries[..n] {
        stack.push(*e);
    }
}

#[inline(always)]
fn load3<V: Lanes>(a: &[[f32; WIDTH]; 3]) -> [V; 3] {
    [V::load(&a[0]), V::load(&a[1]), V::load(&a[2])]
}

/// Möller–Trumbore of [`super::rules`] for the ray against every triangle of `pack` whose binary
/// leaf's box the ray enters by `limit` (as the binary tree tests it), the same expressions per
/// lane: `(t, b1, b2)` and the bits of the lanes with a hit at `t > tmin`.
#[inline(always)]
fn intersect_pack<V: Lanes>(pack: &TrianglePack, r: &Splat<V>, limit: f32) -> (V, V, V, u32) {
    let entered = slab_test(&pack.min, &pack.max, r, limit).1 & pack.present;
    if entered == 0 {
        return (V::splat(0.0), V::splat(0.0), V::splat(0.0), 0);
    }
    let (v0, e1, e2) = (load3(&pack.v0), load3(&pack.e1), load3(&pack.e2));
    let (t, b1, b2, valid) = moller_trumbore(v0, e1, e2, &r.o, &r.d, r.tmin);
    (t, b1, b2, valid.bits() & entered)
}

#[inline(always)]
fn closest_kernel<V: Lanes>(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> Best {
    let mut best = Best::none(tmax);
    if bvh.nodes.is_empty() {
        return best;
    }
    let r = splat::<V>(ray);
    let mut stack: Stack<Entry> = Stack::new();
    let mut current = 0u32;
    loop {
        let node = &bvh.nodes[current as usize];
        let (tnear, mut mask) = box_test::<V>(node, &r, best.t * CULL_MARGIN);
        // Leaves first, so that their hits cull the inner children.
        let mut leaves = mask & node.leaves;
        if leaves != 0 {
            while leaves != 0 {
                let i = leaves.trailing_zeros() as usize;
                leaves &= leaves - 1;
                let first = node.child[i] as usize;
                for pack in &bvh.packs[first..first + node.count[i] as usize] {
                    test_pack::<V>(pack, &r, &mut best);
                }
            }
            mask &= tnear.le(V::splat(best.t * CULL_MARGIN)).bits();
        }
        let inner = mask & !node.leaves;
        if inner & (inner.wrapping_sub(1)) == 0 && inner != 0 {
            current = node.child[inner.trailing_zeros() as usize];
            continue;
        }
        if inner != 0 {
            push_sorted(&mut stack, node, tnear, inner);
        }
        // The nearest entry not culled since it was pushed.
        loop {
            let Some(e) = stack.pop() else {
                return best;
            };
            if e.t <= best.t * CULL_MARGIN {
                current = e.child;
                break;
            }
        }
    }
}

/// Tests the ray against the triangles of `pack`, keeping the best hit.
#[inline(always)]
fn test_pack<V: Lanes>(pack: &TrianglePack, r: &Splat<V>, best: &mut Best) {
    let (t, b1, b2, mut valid) = intersect_pack::<V>(pack, r, best.t * CULL_MARGIN);
    if valid == 0 {
        return;
    }
    let (mut ts, mut b1s, mut b2s) = ([0.0; WIDTH], [0.0; WIDTH], [0.0; WIDTH]);
    t.store(&mut ts);
    b1.store(&mut b1s);
    b2.store(&mut b2s);
    while valid != 0 {
        let l = valid.trailing_zeros() as usize;
        valid &= valid - 1;
        let slot = pack.slot[l];
        if replaces(ts[l], slot, best.t, best.slot) {
            *best = Best {
                t: ts[l],
                slot,
                b1: b1s[l],
                b2: b2s[l],
            };
        }
    }
}

#[inline(always)]
fn unoccluded_kernel<V: Lanes>(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> bool {
    if bvh.nodes.is_empty() {
        return true;
    }
    let r = splat::<V>(ray);
    // The limit stays `tmax`: an occlusion query culls by the segment, not by hits.
    let limit = tmax * CULL_MARGIN;
    let tmax_v = V::splat(tmax);
    let mut stack: Stack<u32> = Stack::new();
    stack.push(0);
    while let Some(index) = stack.pop() {
        let node = &bvh.nodes[index as usize];
        let mut m = box_test::<V>(node, &r, limit).1;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let (child, count) = (node.child[i], node.count[i]);
            if count == 0 {
                stack.push(child);
                continue;
            }
            for pack in &bvh.packs[child as usize..(child + count) as usize] {
                let (t, _, _, valid) = intersect_pack::<V>(pack, &r, limit);
                if valid & t.lt(tmax_v).bits() != 0 {
                    return false;
                }
            }
        }
    }
    true
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod x86 {
    //! The kernels compiled for SSE4.1 and AVX2 (the lane methods inline into them).

    use crate::geometry::bvh::lanes::x86::{Avx, Sse41};
    use crate::geometry::bvh::rules::{Best, ScalarRay};
    use crate::geometry::bvh::wide::{WideBvh, closest_kernel, unoccluded_kernel};

    #[target_feature(enable = "avx2")]
    pub(super) fn closest_avx(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> Best {
        closest_kernel::<Avx>(bvh, ray, tmax)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn unoccluded_avx(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> bool {
        unoccluded_kernel::<Avx>(bvh, ray, tmax)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn closest_sse41(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> Best {
        closest_kernel::<Sse41>(bvh, ray, tmax)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn unoccluded_sse41(bvh: &WideBvh, ray: &ScalarRay, tmax: f32) -> bool {
        unoccluded_kernel::<Sse41>(bvh, ray, tmax)
    }
}

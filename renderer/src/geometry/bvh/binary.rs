//! Depth-first traversal of the binary tree (obvhs' BVH2) for one ray: the reference the
//! packet and wide traversals are tested and measured against.

use obvhs::bvh2::node::Bvh2Node;

use super::rules::{Best, CULL_MARGIN, ScalarRay, box_test};
use super::stack::Stack;

/// Depth-first traversal, nearer child first. `leaf` tests a leaf's triangles, may lower
/// `best.t` (which culls by `best.t · CULL_MARGIN`), and returns false to stop.
#[inline(always)]
pub(crate) fn traverse(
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

//! Closest-point queries on a triangle mesh in `f64`: the nearest-surface projection of the
//! morphing operator and the vertex-to-surface distances of the Hausdorff figures.
//!
//! A plain binary bounding-volume hierarchy (median split along the longest axis of the
//! centroids' box, up to four triangles a leaf) traversed nearest-box first with pruning.

use glam::DVec3;

use crate::geometry::TriMesh;

const LEAF: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first index into `order`; inner: index of the left child (right is `left + 1`).
    start: u32,
    /// Number of triangles for a leaf, 0 for an inner node.
    count: u32,
}

/// A BVH answering "which surface point of the mesh is nearest to p?".
pub struct ClosestPoint {
    nodes: Vec<Node>,
    tris: Vec<[DVec3; 3]>,
    face_of: Vec<u32>,
}

/// The answer of [`ClosestPoint::query`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// The nearest surface point.
    pub point: DVec3,
    /// Its distance from the query point.
    pub distance: f64,
    /// The face it lies on.
    pub face: u32,
}

impl ClosestPoint {
    /// Builds the hierarchy over the faces of `mesh`.
    pub fn build(mesh: &TriMesh) -> ClosestPoint {
        let n = mesh.faces.len();
        let all: Vec<[DVec3; 3]> = (0..n).map(|i| mesh.triangle(i)).collect();
        let centroids: Vec<DVec3> = all.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF + 2);
        nodes.push(Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            start: 0,
            count: 0,
        });
        // Iterative build: (node index, range start, range end).
        let mut stack = vec![(0usize, 0usize, n)];
        while let Some((ni, s, e)) = stack.pop() {
            let (lo, hi) = order[s..e].iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), &f| {
                    let t = &all[f as usize];
                    (
                        lo.min(t[0]).min(t[1]).min(t[2]),
                        hi.max(t[0]).max(t[1]).max(t[2]),
                    )
                },
            );
            if e - s <= LEAF {
                nodes[ni] = Node {
                    lo,
                    hi,
                    start: s as u32,
                    count: (e - s) as u32,
                };
                continue;
            }
            let (clo, chi) = order[s..e].iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), &f| (lo.min(centroids[f as usize]), hi.max(centroids[f as usize])),
            );
            let axis = (chi - clo).max_position();
            let mid = (s + e) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
            });
            let left = nodes.len();
            nodes.push(nodes[0]);
            nodes.push(nodes[0]);
            nodes[ni] = Node {
                lo,
                hi,
                start: left as u32,
                count: 0,
            };
            stack.push((left, s, mid));
            stack.push((left + 1, mid, e));
        }
        let tris = order.iter().map(|&f| all[f as usize]).collect();
        ClosestPoint {
            nodes,
            tris,
            face_of: order,
        }
    }

    /// The surface point nearest to `p`.
    pub fn query(&self, p: DVec3) -> Nearest {
        self.query_within(p, f64::INFINITY)
            .expect("a non-empty mesh always has a nearest point")
    }

    /// The surface point nearest to `p` if it is closer than `max_distance`.
    pub fn query_within(&self, p: DVec3, max_distance: f64) -> Option<Nearest> {
        self.search(p, max_distance, 0.0)
    }

    /// The distance from `p` to the surface if it exceeds `threshold` (searching no farther
    /// than `max_distance`), `None` as soon as a surface point within `threshold` is found.
    /// This answers "can `p` raise a running maximum?" far faster than a full query.
    pub fn distance_if_beyond(&self, p: DVec3, threshold: f64, max_distance: f64) -> Option<f64> {
        match self.search(p, max_distance, threshold) {
            Some(n) if n.distance > threshold => Some(n.distance),
            Some(_) => None,
            // Nothing nearer than `max_distance`: the distance is at least that.
            None => (max_distance > threshold && max_distance.is_finite()).then_some(max_distance),
        }
    }

    /// Nearest-point search within `max_distance`, stopping early once a point within
    /// `good_enough` is found.
    fn search(&self, p: DVec3, max_distance: f64, good_enough: f64) -> Option<Nearest> {
        let stop_d2 = good_enough * good_enough;
        let mut best_d2 = max_distance * max_distance;
        let mut best: Option<(DVec3, u32)> = None;
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, box_distance2(&self.nodes[0], p)));
        while let Some((ni, d2)) = stack.pop() {
            if d2 >= best_d2 {
                continue;
            }
            let node = self.nodes[ni as usize];
            if node.count > 0 {
                for k in node.start..node.start + node.count {
                    let [a, b, c] = self.tris[k as usize];
                    let q = closest_on_triangle(p, a, b, c);
                    let dd = q.distance_squared(p);
                    if dd < best_d2 {
                        best_d2 = dd;
                        best = Some((q, self.face_of[k as usize]));
                    }
                }
                if best_d2 <= stop_d2 {
                    break;
                }
            } else {
                let l = node.start;
                let dl = box_distance2(&self.nodes[l as usize], p);
                let dr = box_distance2(&self.nodes[l as usize + 1], p);
                // Push the farther child first so the nearer one is searched first.
                if dl < dr {
                    stack.push((l + 1, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((l + 1, dr));
                }
            }
        }
        best.map(|(point, face)| Nearest {
            point,
            distance: best_d2.sqrt(),
            face,
        })
    }
}

#[inline]
fn box_distance2(n: &Node, p: DVec3) -> f64 {
    let d = (n.lo - p).max(p - n.hi).max(DVec3::ZERO);
    d.length_squared()
}

/// The point of triangle `abc` nearest to `p` (Ericson, *Real-Time Collision Detection*, 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::noise::SplitMix64;

    #[test]
    fn matches_brute_force_on_a_sphere() {
        let mesh = TriMesh::icosphere(1.0, DVec3::new(0.2, 0.0, -0.1), 3);
        let cp = ClosestPoint::build(&mesh);
        let mut g = SplitMix64::new(1, 0);
        for _ in 0..300 {
            let p = DVec3::new(g.range(-2.0, 2.0), g.range(-2.0, 2.0), g.range(-2.0, 2.0));
            let brute = (0..mesh.faces.len())
                .map(|i| {
                    let [a, b, c] = mesh.triangle(i);
                    closest_on_triangle(p, a, b, c).distance(p)
                })
                .fold(f64::INFINITY, f64::min);
            let q = cp.query(p);
            assert!(
                (q.distance - brute).abs() < 1e-12,
                "{} vs {}",
                q.distance,
                brute
            );
            assert!((q.point.distance(p) - q.distance).abs() < 1e-12);
        }
        assert!(cp.query_within(DVec3::new(5.0, 0.0, 0.0), 1.0).is_none());
        let far = DVec3::new(3.0, 0.0, 0.0);
        let d = cp.query(far).distance;
        assert_eq!(cp.distance_if_beyond(far, d - 0.01, f64::INFINITY), Some(d));
        assert_eq!(cp.distance_if_beyond(far, d + 0.01, f64::INFINITY), None);
        assert_eq!(cp.distance_if_beyond(far, 0.5, 1.0), Some(1.0));
    }

    #[test]
    fn triangle_regions_are_handled() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        assert_eq!(closest_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c), a);
        assert_eq!(
            closest_on_triangle(DVec3::new(0.3, 0.3, 2.0), a, b, c),
            DVec3::new(0.3, 0.3, 0.0)
        );
        let e = closest_on_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((e - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-15);
    }
}

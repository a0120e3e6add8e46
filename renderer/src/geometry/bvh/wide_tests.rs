use glam::{DVec3, Vec3A};
use rand::{RngExt, SeedableRng};

use super::mode::SimdLevel;
use super::wide::*;
use super::{MeshBvh, TriangleHit, to_f32};
use crate::geometry::analogs;
use crate::geometry::mesh::TriMesh;

/// Rays of every kind the renderer traces on `mesh`: from afar toward the body, and from
/// surface points (offset along the face normal) in random directions of the upper
/// hemisphere, many of them grazing; some along a coordinate axis or a coordinate plane
/// (exact zeros in the direction, where the slab test's inverse is clamped), some aimed at
/// a vertex or an edge's midpoint, some with a finite `tmax` or a positive `tmin`.
fn rays(mesh: &TriMesh, n: usize, seed: u64) -> Vec<(Vec3A, Vec3A, f32, f32)> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let radius = mesh.max_distance_from(DVec3::ZERO) as f32;
    let unit = |rng: &mut rand::rngs::StdRng| loop {
        let v = Vec3A::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 0.05 && l <= 1.0 {
            break v / l;
        }
    };
    (0..n)
        .map(|i| {
            let tmax = if i % 5 == 0 {
                radius * rng.random_range(0.01..2.0)
            } else {
                f32::INFINITY
            };
            let tmin = if i % 11 == 0 {
                radius * rng.random_range(0.0..0.5)
            } else {
                0.0
            };
            let f = rng.random_range(0..mesh.faces.len());
            let [a, b, c] = mesh.triangle(f).map(to_f32);
            let from_afar = 6.0 * radius * unit(&mut rng);
            let (o, d) = match i % 7 {
                // Toward a random point of the body's ball.
                0 => (
                    from_afar,
                    (0.5 * radius * unit(&mut rng) - from_afar).normalize(),
                ),
                // At a vertex, or an edge's midpoint, from afar.
                1 => (from_afar, (a - from_afar).normalize()),
                2 => (from_afar, (0.5 * (b + c) - from_afar).normalize()),
                // From the face along an axis or in a coordinate plane (exact zeros).
                3 | 4 => {
                    let n = (b - a).cross(c - a).normalize();
                    let p = (a + b + c) / 3.0 + 1e-4 * radius * n;
                    let axis = rng.random_range(0..3);
                    let mut d = Vec3A::ZERO;
                    d[axis] = if rng.random::<bool>() { 1.0 } else { -1.0 };
                    if i % 7 == 4 {
                        d[(axis + 1) % 3] = rng.random_range(-1.0..1.0);
                    }
                    (p, d.normalize())
                }
                // From a random point of the face into its upper hemisphere, half grazing.
                _ => {
                    let n = (b - a).cross(c - a).normalize();
                    let (u, v): (f32, f32) = (rng.random(), rng.random());
                    let (u, v) = if u + v > 1.0 {
                        (1.0 - u, 1.0 - v)
                    } else {
                        (u, v)
                    };
                    let p = a + u * (b - a) + v * (c - a) + 1e-4 * radius * n;
                    let mut d = unit(&mut rng);
                    if d.dot(n) < 0.0 {
                        d = -d;
                    }
                    if i % 2 == 0 {
                        d = (d - 0.97 * d.dot(n) * n).normalize();
                    }
                    (p, d)
                }
            };
            (o, d, tmin, tmax)
        })
        .collect()
}

/// Checks every ray of [`rays`] through the wide tree (every SIMD level) against the
/// binary tree; returns how many hit and how many the binary tree found blocked.
fn check(mesh: &TriMesh, n: usize, seed: u64) -> (usize, usize) {
    let bvh = MeshBvh::build(mesh);
    let (mut hits, mut blocked) = (0, 0);
    for (o, d, tmin, tmax) in rays(mesh, n, seed) {
        let reference = bvh.closest_hit_binary(o, d, tmin, tmax);
        let open = bvh.unoccluded_binary(o, d, tmin, tmax);
        hits += reference.is_some() as usize;
        blocked += !open as usize;
        let bits = |h: Option<TriangleHit>| {
            h.map(|h| (h.t.to_bits(), h.face, h.b1.to_bits(), h.b2.to_bits()))
        };
        for level in SimdLevel::supported() {
            let wide = bvh.closest_hit_wide(level, o, d, tmin, tmax);
            assert_eq!(
                bits(wide),
                bits(reference),
                "{level:?}: ray {o} → {d} ({tmin}..{tmax})"
            );
            assert_eq!(
                bvh.unoccluded_wide(level, o, d, tmin, tmax),
                open,
                "{level:?}"
            );
        }
    }
    (hits, blocked)
}

#[test]
fn the_wide_tree_answers_what_the_binary_tree_answers() {
    for (key, seed) in [("itokawa", 3), ("bennu", 5), ("67p", 7)] {
        let mesh = analogs::find(key).unwrap().mesh(seed);
        let (hits, blocked) = check(&mesh, 30_000, seed);
        // Both outcomes are exercised often.
        assert!(hits > 6_000 && hits < 27_000, "{key}: {hits} hits");
        assert!(blocked > 6_000, "{key}: {blocked} blocked");
    }
    let sphere = TriMesh::icosphere(1.0, DVec3::ZERO, 3);
    check(&sphere, 5_000, 1);
}

#[test]
fn small_trees_are_traced_alike() {
    // A root that is one leaf, a root with a few leaves, and the empty mesh.
    let sphere = TriMesh::icosphere(1.0, DVec3::ZERO, 1);
    for faces in [1, 5, 8, 9, 16, 17, 40] {
        let mesh = TriMesh {
            vertices: sphere.vertices.clone(),
            faces: sphere.faces[..faces].to_vec(),
        };
        check(&mesh, 2_000, faces as u64);
    }
    let empty = MeshBvh::build(&TriMesh {
        vertices: Vec::new(),
        faces: Vec::new(),
    });
    assert!(
        empty
            .closest_hit_wide(SimdLevel::best(), Vec3A::ZERO, Vec3A::X, 0.0, 1.0)
            .is_none()
    );
    assert!(empty.unoccluded_wide(SimdLevel::best(), Vec3A::ZERO, Vec3A::X, 0.0, 1.0));
}

#[test]
fn every_triangle_is_in_one_pack_under_a_box_that_holds_it() {
    let mesh = analogs::find("itokawa").unwrap().mesh(1);
    let bvh = MeshBvh::build(&mesh);
    let (wide, tris) = bvh.wide_tree();
    let mut seen = vec![0u32; mesh.faces.len()];
    for node in &wide.nodes {
        assert!(node.present != 0);
        for i in 0..WIDTH {
            if node.present >> i & 1 == 0 {
                continue;
            }
            for axis in 0..3 {
                assert!(node.min[axis][i] <= node.max[axis][i]);
            }
            if node.count[i] > 0 {
                for pack in &wide.packs[node.child[i] as usize..][..node.count[i] as usize] {
                    for l in 0..WIDTH {
                        if pack.present >> l & 1 == 1 {
                            seen[pack.slot[l] as usize] += 1;
                            // The triangle lies in its leaf's box (up to the rounding of
                            // `v0 + e`), inside the child's box.
                            let t = &tris[pack.slot[l] as usize];
                            for v in [t.v0, t.v0 + t.e1, t.v0 + t.e2] {
                                for axis in 0..3 {
                                    let (lo, hi) = (pack.min[axis][l], pack.max[axis][l]);
                                    let tol = 1e-6 * (1.0 + v[axis].abs());
                                    assert!(lo - tol <= v[axis] && v[axis] <= hi + tol);
                                    assert!(node.min[axis][i] <= lo && hi <= node.max[axis][i]);
                                }
                            }
                        }
                    }
                }
            } else {
                assert!((node.child[i] as usize) < wide.nodes.len());
            }
        }
    }
    assert!(seen.iter().all(|&n| n == 1));
    // Collapsing made the tree wide: far fewer nodes than the binary tree's inner nodes.
    assert!(
        wide.nodes.len() * 3 < mesh.faces.len(),
        "{} nodes",
        wide.nodes.len()
    );
}

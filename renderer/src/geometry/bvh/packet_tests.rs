use std::path::Path;

use glam::{DVec3, Vec3A};

use super::lanes::LANES;
use super::mode::SimdLevel;
use super::packet::*;
use super::{MeshBvh, TriangleHit, to_f32};
use crate::geometry::mesh::TriMesh;

/// A small seeded generator (splitmix64), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.next()
    }

    fn unit(&mut self) -> Vec3A {
        loop {
            let v = Vec3A::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

type Ray = (Vec3A, Vec3A, f32, f32);

/// Every bit of a hit, so that "equal" means identical.
fn key(h: &Option<TriangleHit>) -> Option<(u32, u32, u32, u32, [u32; 3])> {
    h.map(|h| {
        (
            h.t.to_bits(),
            h.face,
            h.b1.to_bits(),
            h.b2.to_bits(),
            h.position.to_array().map(f32::to_bits),
        )
    })
}

/// Lane patterns the rays are packed with: full packets, holes, a single lane.
const PATTERNS: [u32; 6] = [0xff, 0x55, 0x81, 0x10, 0xfe, 0x3c];

/// Traces `rays` singly and in packets at every supported SIMD level, asserts identical
/// answers lane by lane (and nothing in inactive lanes, which hold rays too); returns the
/// numbers of hits and of blocked rays.
fn compare(bvh: &MeshBvh, rays: &[Ray]) -> (usize, usize) {
    let single: Vec<_> = rays
        .iter()
        .map(|&(o, d, t0, t1)| (bvh.closest_hit(o, d, t0, t1), bvh.unoccluded(o, d, t0, t1)))
        .collect();
    for level in SimdLevel::supported() {
        let mut next = 0;
        let mut k = 0;
        while next < rays.len() {
            let pattern = PATTERNS[k % PATTERNS.len()];
            k += 1;
            let mut packet = RayPacket::new();
            let mut lane_ray = [usize::MAX; LANES];
            for l in 0..LANES {
                // Inactive lanes get a real ray as well (the one after), then are masked.
                let i = (next + l).min(rays.len() - 1);
                let (o, d, t0, t1) = rays[i];
                packet.set(l, o, d, t0, t1);
            }
            let mut used = 0;
            for (l, slot) in lane_ray.iter_mut().enumerate() {
                if pattern >> l & 1 == 1 && next + used < rays.len() {
                    let (o, d, t0, t1) = rays[next + used];
                    packet.set(l, o, d, t0, t1);
                    *slot = next + used;
                    used += 1;
                }
            }
            packet.active = lane_ray
                .iter()
                .enumerate()
                .filter(|(_, i)| **i != usize::MAX)
                .fold(0, |m, (l, _)| m | 1 << l);
            next += used;
            let hits = bvh.closest_hit_packet_with(level, &packet);
            let open = bvh.unoccluded_packet_with(level, &packet);
            for l in 0..LANES {
                match lane_ray[l] {
                    usize::MAX => {
                        assert!(hits[l].is_none(), "{level:?}: inactive lane {l} hit");
                        assert_eq!(open >> l & 1, 0, "{level:?}: inactive lane {l}");
                    }
                    i => {
                        assert_eq!(
                            key(&hits[l]),
                            key(&single[i].0),
                            "{level:?}: ray {i} {:?} in lane {l}",
                            rays[i]
                        );
                        assert_eq!(
                            open >> l & 1 == 1,
                            single[i].1,
                            "{level:?}: occlusion of ray {i} {:?}",
                            rays[i]
                        );
                    }
                }
            }
        }
    }
    (
        single.iter().filter(|s| s.0.is_some()).count(),
        single.iter().filter(|s| !s.1).count(),
    )
}

/// Random, coherent (camera and shadow), inside, vertex-aimed and missing rays around a
/// mesh of radius about `r` centred at `c`.
fn ray_sets(mesh: &TriMesh, bvh: &MeshBvh, c: Vec3A, r: f32, rng: &mut Rng) -> Vec<Vec<Ray>> {
    let inf = f32::INFINITY;
    // Random origins in a box around the body, random directions, some finite segments.
    let random: Vec<Ray> = (0..4000)
        .map(|i| {
            let o = c + 2.0
                * r
                * Vec3A::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                );
            let tmax = if i % 3 == 0 {
                rng.range(0.0, 3.0 * r)
            } else {
                inf
            };
            (o, rng.unit(), 0.0, tmax)
        })
        .collect();
    // A camera at 5 radii, rays in a raster over the body, 8 per "pixel".
    let eye = c + Vec3A::new(0.3 * r, -5.0 * r, 0.7 * r);
    let fwd = (c - eye).normalize();
    let right = fwd.cross(Vec3A::Z).normalize();
    let up = right.cross(fwd);
    let mut camera = Vec::new();
    for py in 0..24 {
        for px in 0..24 {
            for _ in 0..8 {
                let u = (px as f32 + rng.next()) / 24.0 * 2.0 - 1.0;
                let v = (py as f32 + rng.next()) / 24.0 * 2.0 - 1.0;
                let d = (fwd + 0.25 * (u * right + v * up)).normalize();
                camera.push((eye, d, 0.0, inf));
            }
        }
    }
    // Shadow rays from the camera hits (offset along the face normal) toward one Sun.
    let sun = Vec3A::new(0.6, -0.3, 0.74).normalize();
    let shadow: Vec<Ray> = camera
        .iter()
        .filter_map(|&(o, d, _, _)| {
            let h = bvh.closest_hit(o, d, 0.0, inf)?;
            let n = to_f32(mesh.face_normal(h.face as usize));
            (n.dot(sun) > 0.0).then(|| (h.position + 1e-4 * r * n, sun, 0.0, inf))
        })
        .collect();
    // From inside the body (near its centre), every direction.
    let inside: Vec<Ray> = (0..800)
        .map(|_| (c + 0.05 * r * rng.unit(), rng.unit(), 0.0, inf))
        .collect();
    // Aimed exactly at vertices and edge midpoints, where faces tie.
    let aimed: Vec<Ray> = mesh
        .faces
        .iter()
        .take(600)
        .enumerate()
        .map(|(i, f)| {
            let a = to_f32(mesh.vertices[f[0] as usize]);
            let b = to_f32(mesh.vertices[f[1] as usize]);
            let target = if i % 2 == 0 { a } else { 0.5 * (a + b) };
            let o = c + 4.0 * r * rng.unit();
            (o, (target - o).normalize(), 0.0, inf)
        })
        .collect();
    // Pointing away from the body.
    let away: Vec<Ray> = (0..400)
        .map(|_| {
            let d = rng.unit();
            (c + 3.0 * r * d, d, 0.0, inf)
        })
        .collect();
    vec![random, camera, shadow, inside, aimed, away]
}

/// Checks every ray set on `mesh`; `convex` says whether shadow rays can be blocked.
fn check_mesh(mesh: &TriMesh, convex: bool, seed: u64) {
    let bvh = MeshBvh::build(mesh);
    let c = to_f32(mesh.mass_properties().centroid);
    let r = mesh.max_distance_from(mesh.mass_properties().centroid) as f32;
    let mut rng = Rng(seed);
    let sets = ray_sets(mesh, &bvh, c, r, &mut rng);
    let names = ["random", "camera", "shadow", "inside", "aimed", "away"];
    for (name, rays) in names.iter().zip(&sets) {
        let (hits, blocked) = compare(&bvh, rays);
        let n = rays.len();
        match *name {
            "inside" => assert_eq!((hits, blocked), (n, n), "{name}"),
            "away" => assert_eq!((hits, blocked), (0, 0), "{name}"),
            "camera" | "aimed" => assert!(hits > n / 10 && hits < n, "{name}: {hits}/{n}"),
            "shadow" if convex => assert_eq!(blocked, 0, "{name}"),
            _ => assert!(blocked > 0 && blocked < n, "{name}: {blocked}/{n} blocked"),
        }
    }
    assert!(sets[2].len() > 500, "too few shadow rays");
}

#[test]
fn packets_answer_as_single_rays_on_an_icosphere() {
    check_mesh(
        &TriMesh::icosphere(1.3, DVec3::new(0.2, -0.1, 0.4), 3),
        true,
        7,
    );
}

#[test]
fn packets_answer_as_single_rays_on_a_real_shape() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/mithra.obj");
    let (mesh, _) = TriMesh::load_obj(&path).expect("scenes/shapes/mithra.obj loads");
    assert!(mesh.faces.len() > 5000);
    check_mesh(&mesh, false, 11);
}

#[test]
fn a_packet_with_no_active_lane_finds_nothing() {
    let bvh = MeshBvh::build(&TriMesh::icosphere(1.0, DVec3::ZERO, 2));
    for level in SimdLevel::supported() {
        let hits = bvh.closest_hit_packet_with(level, &RayPacket::new());
        assert!(hits.iter().all(Option::is_none));
        assert_eq!(bvh.unoccluded_packet_with(level, &RayPacket::new()), 0);
    }
}

#[test]
fn the_portable_level_is_always_there_and_modes_parse() {
    assert!(SimdLevel::supported().contains(&SimdLevel::Portable));
    assert!(SimdLevel::best().is_supported());
    assert_eq!(
        TraceMode::parse("scalar"),
        Ok(TraceMode::Packets(SimdLevel::Portable))
    );
    assert_eq!(TraceMode::parse(" Single "), Ok(TraceMode::SingleRay));
    assert_eq!(
        TraceMode::parse("auto"),
        Ok(TraceMode::Packets(SimdLevel::best()))
    );
    assert!(TraceMode::parse("avx").unwrap() != TraceMode::SingleRay);
    let err = TraceMode::parse("fast").unwrap_err();
    assert!(
        err.contains("SHAPECUBE_SIMD") && err.contains("fast"),
        "{err}"
    );
}

//! Traces three sets of rays against a mesh with this renderer's BVH, on one thread, and writes
//! the rays, the triangles and the answers, so another ray tracer can be timed on exactly the
//! same queries (`renderer/scripts/embree_ratio.py` does so with Embree).
//!
//! ```text
//! cargo run --release -p renderer --example trace_rays -- MESH OUT_DIR [RESOLUTION] [REPS]
//! ```
//!
//! The sets, from a pinhole camera on the mesh's +x axis at 14.32 bounding radii (the paper
//! study's framing: 10° field of view, the bounding sphere over 80 % of the frame), one ray
//! through each pixel centre of a `RESOLUTION`² image (default 1024):
//! - `primary`: the camera rays (coherent), closest hit;
//! - `bounce`: from each primary hit, a cosine-distributed direction about the face normal
//!   (seeded; incoherent), closest hit;
//! - `shadow`: from each primary hit toward a Sun 30° from the camera direction, occlusion.
//!
//! Writes `triangles.f32` (9 floats per face), `SET.rays` (8 floats per ray: origin,
//! direction, t_min, t_max), `SET.ours.f32` (per ray: hit distance, or infinity for a miss; for
//! `shadow` 1 when occluded, 0 when not) and `ours.json` (per set: rays, hits and the median
//! seconds over `REPS` runs, default 5, of the single-ray path and of the 8-ray packets).
//! Little-endian `f32` throughout.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{DVec3, Vec3A};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use renderer::geometry::{LANES, MeshBvh, RayPacket, TriMesh};

/// One ray: origin, direction (unit), and the open interval of distances searched.
#[derive(Clone, Copy)]
struct Ray {
    origin: Vec3A,
    dir: Vec3A,
    tmin: f32,
    tmax: f32,
}

/// The shortest distance a secondary ray searches from, in bounding radii: the offset that
/// keeps it from hitting the face it leaves.
const SECONDARY_TMIN: f32 = 1e-4;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mesh_path, out, resolution, reps) = match args.as_slice() {
        [m, o] => (m, o, 1024, 5),
        [m, o, r] => (m, o, r.parse()?, 5),
        [m, o, r, n] => (m, o, r.parse()?, n.parse()?),
        _ => anyhow::bail!("usage: trace_rays MESH OUT_DIR [RESOLUTION] [REPS]"),
    };
    anyhow::ensure!(
        (8..=8192).contains(&resolution),
        "RESOLUTION {resolution}: must be in 8..=8192"
    );
    anyhow::ensure!(reps >= 1, "REPS must be at least 1");
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out)?;
    let (mesh, _) = TriMesh::load(Path::new(mesh_path))?;
    let t0 = Instant::now();
    let bvh = MeshBvh::build(&mesh);
    let build_s = t0.elapsed().as_secs_f64();

    let centre = mesh.mass_properties().centroid;
    let radius = mesh.max_distance_from(centre);
    let primary = camera_rays(centre, radius, resolution);
    let (primary_hits, primary_single, primary_packets) = time_closest(&bvh, &primary, reps);
    let mut rng = StdRng::seed_from_u64(1);
    let mut bounce = Vec::new();
    let mut shadow = Vec::new();
    let sun = DVec3::new(30f64.to_radians().cos(), 30f64.to_radians().sin(), 0.0).as_vec3a();
    for hit in primary_hits.iter().flatten() {
        let mut normal = Vec3A::from(mesh.face_normal(hit.face as usize).as_vec3());
        let incoming = (hit.position - primary[0].origin).normalize();
        if normal.dot(incoming) > 0.0 {
            normal = -normal;
        }
        let tmin = SECONDARY_TMIN * radius as f32;
        bounce.push(Ray {
            origin: hit.position,
            dir: cosine_direction(normal, &mut rng),
            tmin,
            tmax: f32::INFINITY,
        });
        shadow.push(Ray {
            origin: hit.position,
            dir: sun,
            tmin,
            tmax: f32::INFINITY,
        });
    }
    let (bounce_hits, bounce_single, bounce_packets) = time_closest(&bvh, &bounce, reps);
    let (shadow_blocked, shadow_single, shadow_packets) = time_occluded(&bvh, &shadow, reps);

    let triangles: Vec<f32> = (0..mesh.faces.len())
        .flat_map(|i| mesh.triangle(i))
        .flat_map(|v| v.as_vec3().to_array())
        .collect();
    write_f32(&out.join("triangles.f32"), &triangles)?;
    let distance = |h: &Option<renderer::geometry::TriangleHit>| h.map_or(f32::INFINITY, |h| h.t);
    for (name, rays, answers) in [
        (
            "primary",
            &primary,
            primary_hits.iter().map(distance).collect::<Vec<_>>(),
        ),
        (
            "bounce",
            &bounce,
            bounce_hits.iter().map(distance).collect(),
        ),
        (
            "shadow",
            &shadow,
            shadow_blocked
                .iter()
                .map(|&b| f32::from(u8::from(b)))
                .collect(),
        ),
    ] {
        let flat: Vec<f32> = rays
            .iter()
            .flat_map(|r| {
                let (o, d) = (r.origin, r.dir);
                [o.x, o.y, o.z, d.x, d.y, d.z, r.tmin, r.tmax]
            })
            .collect();
        write_f32(&out.join(format!("{name}.rays")), &flat)?;
        write_f32(&out.join(format!("{name}.ours.f32")), &answers)?;
    }
    let set = |rays: &[Ray], hits: usize, single: f64, packets: f64| {
        serde_json::json!({
            "rays": rays.len(), "hits": hits,
            "single_ray_s": single, "packet_s": packets,
        })
    };
    let report = serde_json::json!({
        "mesh": mesh_path, "faces": mesh.faces.len(), "resolution": resolution,
        "reps": reps, "bvh_build_s": build_s,
        "primary": set(&primary, primary_hits.iter().flatten().count(), primary_single, primary_packets),
        "bounce": set(&bounce, bounce_hits.iter().flatten().count(), bounce_single, bounce_packets),
        "shadow": set(&shadow, shadow_blocked.iter().filter(|&&b| b).count(), shadow_single, shadow_packets),
    });
    std::fs::write(
        out.join("ours.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// One ray through each pixel centre of a `resolution`² image from a camera on the +x axis at
/// 14.32 radii from `centre`, looking at it, 10° field of view.
fn camera_rays(centre: DVec3, radius: f64, resolution: usize) -> Vec<Ray> {
    let eye = centre + DVec3::X * 14.32 * radius;
    let forward = (centre - eye).normalize();
    let (right, up) = (DVec3::NEG_Y, DVec3::Z);
    let half = (5f64).to_radians().tan();
    let n = resolution as f64;
    let mut rays = Vec::with_capacity(resolution * resolution);
    for row in 0..resolution {
        for col in 0..resolution {
            let x = ((col as f64 + 0.5) / n * 2.0 - 1.0) * half;
            let y = (1.0 - (row as f64 + 0.5) / n * 2.0) * half;
            rays.push(Ray {
                origin: eye.as_vec3a(),
                dir: (forward + x * right + y * up).normalize().as_vec3a(),
                tmin: 0.0,
                tmax: f32::INFINITY,
            });
        }
    }
    rays
}

/// A cosine-distributed unit direction about `normal`.
fn cosine_direction(normal: Vec3A, rng: &mut StdRng) -> Vec3A {
    let (u1, u2): (f32, f32) = (rng.random(), rng.random());
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let tangent = normal.any_orthonormal_vector();
    let bitangent = normal.cross(tangent);
    (tangent * r * phi.cos() + bitangent * r * phi.sin() + normal * (1.0 - u1).sqrt()).normalize()
}

/// The median of `reps` timings of `run`, in seconds.
fn median_seconds(reps: usize, mut run: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            run();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Every ray's closest hit by the single-ray path, and the median seconds of the single-ray
/// path and of 8-ray packets over the whole set. The packets' answers are checked against
/// the single rays' (they agree bit for bit by construction).
fn time_closest(
    bvh: &MeshBvh,
    rays: &[Ray],
    reps: usize,
) -> (Vec<Option<renderer::geometry::TriangleHit>>, f64, f64) {
    let hits: Vec<_> = rays
        .iter()
        .map(|r| bvh.closest_hit(r.origin, r.dir, r.tmin, r.tmax))
        .collect();
    let single = median_seconds(reps, || {
        for r in rays {
            std::hint::black_box(bvh.closest_hit(r.origin, r.dir, r.tmin, r.tmax));
        }
    });
    let packets = median_seconds(reps, || {
        for chunk in rays.chunks(LANES) {
            std::hint::black_box(bvh.closest_hit_packet(&packet_of(chunk)));
        }
    });
    for (chunk, expected) in rays.chunks(LANES).zip(hits.chunks(LANES)) {
        let got = bvh.closest_hit_packet(&packet_of(chunk));
        for (g, e) in got.iter().zip(expected) {
            assert_eq!(
                g.map(|h| h.t),
                e.map(|h| h.t),
                "packet and single ray disagree"
            );
        }
    }
    (hits, single, packets)
}

/// Every ray's occlusion (true: blocked) and the median seconds as [`time_closest`].
fn time_occluded(bvh: &MeshBvh, rays: &[Ray], reps: usize) -> (Vec<bool>, f64, f64) {
    let blocked: Vec<bool> = rays
        .iter()
        .map(|r| !bvh.unoccluded(r.origin, r.dir, r.tmin, r.tmax))
        .collect();
    let single = median_seconds(reps, || {
        for r in rays {
            std::hint::black_box(bvh.unoccluded(r.origin, r.dir, r.tmin, r.tmax));
        }
    });
    let packets = median_seconds(reps, || {
        for chunk in rays.chunks(LANES) {
            std::hint::black_box(bvh.unoccluded_packet(&packet_of(chunk)));
        }
    });
    (blocked, single, packets)
}

/// A packet of up to [`LANES`] rays (the rest inactive).
fn packet_of(rays: &[Ray]) -> RayPacket {
    let mut packet = RayPacket::new();
    for (lane, r) in rays.iter().enumerate() {
        packet.set(lane, r.origin, r.dir, r.tmin, r.tmax);
    }
    packet
}

fn write_f32(path: &Path, values: &[f32]) -> anyhow::Result<()> {
    let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
    for v in values {
        file.write_all(&v.to_le_bytes())?;
    }
    file.flush()?;
    Ok(())
}

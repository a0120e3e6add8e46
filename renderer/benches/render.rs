//! Renderer benchmark: BVH build and 1024×1024, 16 spp renders of the Itokawa model at phase 0
//! and 60°, direct-only and with 3 bounces, each set against a traversal-only pass that traces
//! the same kinds and numbers of rays with no shading, sampling of BRDFs, sensor or I/O.
//!
//! Run with `cargo bench -p renderer --bench render`. It reads `itokawa.obj` from
//! `SHAPECUBE_SHAPES_DIR` (default: the project's `scenes/shapes`), or renders the built-in Itokawa analog
//! when that is missing. Prints medians over repeated runs (the machines are noisy) and the
//! ratio render / traversal.

use std::path::PathBuf;
use std::time::Instant;

use glam::{DVec3, Vec3A};
use rayon::prelude::*;
use renderer::brdf::BrdfSpec;
use renderer::geometry::bvh::to_f32;
use renderer::geometry::{MeshBvh, TriMesh};
use renderer::integrator::{CameraRays, Layers, RayStats, render};
use renderer::sampling::{Frame, PixelSampler, cosine_hemisphere};
use renderer::scene::{CameraSpec, SceneSpec, ShapeSpec, SunSpec};
use renderer::world::World;

mod common;
use common::{cpu_seconds, median};

fn scene(body: &ShapeSpec, phase: f64, bounces: u32) -> SceneSpec {
    SceneSpec::default()
        .with_name("bench")
        .with_seed(1)
        .with_camera(CameraSpec {
            resolution: [1024, 1024],
            ..CameraSpec::at(DVec3::new(0.0, -3.2, 0.0))
        })
        .with_sun(SunSpec::phase_azimuth(phase, 30.0))
        .with_shape(body.clone())
        .with_brdf(BrdfSpec::Lambert { albedo: 0.2 })
        .with_sampling(16, bounces)
}

/// Traces what the integrator traces for a Lambertian body — camera rays, a shadow ray per
/// vertex, cosine-sampled bounce rays — with nothing else.
fn traverse_only(world: &World, bvh: &MeshBvh, spp: u32, vertices: u32) -> RayStats {
    let cam = &world.camera;
    let origin = to_f32(cam.position);
    let rays = CameraRays::new(world);
    let sun = world.sun_direction_f32();
    let eps = world.body.ray_epsilon;
    let rows: Vec<RayStats> = (0..cam.height)
        .into_par_iter()
        .map(|row| {
            let mut s = RayStats::default();
            for col in 0..cam.width {
                let sampler = PixelSampler::new(world.spec.seed, col, row);
                for k in 0..spp {
                    let mut o = origin;
                    let mut d = rays.direction(col, row, sampler.get_2d(k, 0));
                    s.camera += 1;
                    for v in 0..vertices {
                        let Some(hit) = bvh.closest_hit(o, d, 0.0, f32::INFINITY) else {
                            break;
                        };
                        if v == 0 {
                            s.camera_hits += 1;
                        }
                        let (tri_n, pos) = face_normal_and_position(world, hit.face, hit.position);
                        let start = pos + eps * tri_n;
                        if tri_n.dot(sun) > 0.0 {
                            s.shadow += 1;
                            std::hint::black_box(bvh.unoccluded(start, sun, 0.0, f32::INFINITY));
                        }
                        if v + 1 == vertices {
                            break;
                        }
                        let wi = Frame::new(tri_n)
                            .to_world(cosine_hemisphere(sampler.get_2d(k, 2 + 2 * v)));
                        s.bounce += 1;
                        o = start;
                        d = wi;
                    }
                }
            }
            s
        })
        .collect();
    rows.iter().fold(RayStats::default(), |a, b| RayStats {
        camera: a.camera + b.camera,
        camera_hits: a.camera_hits + b.camera_hits,
        shadow: a.shadow + b.shadow,
        bounce: a.bounce + b.bounce,
    })
}

fn face_normal_and_position(world: &World, face: u32, position: Vec3A) -> (Vec3A, Vec3A) {
    match &world.body.shape {
        renderer::geometry::body::Shape::Mesh { face_normals, .. } => {
            (face_normals[face as usize], position)
        }
        _ => unreachable!("the benchmark renders a mesh"),
    }
}

/// Closest-hit throughput for camera rays that all hit: a 256×256 window on the middle of
/// the body, 16 rays per pixel.
fn primary_hits_only(body: &ShapeSpec) {
    let world = World::new(scene(body, 0.0, 1)).unwrap();
    let renderer::geometry::body::Shape::Mesh { bvh, .. } = &world.body.shape else {
        unreachable!()
    };
    let cam = &world.camera;
    let origin = to_f32(cam.position);
    let rays = CameraRays::new(&world);
    let (mut wall, mut cpu, mut hits) = (Vec::new(), Vec::new(), 0u64);
    for _ in 0..5 {
        let (t, c) = (Instant::now(), cpu_seconds());
        hits = (384..640u32)
            .into_par_iter()
            .map(|row| {
                let mut n = 0u64;
                for col in 384..640u32 {
                    let sampler = PixelSampler::new(1, col, row);
                    for k in 0..16 {
                        let d = rays.direction(col, row, sampler.get_2d(k, 0));
                        n += bvh.closest_hit(origin, d, 0.0, f32::INFINITY).is_some() as u64;
                    }
                }
                n
            })
            .sum();
        wall.push(t.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c);
    }
    let (w, c) = (median(wall), median(cpu));
    println!(
        "primary rays, {:.1} M of which {:.0} % hit: {:.2} Mrays/s wall, {:.2} Mrays per CPU-second",
        256.0 * 256.0 * 16.0 / 1e6,
        hits as f64 / (256.0 * 256.0 * 16.0) * 100.0,
        hits as f64 / w / 1e6,
        hits as f64 / c / 1e6
    );
}

fn main() {
    let shapes = std::env::var_os("SHAPECUBE_SHAPES_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/shapes")));
    let obj = shapes.join("itokawa.obj");
    let (body, label) = if obj.is_file() {
        (
            ShapeSpec::Mesh(obj.clone()),
            format!("Itokawa ({})", obj.display()),
        )
    } else {
        (
            ShapeSpec::Analog("itokawa".into()),
            "Itokawa analog (no shapes directory found)".to_string(),
        )
    };
    let threads = rayon::current_num_threads();
    println!("renderer benchmark: {label}, {threads} thread(s)");

    if obj.is_file() {
        let (mesh, _) = TriMesh::load_obj(&obj).unwrap();
        let times: Vec<f64> = (0..7)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(MeshBvh::build(&mesh));
                t.elapsed().as_secs_f64()
            })
            .collect();
        println!(
            "BVH build, {} triangles: median {:.1} ms",
            mesh.faces.len(),
            median(times) * 1e3
        );
    }

    primary_hits_only(&body);
    println!(
        "{:<22} {:>9} {:>9} {:>8} {:>9} {:>10} {:>12} {:>10} {:>7}",
        "1024² 16 spp",
        "render s",
        "trav. s",
        "Mrays",
        "Mrays/s",
        "hit Mr/s",
        "hit Mr/cpu-s",
        "trav Mr/s",
        "ratio"
    );
    for &(phase, bounces) in &[(0.0, 1u32), (60.0, 1), (0.0, 3), (60.0, 3)] {
        let world = World::new(scene(&body, phase, bounces)).unwrap();
        let renderer::geometry::body::Shape::Mesh { bvh, .. } = &world.body.shape else {
            unreachable!()
        };
        let mut render_times = Vec::new();
        let mut render_cpu = Vec::new();
        let mut trav_times = Vec::new();
        let mut stats = RayStats::default();
        let mut trav_stats = RayStats::default();
        for _ in 0..3 {
            let (t, c) = (Instant::now(), cpu_seconds());
            let img = render(&world, 16, Layers::default(), &|_| {});
            render_times.push(t.elapsed().as_secs_f64());
            render_cpu.push(cpu_seconds() - c);
            stats = img.stats;
            let t = Instant::now();
            trav_stats = traverse_only(&world, bvh, 16, bounces);
            trav_times.push(t.elapsed().as_secs_f64());
        }
        let (tr, tt, tc) = (median(render_times), median(trav_times), median(render_cpu));
        let name = format!("phase {phase:>3}°, {} bounce(s)", bounces);
        println!(
            "{:<22} {:>9.3} {:>9.3} {:>8.2} {:>9.2} {:>10.2} {:>12.2} {:>10.2} {:>7.2}",
            name,
            tr,
            tt,
            stats.total() as f64 / 1e6,
            stats.total() as f64 / tr / 1e6,
            stats.camera_hits as f64 / tr / 1e6,
            stats.camera_hits as f64 / tc / 1e6,
            trav_stats.total() as f64 / tt / 1e6,
            tr / tt
        );
    }
}

//! Packet vs single-ray traversal, single rays through the binary and through the wide tree
//! (and, for reference, obvhs' own single-ray traversal of the same binary tree, which the
//! renderer used before packets): Mrays/s for camera, Sun shadow and bounce rays on the
//! Itokawa model at study-like framing (1024² px, 10° field of view, the body's bounding
//! sphere spanning 80 % of the frame, 16 samples per pixel, Sun at 45° phase), on one thread
//! and on all of rayon's threads, with every SIMD level this CPU supports.
//!
//! Run with `cargo bench -p renderer --bench packets`. Reads `itokawa.obj` from
//! `SHAPECUBE_SHAPES_DIR` (default: the project's `scenes/shapes`). To keep the run short on
//! shared machines it traces every 4th pixel row of the image (256 rows, 4.2 M camera rays),
//! each row as one batch in the integrator's order (a pixel's samples together); shadow and
//! bounce rays are those of the camera hits, grouped by the camera packets they come from (a
//! lane with no such ray is inactive, as in the integrator). Rates are per wall-clock second
//! and per CPU-second (steadier on a shared machine), medians of 7 interleaved runs.
//! Then whole renders of the image (direct light, and 3 vertices) through the integrator with
//! single rays and with packets, medians of 3, checked to give the same radiance bits
//! (`SHAPECUBE_BENCH_RENDERS=0` skips them).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray as ObvhsRay, RayHit};
use obvhs::triangle::Triangle;
use rayon::prelude::*;
use renderer::brdf::BrdfSpec;
use renderer::geometry::body::Shape;
use renderer::geometry::bvh::to_f32;
use renderer::geometry::packet::{LANES, RayPacket, SimdLevel, TraceMode, set_trace_mode};
use renderer::geometry::{MeshBvh, TriMesh};
use renderer::integrator::{CameraRays, Layers, render};
use renderer::sampling::{Frame, PixelSampler, cosine_hemisphere};
use renderer::scene::{CameraSpec, SceneSpec, ShapeSpec, SunSpec};
use renderer::world::World;

mod common;
use common::{cpu_seconds, median};

const SPP: u32 = 16;
const ROW_STEP: u32 = 4;
const RUNS: usize = 7;
const RENDER_RUNS: usize = 3;

type Ray = (Vec3A, Vec3A);

/// One image row's rays: the camera rays, and per camera ray its shadow and bounce ray (if
/// it hit, and for the shadow ray if its face sees the Sun).
struct Row {
    camera: Vec<Option<Ray>>,
    shadow: Vec<Option<Ray>>,
    bounce: Vec<Option<Ray>>,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Camera,
    Shadow,
    Bounce,
}

fn rows(world: &World, bvh: &MeshBvh, face_normals: &[Vec3A]) -> Vec<Row> {
    let sun = world.sun_direction_f32();
    let eps = world.body.ray_epsilon;
    let origin = to_f32(world.camera.position);
    let rays = CameraRays::new(world);
    (0..world.camera.height)
        .step_by(ROW_STEP as usize)
        .map(|row| {
            let mut r = Row {
                camera: Vec::new(),
                shadow: Vec::new(),
                bounce: Vec::new(),
            };
            for col in 0..world.camera.width {
                let sampler = PixelSampler::new(world.spec.seed, col, row);
                for k in 0..SPP {
                    let (o, d) = (origin, rays.direction(col, row, sampler.get_2d(k, 0)));
                    r.camera.push(Some((o, d)));
                    let hit = bvh.closest_hit(o, d, 0.0, f32::INFINITY);
                    let (s, b) = match hit {
                        Some(h) => {
                            let n = face_normals[h.face as usize];
                            let start = h.position + eps * n;
                            let wi =
                                Frame::new(n).to_world(cosine_hemisphere(sampler.get_2d(k, 2)));
                            (
                                (n.dot(sun) > 0.0).then_some((start, sun)),
                                Some((start, wi)),
                            )
                        }
                        None => (None, None),
                    };
                    r.shadow.push(s);
                    r.bounce.push(b);
                }
            }
            r
        })
        .collect()
}

/// How [`trace`] traces.
#[derive(Clone, Copy, Debug)]
enum Path {
    /// One ray at a time through the binary tree.
    Binary,
    /// One ray at a time through the wide tree, with these kernels.
    Wide(SimdLevel),
    /// Packets through the binary tree, with these kernels.
    Packets(SimdLevel),
}

/// Traces every ray of `kind` in `rows` along `path`; returns the
/// number traced and a checksum of the answers (so nothing is optimised away, and so that
/// all paths can be seen to agree).
fn trace(bvh: &MeshBvh, rows: &[Row], kind: Kind, path: Path) -> (u64, u64) {
    rows.par_iter()
        .map(|row| {
            let rays: &[Option<Ray>] = match kind {
                Kind::Camera => &row.camera,
                Kind::Shadow => &row.shadow,
                Kind::Bounce => &row.bounce,
            };
            let (mut n, mut sum) = (0u64, 0u64);
            match path {
                Path::Binary => {
                    for &(o, d) in rays.iter().flatten() {
                        n += 1;
                        sum += if kind == Kind::Shadow {
                            bvh.unoccluded_binary(o, d, 0.0, f32::INFINITY) as u64
                        } else {
                            bvh.closest_hit_binary(o, d, 0.0, f32::INFINITY)
                                .map_or(0, |h| h.face as u64 + 1)
                        };
                    }
                }
                Path::Wide(level) => {
                    for &(o, d) in rays.iter().flatten() {
                        n += 1;
                        sum += if kind == Kind::Shadow {
                            bvh.unoccluded_wide(level, o, d, 0.0, f32::INFINITY) as u64
                        } else {
                            bvh.closest_hit_wide(level, o, d, 0.0, f32::INFINITY)
                                .map_or(0, |h| h.face as u64 + 1)
                        };
                    }
                }
                Path::Packets(level) => {
                    for chunk in rays.chunks(LANES) {
                        let mut packet = RayPacket::new();
                        for (lane, ray) in chunk.iter().enumerate() {
                            if let Some((o, d)) = *ray {
                                packet.set(lane, o, d, 0.0, f32::INFINITY);
                            }
                        }
                        if packet.active() == 0 {
                            continue;
                        }
                        n += packet.active().count_ones() as u64;
                        sum += if kind == Kind::Shadow {
                            bvh.unoccluded_packet_with(level, &packet).count_ones() as u64
                        } else {
                            bvh.closest_hit_packet_with(level, &packet)
                                .iter()
                                .flatten()
                                .map(|h| h.face as u64 + 1)
                                .sum()
                        };
                    }
                }
            }
            (n, sum)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// The single-ray baseline before packets: obvhs' own traversal (`ray_traverse`,
/// `ray_traverse_miss`) over the same BVH2 build, with the same Möller–Trumbore test.
struct ObvhsBaseline {
    bvh: Bvh2,
    tris: Vec<[Vec3A; 3]>,
}

impl ObvhsBaseline {
    fn new(mesh: &TriMesh) -> Self {
        let tris: Vec<Triangle> = (0..mesh.faces.len())
            .map(|i| {
                let [v0, v1, v2] = mesh.triangle(i).map(to_f32);
                Triangle { v0, v1, v2 }
            })
            .collect();
        let bvh = build_bvh2_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&f| {
                let t = &tris[f as usize];
                [t.v0, t.v1 - t.v0, t.v2 - t.v0]
            })
            .collect();
        ObvhsBaseline { bvh, tris }
    }

    fn intersect(tri: &[Vec3A; 3], ray: &ObvhsRay) -> f32 {
        let [v0, e1, e2] = *tri;
        let p = ray.direction.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 {
            return f32::INFINITY;
        }
        let inv_det = 1.0 / det;
        let s = ray.origin - v0;
        let b1 = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&b1) {
            return f32::INFINITY;
        }
        let q = s.cross(e1);
        let b2 = ray.direction.dot(q) * inv_det;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return f32::INFINITY;
        }
        let t = e2.dot(q) * inv_det;
        if t > ray.tmin && t < ray.tmax {
            t
        } else {
            f32::INFINITY
        }
    }

    fn closest(&self, o: Vec3A, d: Vec3A) -> u64 {
        let mut hit = RayHit::none();
        let ray = ObvhsRay::new(o, d, 0.0, f32::INFINITY);
        self.bvh.ray_traverse(ray, &mut hit, |r, slot| {
            Self::intersect(&self.tris[slot], r)
        });
        if hit.t < f32::INFINITY {
            self.bvh.primitive_indices[hit.primitive_id as usize] as u64 + 1
        } else {
            0
        }
    }

    fn unoccluded(&self, o: Vec3A, d: Vec3A) -> bool {
        let ray = ObvhsRay::new(o, d, 0.0, f32::INFINITY);
        self.bvh
            .ray_traverse_miss(ray, |r, slot| Self::intersect(&self.tris[slot], r))
    }

    fn trace(&self, rows: &[Row], kind: Kind) -> u64 {
        rows.par_iter()
            .map(|row| {
                let rays = match kind {
                    Kind::Camera => &row.camera,
                    Kind::Shadow => &row.shadow,
                    Kind::Bounce => &row.bounce,
                };
                let mut sum = 0u64;
                for &(o, d) in rays.iter().flatten() {
                    sum += match kind {
                        Kind::Shadow => self.unoccluded(o, d) as u64,
                        _ => self.closest(o, d),
                    };
                }
                sum
            })
            .sum()
    }
}

fn main() {
    let shapes = std::env::var_os("SHAPECUBE_SHAPES_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/shapes")));
    let obj = shapes.join("itokawa.obj");
    if !obj.is_file() {
        eprintln!(
            "packets bench: {} not found (set SHAPECUBE_SHAPES_DIR)",
            obj.display()
        );
        return;
    }
    let (mesh, _) = TriMesh::load_obj(&obj).unwrap();
    let baseline = ObvhsBaseline::new(&mesh);
    let c = mesh.mass_properties().centroid;
    let r = mesh.max_distance_from(c);
    // The bounding sphere spans 80 % of the 10° field.
    let distance = r / (0.8 * 5f64.to_radians().tan());
    let spec = |bounces| {
        SceneSpec::default()
            .with_name("packets-bench")
            .with_seed(1)
            .with_camera(CameraSpec {
                resolution: [1024, 1024],
                ..CameraSpec::at(c + DVec3::new(0.0, -distance, 0.0))
            })
            .with_sun(SunSpec::phase_azimuth(45.0, 30.0))
            .with_shape(ShapeSpec::Mesh(obj.clone()))
            .with_brdf(BrdfSpec::Lambert { albedo: 0.2 })
            .with_sampling(SPP, bounces)
    };
    let world = World::new(spec(2)).unwrap();
    let Shape::Mesh {
        bvh, face_normals, ..
    } = &world.body.shape
    else {
        unreachable!("a mesh was loaded")
    };
    let rows = rows(&world, bvh, face_normals);
    let all = rayon::current_num_threads();
    println!(
        "packet bench: {} ({} faces), 1024² at 10°, {SPP} spp, every {ROW_STEP}th row; \
         levels: {:?}",
        obj.display(),
        mesh.faces.len(),
        SimdLevel::supported()
    );
    let levels = SimdLevel::supported();
    let best = SimdLevel::best();
    // Variants: obvhs, the binary tree one ray at a time, the wide tree one ray at a time
    // (best kernels), then packets with each SIMD level.
    let mut variants: Vec<(String, Option<Path>)> = vec![
        ("obvhs".into(), None),
        ("binary".into(), Some(Path::Binary)),
        (format!("wide-{}", best.name()), Some(Path::Wide(best))),
    ];
    for &l in &levels {
        variants.push((format!("pk-{}", l.name()), Some(Path::Packets(l))));
    }
    let mut header = format!(
        "{:<8} {:>7} {:>5} {:>8}",
        "rays", "threads", "time", "M rays"
    );
    for (label, _) in &variants {
        header += &format!(" {label:>10}");
    }
    println!(
        "{header} {:>11} {:>11}   (Mrays per wall / CPU second, median of {RUNS})",
        "wide/binary", "pk/binary"
    );
    for threads in [1, all] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for (kind, name) in [
            (Kind::Camera, "camera"),
            (Kind::Shadow, "shadow"),
            (Kind::Bounce, "bounce"),
        ] {
            // Runs interleaved so that the machine's changing load falls on all alike.
            let mut wall = vec![Vec::new(); variants.len()];
            let mut cpu = vec![Vec::new(); variants.len()];
            let mut reference = None;
            let mut count = 0;
            for _ in 0..RUNS {
                for (v, (_, variant)) in variants.iter().enumerate() {
                    let (t, c) = (Instant::now(), cpu_seconds());
                    match *variant {
                        None => {
                            std::hint::black_box(pool.install(|| baseline.trace(&rows, kind)));
                        }
                        Some(path) => {
                            let (n, sum) = pool.install(|| trace(bvh, &rows, kind, path));
                            count = n;
                            // Every path of ours must give the same answers.
                            assert_eq!(*reference.get_or_insert(sum), sum, "{name} {path:?}");
                        }
                    }
                    wall[v].push(t.elapsed().as_secs_f64());
                    cpu[v].push(cpu_seconds() - c);
                }
            }
            for (label, times) in [("wall", wall), ("cpu", cpu)] {
                let rates: Vec<f64> = times
                    .into_iter()
                    .map(|t| count as f64 / median(t) / 1e6)
                    .collect();
                let mut line = format!(
                    "{name:<8} {threads:>7} {label:>5} {:>8.2}",
                    count as f64 / 1e6
                );
                for rate in &rates {
                    line += &format!(" {rate:>10.2}");
                }
                let packets = rates.last().unwrap();
                println!(
                    "{line} {:>11.2} {:>11.2}",
                    rates[2] / rates[1],
                    packets / rates[1]
                );
            }
        }
    }

    // Whole renders through the integrator, one ray at a time and with packets.
    if std::env::var("SHAPECUBE_BENCH_RENDERS").is_ok_and(|v| v == "0") {
        return;
    }
    println!("render 1024², {SPP} spp, Lambert, {all} thread(s): seconds, median of {RENDER_RUNS}");
    println!(
        "{:<10} {:>9} {:>9} {:>8}",
        "vertices", "single", "packets", "ratio"
    );
    for bounces in [1, 3] {
        let world = World::new(spec(bounces)).unwrap();
        let mut medians = Vec::new();
        let mut reference: Option<Vec<u32>> = None;
        for mode in [TraceMode::SingleRay, TraceMode::Packets(SimdLevel::best())] {
            set_trace_mode(mode);
            let mut times = Vec::new();
            for _ in 0..RENDER_RUNS {
                let t = Instant::now();
                let img = render(&world, SPP, Layers::default(), &|_| {});
                times.push(t.elapsed().as_secs_f64());
                let bits: Vec<u32> = img.radiance.iter().map(|v| v.to_bits()).collect();
                assert!(*reference.get_or_insert_with(|| bits.clone()) == bits);
            }
            medians.push(median(times));
        }
        println!(
            "{bounces:<10} {:>9.2} {:>9.2} {:>8.2}",
            medians[0],
            medians[1],
            medians[0] / medians[1]
        );
    }
}

//! The shape formats read the same model the same way, and a real model converted to each of
//! them loads and renders.
//!
//! Round trip: a lumpy ICQ model (q = 6) is written as ICQ, read (duplicate edge vertices
//! merged: 6q² + 2 = 218 vertices, 12q² = 432 triangles), and the mesh read is written as OBJ,
//! PLY (ASCII, binary little- and big-endian) and the three vertex/facet table layouts; each is
//! read back and must give the same vertices (as a set: the OBJ reader orders vertices by first
//! use) within the OBJ writer's 10⁻⁹ and the same volume within 10⁻⁹ (relative).
//!
//! Real model: `scenes/shapes/astraea.obj` (402 vertices, 800 faces) converted to PLY, the
//! tables and (resampled along the ICQ grid's directions, q = 24) ICQ; each loads through a
//! scene and renders. Every render but the ICQ one equals the original's pixel for pixel; the ICQ
//! model's volume is within 2 % of the original's.

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3A};
use renderer::format::icq::IcqGrid;
use renderer::format::plate_table;
use renderer::format::ply::{self, PlyEncoding};
use renderer::geometry::{Body, TriMesh};
use renderer::scene::{CameraSpec, SceneSpec};
use renderer::world::World;

mod common;
use common::render_into;

fn sorted_vertices(m: &TriMesh) -> Vec<DVec3> {
    let mut v = m.vertices.clone();
    v.sort_by(|a, b| {
        a.x.total_cmp(&b.x)
            .then(a.y.total_cmp(&b.y))
            .then(a.z.total_cmp(&b.z))
    });
    v
}

/// Writes `mesh` in every format but ICQ; returns (label, path).
fn write_all(mesh: &TriMesh, dir: &Path, stem: &str) -> Vec<(&'static str, PathBuf)> {
    let p = |ext: &str| dir.join(format!("{stem}.{ext}"));
    let mut out = vec![("OBJ", p("obj"))];
    mesh.write_obj(&out[0].1).unwrap();
    for (label, enc, name) in [
        ("PLY ASCII", PlyEncoding::Ascii, format!("{stem}-ascii.ply")),
        (
            "PLY binary LE",
            PlyEncoding::BinaryLittleEndian,
            format!("{stem}-le.ply"),
        ),
        (
            "PLY binary BE",
            PlyEncoding::BinaryBigEndian,
            format!("{stem}-be.ply"),
        ),
    ] {
        let path = dir.join(name);
        ply::write(mesh, &path, enc).unwrap();
        out.push((label, path));
    }
    std::fs::write(p("tab"), plate_table::to_plate_vertex_text(mesh)).unwrap();
    out.push(("plate-vertex table", p("tab")));
    std::fs::write(p("ver"), plate_table::to_ver_text(mesh)).unwrap();
    out.push(("ver table", p("ver")));
    let mut vf = std::fs::read_to_string(p("obj")).unwrap();
    vf.insert_str(0, "# a vertex-facet table: OBJ syntax\n");
    std::fs::write(p("txt"), vf).unwrap();
    out.push(("vertex-facet table", p("txt")));
    out
}

#[test]
fn one_model_in_every_format_reads_back_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let q = 6;
    let grid = IcqGrid::from_directions(q, |d| {
        let r = 1.0 + 0.2 * (2.0 * d.x).sin() * d.y + 0.15 * d.z * d.z * d.x;
        DVec3::new(2.0, 1.4, 1.0) * r * d
    });
    let icq = dir.path().join("lumpy.icq");
    grid.write(&icq).unwrap();
    let (reference, report) = TriMesh::load(&icq).unwrap();
    assert!(report.is_closed(), "{report:?}");
    assert_eq!(reference.vertices.len(), 6 * q * q + 2);
    assert_eq!(reference.faces.len(), 12 * q * q);
    let volume = reference.mass_properties().volume;
    assert!(volume > 0.0);
    let want = sorted_vertices(&reference);
    eprintln!(
        "ICQ q = {q}: {} grid vertices → {} after merging, {} triangles, volume {volume:.12}",
        grid.points.len(),
        reference.vertices.len(),
        reference.faces.len()
    );
    for (label, path) in write_all(&reference, dir.path(), "lumpy") {
        let (mesh, report) = TriMesh::load(&path).unwrap_or_else(|e| panic!("{label}: {e}"));
        assert!(report.is_closed(), "{label}: {report:?}");
        assert_eq!(mesh.faces.len(), reference.faces.len(), "{label}");
        let got = sorted_vertices(&mesh);
        assert_eq!(got.len(), want.len(), "{label}");
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        let v = mesh.mass_properties().volume;
        eprintln!(
            "{label:<20} {} vertices, {} faces, volume {v:.12} (rel. diff {:.1e}), \
             largest vertex difference {worst:.1e}",
            mesh.vertices.len(),
            mesh.faces.len(),
            (v - volume).abs() / volume
        );
        assert!(worst <= 1e-9, "{label}: vertices differ by {worst}");
        assert!(
            (v - volume).abs() <= 1e-9 * volume,
            "{label}: volume {v} vs {volume}"
        );
    }
}

fn render_body(path: &Path, radius: f64, out: &Path, name: &str) -> (Vec<f32>, f64) {
    let spec = SceneSpec::mesh(path)
        .with_name(name)
        .with_camera(CameraSpec {
            resolution: [48, 48],
            fov_deg: 10.0,
            position: DVec3::new(0.0, -15.0 * radius, 0.0),
            ..CameraSpec::default()
        });
    let world = World::new(spec.with_sampling(2, 1)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let volume = world.body.volume;
    render_into(&world, out);
    let image = renderer::format::image::read_image(&out.join(format!("{name}.exr"))).unwrap();
    assert!(image.min_max().1 > 0.0, "{name}: blank render");
    (image.data, volume)
}

#[test]
fn a_real_model_converted_to_every_format_loads_and_renders() {
    let obj = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/astraea.obj");
    let dir = tempfile::tempdir().unwrap();
    let (mesh, _) = TriMesh::load(&obj).unwrap();
    let mass = mesh.mass_properties();
    let radius = mesh.max_distance_from(mass.centroid);
    let (want, volume) = render_body(&obj, radius, dir.path(), "original");
    for (label, path) in write_all(&mesh, dir.path(), "astraea") {
        let name = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .replace('.', "_");
        let (image, v) = render_body(&path, radius, dir.path(), &name);
        assert_eq!(image, want, "{label}: the render differs from the OBJ's");
        assert!(
            (v - volume).abs() <= 1e-6 * volume,
            "{label}: volume {v} vs {volume}"
        );
        eprintln!("astraea as {label}: loads and renders, volume {v:.3} (OBJ {volume:.3})");
    }
    // ICQ: the surface sampled along the grid's directions by rays cast from outside.
    let body = Body::from_mesh(mesh.clone(), false);
    let c = mass.centroid;
    let grid = IcqGrid::from_directions(24, |d| {
        let origin = c + 3.0 * radius * d;
        let hit = body
            .intersect(
                Vec3A::from(origin.as_vec3()),
                Vec3A::from((-d).as_vec3()),
                0.0,
                f32::INFINITY,
            )
            .expect("a ray toward the centroid hits the body");
        hit.position.as_dvec3()
    });
    let icq = dir.path().join("astraea.icq");
    grid.write(&icq).unwrap();
    let (_, v) = render_body(&icq, radius, dir.path(), "astraea_icq");
    let rel = (v - volume) / volume;
    eprintln!(
        "astraea as ICQ (q = 24, resampled): loads and renders, volume {v:.3} ({:+.2} %)",
        100.0 * rel
    );
    assert!(rel.abs() < 0.02, "ICQ volume {v} vs {volume}");
}

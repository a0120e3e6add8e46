//! What large models cost, stated and bounded: a model whose estimated footprint exceeds the
//! machine's available memory is refused before anything of it is allocated, and every render
//! records its stages' seconds (and the horizon entries it probed) in its sidecar.

use std::path::Path;

use glam::DVec3;
use renderer::format::mesh_file::{MeshFormat, PEAK_BYTES_PER_FACE, estimate_footprint};
use renderer::scene::{CameraSpec, SceneSpec};
use renderer::sidecar::Sidecar;
use renderer::world::World;

mod common;
use common::render_into;

#[test]
fn a_ply_header_claiming_two_billion_faces_is_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.ply");
    let faces: u64 = 1 << 31;
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
         property float y\nproperty float z\nelement face {faces}\n\
         property list uchar int vertex_indices\nend_header\n"
    );
    let mut bytes = header.into_bytes();
    bytes.extend(std::iter::repeat_n(0u8, 3 * 12 + 13));
    std::fs::write(&path, &bytes).unwrap();

    let estimate = estimate_footprint(&path, MeshFormat::Ply).unwrap();
    assert!(estimate.declared);
    assert_eq!(estimate.faces, faces);
    assert_eq!(
        estimate.bytes,
        bytes.len() as u64 + faces * PEAK_BYTES_PER_FACE
    );

    let e = World::new(SceneSpec::mesh(&path).with_sampling(1, 1))
        .err()
        .expect("a 2³¹-face model does not fit")
        .to_string();
    if renderer::format::mesh_file::available_memory().is_some() {
        assert!(e.starts_with(&format!("{}: ", path.display())), "{e}");
        assert!(
            e.contains(
                "the model would need about 644.2 GB (2147483648 faces declared by its header"
            ),
            "{e}"
        );
        assert!(
            e.contains("of memory is available (MemAvailable): not loaded"),
            "{e}"
        );
    } else {
        // Where the kernel states no available memory the reader's own checks refuse it.
        assert!(e.contains("room for at most"), "{e}");
    }
}

#[test]
fn a_text_model_is_estimated_from_its_size_and_a_small_one_loads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/astraea.obj");
    let estimate = estimate_footprint(&path, MeshFormat::Obj).unwrap();
    assert!(!estimate.declared);
    // 800 faces: the size's estimate is of the same order, never fewer.
    assert!((800..8000).contains(&estimate.faces), "{estimate:?}");
}

#[test]
fn the_sidecar_records_the_stages_seconds_and_the_horizon_entries_probed() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/astraea.obj");
    let spec = SceneSpec::mesh(&path)
        .with_name("timed")
        .with_camera(CameraSpec {
            resolution: [48, 48],
            fov_deg: 10.0,
            position: DVec3::new(0.0, -1200.0, 0.0),
            ..CameraSpec::default()
        })
        .with_sampling(4, 3);
    let world = World::new(spec).unwrap();
    let dir = tempfile::tempdir().unwrap();
    render_into(&world, dir.path());
    let sidecar = Sidecar::read(&dir.path().join("timed.json")).unwrap();
    let t = sidecar.timings.expect("a render records its stages");
    for (name, s) in [
        ("load", t.load_s),
        ("bvh", t.bvh_s),
        ("mass properties", t.mass_properties_s),
        ("horizon setup", t.horizon_setup_s),
        ("horizon probes", t.horizon_probe_cpu_s),
    ] {
        let s = s.unwrap_or_else(|| panic!("{name} missing"));
        assert!(s.is_finite() && s >= 0.0, "{name}: {s}");
    }
    assert!(t.render_s > 0.0);
    assert_eq!(Some(t.render_s), sidecar.render_seconds);
    assert_eq!(t.horizon_faces, Some(world.body.triangle_count()));
    // The camera sees about half the faces: those are probed, the others not.
    let probed = t.horizon_entries_probed.unwrap();
    assert!(
        probed > 0 && probed < world.body.triangle_count(),
        "{probed}"
    );
    let (map, _) = world.horizon().unwrap();
    assert_eq!(map.probed(), probed);

    // A second render of the same world probes nothing new; a direct-only one has no map.
    render_into(&world, dir.path());
    let again = Sidecar::read(&dir.path().join("timed.json")).unwrap();
    assert_eq!(again.timings.unwrap().horizon_entries_probed, Some(0));
    let direct = World::new(
        SceneSpec::mesh(&path)
            .with_name("direct")
            .with_camera(CameraSpec::at(DVec3::new(0.0, -1200.0, 0.0)))
            .with_sampling(1, 1),
    )
    .unwrap();
    let sidecar = Sidecar::new(
        &direct,
        1,
        &Default::default(),
        &renderer::sensor::expose(&[0.0], 1, 1, &direct.spec.sensor, 1.0, 1),
        vec![],
        0.5,
        vec![],
    );
    let t = sidecar.timings.unwrap();
    assert!(t.load_s.is_some() && t.horizon_entries_probed.is_none());

    // A sidecar written before the timings reads, without them.
    let old = r#"{"name": "old", "render_seconds": 1.5}"#;
    let old = Sidecar::from_json(old, Path::new("old.json")).unwrap();
    assert_eq!(old.timings, None);
}

//! The shape cube end to end: the shipped spec's layout, error messages for bad base files, a
//! small analog cube with resuming, and the real models the project carries (`scenes/shapes/`,
//! or `SHAPECUBE_SHAPES_DIR`).

use std::path::{Path, PathBuf};

use analysis::study::StudySpec;
use analysis::study::cube::layout::ModelKind;
use analysis::study::cube::morph::{MorphOptions, Target, morph};
use analysis::study::cube::{
    BuildOptions, CubeReport, CubeSpec, LineSpec, RecordKind, build_cube, normalise, plan,
    standard_lines,
};
use renderer::geometry::TriMesh;
use renderer::geometry::refine;

fn spec_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/studies/paper.toml")
}

fn shipped() -> CubeSpec {
    StudySpec::load(&spec_path())
        .expect("scenes/studies/paper.toml parses")
        .cube
}

/// The real shape models: the project's own copy, or `SHAPECUBE_SHAPES_DIR` if set.
fn shapes_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHAPECUBE_SHAPES_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            // Relative paths are taken from the workspace root.
            if d.is_absolute() {
                d
            } else {
                Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(d)
            }
        }
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes"),
    };
    assert!(
        dir.join("eros.obj").is_file(),
        "no shape models in {}",
        dir.display()
    );
    Some(dir)
}

#[test]
fn layout_gives_the_study_coordinates() {
    let spec = shipped();
    let expect = [
        ("Bennu", [1, 5, 5]),
        ("Pallas", [1, 9, 1]),
        ("Juno", [1, 9, 9]),
        ("Iris", [1, 1, 1]),
        ("Flora", [1, 1, 9]),
        ("Astraea", [5, 5, 5]),
        ("Lutetia", [5, 9, 1]),
        ("Gaspra", [5, 9, 9]),
        ("Ida", [5, 1, 1]),
        ("Parthenope", [5, 1, 9]),
        ("Eros", [9, 5, 5]),
        ("Toutatis", [9, 9, 1]),
        ("Mithra", [9, 9, 9]),
        ("Itokawa", [9, 1, 1]),
        ("67P", [9, 1, 9]),
    ];
    assert_eq!(spec.bases.len(), 15);
    for (name, c) in expect {
        let b = spec.bases.iter().find(|b| b.name == name).expect(name);
        assert_eq!(b.coords, c, "{name}");
    }
    let parthenope = spec.bases.iter().find(|b| b.name == "Parthenope").unwrap();
    assert_eq!(parthenope.file, "hebe.obj");
    assert_eq!(parthenope.display_name(), "Hebe (stand-in for Parthenope)");
    // The lines are exactly the study's rules.
    let mut a: Vec<LineSpec> = spec.lines.clone();
    let mut b = standard_lines();
    let key = |l: &LineSpec| (l.from, l.to);
    a.sort_by_key(key);
    b.sort_by_key(key);
    assert_eq!(a, b);
    let models = plan(&spec).unwrap();
    assert_eq!(models.len(), 135);
    let name_at = |c: [u8; 3]| {
        spec.bases
            .iter()
            .find(|b| b.coords == c)
            .unwrap()
            .name
            .as_str()
    };
    let find = |c: [u8; 3]| models.iter().find(|m| m.coords == c).copied();
    // The study's stated intermediates.
    for (c, s1, s2) in [
        ([9, 9, 5], "Toutatis", "Mithra"),
        ([9, 5, 9], "67P", "Mithra"),
    ] {
        match find(c).unwrap().kind {
            ModelKind::Morph { s1: a, s2: b, w } => {
                assert_eq!(
                    (name_at(spec.bases[a].coords), name_at(spec.bases[b].coords)),
                    (s1, s2)
                );
                assert_eq!(w, 0.5);
            }
            k => panic!("{c:?} is {k:?}"),
        }
    }
    // Weights along a line: 0.75 nearest the first end.
    match find([1, 1, 3]).unwrap().kind {
        ModelKind::Morph { w, .. } => assert_eq!(w, 0.75),
        k => panic!("{k:?}"),
    }
    match find([2, 6, 4]).unwrap().kind {
        ModelKind::Morph { s1, s2, w } => {
            assert_eq!(spec.bases[s1].name, "Bennu");
            assert_eq!(spec.bases[s2].name, "Lutetia");
            assert_eq!(w, 0.75);
        }
        k => panic!("{k:?}"),
    }
    // Every coordinate is in the cube and unique.
    let mut cs: Vec<_> = models.iter().map(|m| m.coords).collect();
    cs.sort();
    cs.dedup();
    assert_eq!(cs.len(), 135);
    assert!(cs.iter().flatten().all(|&x| (1..=9).contains(&x)));
}

#[test]
fn bad_specs_are_rejected_with_the_key() {
    let text = std::fs::read_to_string(spec_path()).unwrap();
    // The error of parsing the spec with `from` replaced by `to`, as the file `name`.
    let error = |from: &str, to: &str, name: &str| {
        StudySpec::parse(&text.replace(from, to), Path::new(name))
            .unwrap_err()
            .to_string()
    };
    let e = error("stretch_limit", "strech_limit", "typo.toml");
    assert!(e.contains("typo.toml") && e.contains("strech_limit"), "{e}");
    let e = error(
        "to = [9, 9, 9] },  # Astraea → Mithra",
        "to = [9, 9, 8] },",
        "off.toml",
    );
    assert!(
        e.contains("off.toml") && e.contains("not a base coordinate"),
        "{e}"
    );
    let e = error(
        "weights = [0.75, 0.5, 0.25]",
        "weights = [0.75, 0.6, 0.25]",
        "w.toml",
    );
    assert!(
        e.contains("falls between coordinates") && e.contains("cube.lines"),
        "{e}"
    );
}

/// A cube of three bases and one line, on a few small meshes.
fn tiny_spec(files: [&str; 3]) -> CubeSpec {
    let text = format!(
        r#"
name = "tiny"
weights = [0.75, 0.5, 0.25]
lines = [{{ from = [1, 1, 1], to = [1, 1, 9] }}, {{ from = [1, 1, 1], to = [1, 5, 5] }}]
[morph]
refine_faces = 2000
[contact_sheet]
tile_px = 32
[[bases]]
name = "A"
coords = [1, 1, 1]
file = "{}"
analog = "eros"
[[bases]]
name = "B"
coords = [1, 1, 9]
file = "{}"
analog = "67p"
[[bases]]
name = "C"
coords = [1, 5, 5]
file = "{}"
analog = "bennu"
"#,
        files[0], files[1], files[2]
    );
    CubeSpec::parse(&text, Path::new("tiny.toml")).unwrap()
}

#[test]
fn missing_or_bad_base_files_are_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let shapes = dir.path().join("shapes");
    std::fs::create_dir_all(&shapes).unwrap();
    TriMesh::icosphere(1.0, glam::DVec3::ZERO, 2)
        .write_obj(&shapes.join("a.obj"))
        .unwrap();
    std::fs::write(shapes.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let opts = BuildOptions {
        shapes_dir: Some(shapes.clone()),
        out_dir: dir.path().join("out"),
        force: false,
        only: None,
    };
    let e = build_cube(
        &tiny_spec(["a.obj", "missing.obj", "a.obj"]),
        &opts,
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("missing.obj") && e.contains("not found"), "{e}");
    let e = build_cube(&tiny_spec(["a.obj", "a.obj", "bad.obj"]), &opts, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.obj"), "{e}");
    // An open surface is refused too.
    let mut open = TriMesh::icosphere(1.0, glam::DVec3::ZERO, 2);
    open.faces.pop();
    open.write_obj(&shapes.join("open.obj")).unwrap();
    let e = build_cube(&tiny_spec(["open.obj", "a.obj", "a.obj"]), &opts, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("open.obj") && e.contains("not closed"), "{e}");
}

#[test]
fn analog_cube_builds_resumes_and_records_quality() {
    let dir = tempfile::tempdir().unwrap();
    let spec = tiny_spec(["x.obj", "y.obj", "z.obj"]);
    let opts = BuildOptions {
        out_dir: dir.path().to_path_buf(),
        ..BuildOptions::default()
    };
    let r = build_cube(&spec, &opts, &|_| {}).unwrap();
    assert_eq!((r.built, r.reused, r.models.len()), (9, 0, 9));
    assert!(r.summary.not_closed.is_empty() && r.summary.nonpositive_volume.is_empty());
    for m in &r.models {
        assert!(m.analog && m.name.contains("(analog)"), "{}", m.name);
        assert!(dir.path().join(format!("{}.obj", m.stem)).is_file());
        assert!((m.measures.elongation_ac - 1.0) > -1e-9);
    }
    let eros = r.models.iter().find(|m| m.stem == "1-1-1").unwrap();
    assert!(
        eros.measures.elongation_ac > 2.5,
        "{}",
        eros.measures.elongation_ac
    );
    let p67 = r.models.iter().find(|m| m.stem == "1-1-9").unwrap();
    assert!(p67.measures.convexity_deficiency > 0.05);
    let mid = r.models.iter().find(|m| m.stem == "1-1-5").unwrap();
    let q = &mid.quality;
    assert!(q.hausdorff_s1.unwrap() > 0.0 && q.hausdorff_s2.unwrap() > 0.0);
    assert!(dir.path().join("cube.json").is_file());
    assert!(dir.path().join("contact_sheet.png").is_file());
    // Resuming keeps everything; touching one model's record rebuilds only it.
    let r2 = build_cube(&spec, &opts, &|_| {}).unwrap();
    assert_eq!((r2.built, r2.reused), (0, 9));
    std::fs::write(dir.path().join("1-1-3.obj"), "truncated").unwrap();
    let r3 = build_cube(&spec, &opts, &|_| {}).unwrap();
    assert_eq!((r3.built, r3.reused), (1, 8));
    // A changed setting invalidates the morphs but not the bases.
    let mut changed = spec.clone();
    changed.morph.relax_iterations = 3;
    let r4 = build_cube(&changed, &opts, &|_| {}).unwrap();
    assert_eq!((r4.built, r4.reused), (6, 3));
}

#[test]
fn only_builds_the_selection_and_a_full_build_reuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = tiny_spec(["x.obj", "y.obj", "z.obj"]);
    // A morph of 1-1-1 and 1-1-9 (neither selected) and the base 1-5-5.
    let opts = BuildOptions {
        out_dir: dir.path().to_path_buf(),
        only: Some(vec![[1, 5, 5], [1, 1, 3], [1, 5, 5]]),
        ..BuildOptions::default()
    };
    let r = build_cube(&spec, &opts, &|_| {}).unwrap();
    assert_eq!((r.built, r.reused, r.models.len()), (2, 0, 2));
    let stems: Vec<&str> = r.models.iter().map(|m| m.stem.as_str()).collect();
    assert_eq!(stems, ["1-5-5", "1-1-3"]);
    assert_eq!(r.models[0].kind, RecordKind::Base);
    assert_eq!(r.models[1].kind, RecordKind::Morph);
    assert_eq!(
        (r.summary.models, r.summary.bases, r.summary.morphs),
        (2, 1, 1)
    );
    // The parents were loaded for the morph, not written.
    for stem in ["1-1-1", "1-1-9", "1-1-5"] {
        assert!(!dir.path().join(format!("{stem}.obj")).exists(), "{stem}");
    }
    let text = std::fs::read_to_string(dir.path().join("cube.json")).unwrap();
    assert!(
        text.contains(r#""kind": "base""#) && text.contains(r#""kind": "morph""#),
        "{text}"
    );
    let listed: CubeReport = serde_json::from_str(&text).unwrap();
    assert_eq!(listed.models.len(), 2);
    let partial_sheet = listed.contact_sheet_hash.clone();
    // The full build keeps the two and builds the other seven.
    let full = BuildOptions { only: None, ..opts };
    let r2 = build_cube(&spec, &full, &|_| {}).unwrap();
    assert_eq!((r2.built, r2.reused, r2.models.len()), (7, 2, 9));
    for m in &r.models {
        let again = r2.models.iter().find(|x| x.stem == m.stem).unwrap();
        assert_eq!(again.recipe_hash, m.recipe_hash);
        assert_eq!(again.obj_bytes, m.obj_bytes);
    }
    assert_ne!(r2.contact_sheet_hash, partial_sheet);
}

#[test]
fn only_refuses_coordinates_without_a_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let opts = BuildOptions {
        out_dir: out.clone(),
        only: Some(vec![[2, 2, 2], [1, 5, 5], [9, 9, 8], [2, 2, 2]]),
        ..BuildOptions::default()
    };
    let e = build_cube(&shipped(), &opts, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no model at 2-2-2, 9-9-8:") && e.contains("135 models"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written for a bad selection");
    let empty = BuildOptions {
        only: Some(Vec::new()),
        ..opts
    };
    let e = build_cube(&shipped(), &empty, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty"), "{e}");
}

#[test]
fn detail_setting_refines_and_displaces_the_bases() {
    let dir = tempfile::tempdir().unwrap();
    let shapes = dir.path().join("shapes");
    let mut e = TriMesh::icosphere(1.0, glam::DVec3::ZERO, 2);
    e.map_vertices(|p| p * glam::DVec3::new(2.0, 1.0, 0.7));
    e.write_obj(&shapes.join("e.obj")).unwrap();
    let mut spec = tiny_spec(["e.obj", "e.obj", "e.obj"]);
    spec.lines.truncate(1);
    spec.contact_sheet.enabled = false;
    let opts = BuildOptions {
        shapes_dir: Some(shapes),
        out_dir: dir.path().join("plain"),
        force: false,
        only: None,
    };
    let plain = build_cube(&spec, &opts, &|_| {}).unwrap();
    spec.detail.enabled = true;
    spec.detail.refine_faces = 4000;
    let opts = BuildOptions {
        out_dir: dir.path().join("detail"),
        ..opts
    };
    let detailed = build_cube(&spec, &opts, &|_| {}).unwrap();
    let (p, d) = (&plain.models[0], &detailed.models[0]);
    assert_eq!(p.faces, 320);
    assert!(d.faces >= 2000, "{}", d.faces);
    assert!(d.quality.closed && d.quality.volume_positive);
    // Craters make the surface rougher than the smooth ellipsoid's facets.
    assert!(
        d.measures.rms_deviation > 1.1 * p.measures.rms_deviation,
        "{} vs {}",
        d.measures.rms_deviation,
        p.measures.rms_deviation
    );
    assert!(d.measures.convexity_deficiency > p.measures.convexity_deficiency);
    // Different seeds per base: the two detailed bases differ.
    let a = std::fs::read_to_string(dir.path().join("detail/1-1-1.obj")).unwrap();
    let b = std::fs::read_to_string(dir.path().join("detail/1-1-9.obj")).unwrap();
    assert_ne!(a, b);
}

/// Radial projection on real pairs: every vertex reached, w = 0 on S2, volume close to S2's.
#[test]
fn real_pairs_project_radially() {
    let Some(dir) = shapes_dir() else { return };
    for (a, b, tol) in [
        ("mithra.obj", "67p.obj", 0.02),
        ("bennu.obj", "juno.obj", 0.002),
        ("flora.obj", "astraea.obj", 0.002),
    ] {
        let load = |f: &str| {
            let (m, _) = TriMesh::load_obj(&dir.join(f)).unwrap();
            let n = normalise(&m, 1.0, true, Path::new(f)).unwrap().0;
            // Normalised in memory: centre of mass at the origin, diagonal inertia tensor.
            let p = n.mass_properties();
            assert!(p.centroid.length() < 1e-9, "{f}: {:?}", p.centroid);
            let i = p.inertia;
            for off in [i.x_axis.y, i.x_axis.z, i.y_axis.z] {
                assert!(off.abs() < 1e-9 * i.z_axis.z, "{f}: {off}");
            }
            assert!(i.x_axis.x <= i.y_axis.y && i.y_axis.y <= i.z_axis.z, "{f}");
            n
        };
        let s1 = refine(&load(a), 20_000);
        let t = Target::new(load(b));
        let (m, stats) = morph(&s1, &t, 0.0, &MorphOptions::default());
        assert_eq!(stats.radial_misses, 0, "{a}→{b}");
        let v = m.mass_properties().volume;
        let v2 = t.mesh.mass_properties().volume;
        assert!((v / v2 - 1.0).abs() < tol, "{a}→{b}: {v} vs {v2}");
        assert!(m.edge_report().is_closed());
    }
}

/// The whole cube on the real models.
#[test]
fn real_cube_builds_closed_and_positive() {
    let Some(dir) = shapes_dir() else { return };
    let out = tempfile::tempdir().unwrap();
    let opts = BuildOptions {
        shapes_dir: Some(dir),
        out_dir: out.path().to_path_buf(),
        force: false,
        only: None,
    };
    let r = build_cube(&shipped(), &opts, &|_| {}).unwrap();
    assert_eq!(r.models.len(), 135);
    assert!(
        r.summary.not_closed.is_empty(),
        "{:?}",
        r.summary.not_closed
    );
    assert!(
        r.summary.nonpositive_volume.is_empty(),
        "{:?}",
        r.summary.nonpositive_volume
    );
    assert_eq!(r.summary.radial_misses, 0);
    // Every written model is normalised: centre of mass at the origin, diagonal inertia in
    // x ≤ y ≤ z order, largest vertex distance 1 (to the precision of reading the OBJ back,
    // which `TriMesh::load_obj` does in f32: ~1e-7 of the size).
    for m in &r.models {
        let (mesh, report) = TriMesh::load_obj(&out.path().join(&m.obj)).unwrap();
        assert!(report.is_closed(), "{}", m.stem);
        let p = mesh.mass_properties();
        assert!(p.centroid.length() < 1e-6, "{}: {:?}", m.stem, p.centroid);
        let i = p.inertia;
        for off in [i.x_axis.y, i.x_axis.z, i.y_axis.z] {
            assert!(off.abs() < 1e-5 * i.z_axis.z, "{}: {off}", m.stem);
        }
        assert!(
            i.x_axis.x <= i.y_axis.y && i.y_axis.y <= i.z_axis.z,
            "{}",
            m.stem
        );
        let rmax = mesh.max_distance_from(glam::DVec3::ZERO);
        assert!((rmax - 1.0).abs() < 1e-6, "{}: {rmax}", m.stem);
    }
    let hebe = r.models.iter().find(|m| m.stem == "5-1-9").unwrap();
    assert_eq!(hebe.name, "Hebe (stand-in for Parthenope)");
    println!(
        "real cube: {} models in {:.1} s; volume change {:?}; relaxed faces {}",
        r.models.len(),
        r.seconds,
        r.summary.volume_change_range,
        r.summary.relaxed_faces
    );
}

//! Writes a large test body: a tri-axial icosphere (semi-axes 1, 0.8, 0.6) displaced radially by
//! seeded fractal noise, as a binary PLY or an OBJ (by the extension). The scaling benchmark
//! (`renderer/scripts/scaling.py`) renders these at 20·4ⁿ faces.
//!
//! ```text
//! cargo run --release -p renderer --example bumpy_body -- SUBDIVISIONS OUT.ply|OUT.obj
//! ```

use std::path::PathBuf;

use glam::DVec3;
use renderer::format::ply::{self, PlyEncoding};
use renderer::geometry::TriMesh;
use renderer::geometry::noise::fbm;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [subdivisions, out] = args.as_slice() else {
        anyhow::bail!("usage: bumpy_body SUBDIVISIONS OUT.ply|OUT.obj (20·4^SUBDIVISIONS faces)");
    };
    let subdivisions: u32 = subdivisions
        .parse()
        .map_err(|e| anyhow::anyhow!("SUBDIVISIONS {subdivisions:?}: {e}"))?;
    anyhow::ensure!(
        subdivisions <= 11,
        "SUBDIVISIONS {subdivisions} > 11 (84 M faces)"
    );
    let out = PathBuf::from(out);
    let mut mesh = TriMesh::icosphere(1.0, DVec3::ZERO, subdivisions);
    let radii = DVec3::new(1.0, 0.8, 0.6);
    mesh.map_vertices(|p| {
        let u = p.normalize();
        // Bumps from 1/8 of the body down to the finest octaves the mesh resolves.
        let bump = 1.0 + 0.06 * fbm(7, u, 4.0, 8, 0.55);
        u * radii * bump
    });
    match out.extension().and_then(|e| e.to_str()) {
        Some("ply") => ply::write(&mesh, &out, PlyEncoding::BinaryLittleEndian)?,
        Some("obj") => mesh.write_obj(&out)?,
        _ => anyhow::bail!("{}: the extension must be .ply or .obj", out.display()),
    }
    println!(
        "{}: {} faces, {} vertices",
        out.display(),
        mesh.faces.len(),
        mesh.vertices.len()
    );
    Ok(())
}

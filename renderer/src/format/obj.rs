//! Wavefront OBJ meshes: the reader (through `tobj`, polygons fanned into triangles) and the
//! writer the shape-cube tools save their models with.

use std::io::Write;
use std::path::Path;

use glam::DVec3;

use crate::error::{RenderError, Result};
use crate::geometry::{MeshReport, TriMesh};
use crate::output::write_atomically;

/// Parses Wavefront OBJ text: [`TriMesh::parse_obj`].
pub fn parse(bytes: &[u8], origin: &Path) -> Result<(TriMesh, MeshReport)> {
    TriMesh::parse_obj(bytes, origin)
}

impl TriMesh {
    /// Loads a Wavefront OBJ (polygons are triangulated) and checks it as [`TriMesh::new`] does.
    pub fn load_obj(path: &Path) -> Result<(TriMesh, MeshReport)> {
        if !path.is_file() {
            return Err(RenderError::mesh(path, "mesh file not found"));
        }
        let bytes = std::fs::read(path).map_err(|e| RenderError::io(path, e))?;
        Self::parse_obj(&bytes, path)
    }

    /// Parses Wavefront OBJ text (`v` and `f` statements; polygons are fanned into triangles,
    /// other statements and material libraries ignored) and checks it as [`TriMesh::new`]
    /// does. `origin` names the file in errors.
    pub fn parse_obj(bytes: &[u8], origin: &Path) -> Result<(TriMesh, MeshReport)> {
        let path = origin;
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _) = tobj::load_obj_buf(&mut &bytes[..], &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| {
            let at = obj_error_line(bytes, &e)
                .map(|(n, line)| format!(" at line {n}: `{line}`"))
                .unwrap_or_default();
            RenderError::mesh(path, format!("cannot parse OBJ: {e}{at}"))
        })?;
        let mut vertices = Vec::new();
        let mut faces = Vec::new();
        for model in &models {
            let m = &model.mesh;
            let base = u32::try_from(vertices.len())
                .map_err(|_| RenderError::mesh(path, "more than 2³² vertices"))?;
            vertices.extend(
                m.positions
                    .chunks_exact(3)
                    .map(|p| DVec3::new(p[0], p[1], p[2])),
            );
            for f in m.indices.chunks_exact(3) {
                let face = [f[0], f[1], f[2]].map(|i| base.checked_add(i));
                match face {
                    [Some(a), Some(b), Some(c)] => faces.push([a, b, c]),
                    _ => return Err(RenderError::mesh(path, "a face index overflows")),
                }
            }
        }
        if faces.is_empty() {
            return Err(RenderError::mesh(path, "OBJ file contains no faces"));
        }
        Self::new(vertices, faces, path)
    }

    /// Writes the mesh as OBJ (`v` and 1-based `f` lines), atomically.
    pub fn write_obj(&self, path: &Path) -> Result<()> {
        let mut text = String::with_capacity(self.vertices.len() * 40 + self.faces.len() * 24);
        use std::fmt::Write as _;
        for v in &self.vertices {
            let _ = writeln!(text, "v {:.9} {:.9} {:.9}", v.x, v.y, v.z);
        }
        for f in &self.faces {
            let _ = writeln!(text, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
        }
        write_atomically(path, |w| w.write_all(text.as_bytes()))
    }
}

/// The first line of an OBJ text that shows the parse error `e` (tobj does not say where),
/// numbered from 1 and cut to 80 characters.
fn obj_error_line(bytes: &[u8], e: &tobj::LoadError) -> Option<(usize, String)> {
    use tobj::LoadError as E;
    let numbers = |words: &[&str], min: usize, max: usize| {
        (min..=max).contains(&words.len()) && words.iter().all(|w| w.parse::<f64>().is_ok())
    };
    let index = |w: &str| {
        w.split('/')
            .next()
            .is_some_and(|i| i.parse::<i64>().is_ok_and(|i| i != 0))
    };
    type LineCheck<'a> = &'a dyn Fn(&[&str]) -> bool;
    let (keyword, bad): (&str, LineCheck) = match e {
        E::PositionParseError => ("v", &|w| !numbers(w, 3, 7)),
        E::NormalParseError => ("vn", &|w| !numbers(w, 3, 3)),
        E::TexcoordParseError => ("vt", &|w| !numbers(w, 1, 3)),
        E::FaceParseError | E::InvalidPolygon => {
            ("f", &|w| w.len() < 3 || !w.iter().all(|w| index(w)))
        }
        _ => return None,
    };
    String::from_utf8_lossy(bytes)
        .lines()
        .enumerate()
        .find(|(_, line)| {
            let words: Vec<&str> = line.split_whitespace().collect();
            words.first() == Some(&keyword) && bad(&words[1..])
        })
        .map(|(n, line)| (n + 1, line.trim().chars().take(80).collect()))
}

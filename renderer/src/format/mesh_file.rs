//! Which reader a mesh file gets: chosen by its extension, then checked against its content.
//!
//! | extension | format | reader |
//! | --- | --- | --- |
//! | `.obj` | Wavefront OBJ | [`super::obj`] |
//! | `.ply` | Stanford PLY, ASCII or binary | [`super::ply`] |
//! | `.icq` | Gaskell ICQ | [`super::icq`] |
//! | `.tab`, `.txt`, `.dat`, `.plt`, `.ver` | vertex/facet table (or an ICQ grid) | [`super::plate_table`] |
//!
//! Extensions are case-insensitive. The content must agree with the extension: an `.obj`
//! that starts with `ply` or holds NUL bytes, a `.ply` without the `ply` magic, or a table in
//! none of the known layouts is an error that says so, never a misread mesh. Lengths are in
//! the scene's `units`, whatever the format.

use std::path::Path;

use crate::error::{RenderError, Result};
use crate::geometry::{MeshReport, TriMesh};

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY.
    Ply,
    /// Gaskell ICQ.
    Icq,
    /// A vertex/facet (plate) table.
    Table,
}

/// The extensions read, as listed in errors.
pub const EXTENSIONS: &str = ".obj, .ply, .icq, or a vertex/facet table .tab/.txt/.dat/.plt/.ver";

impl MeshFormat {
    /// The format named by `path`'s extension, if it is one of the known ones.
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => MeshFormat::Obj,
            "ply" => MeshFormat::Ply,
            "icq" => MeshFormat::Icq,
            "tab" | "txt" | "dat" | "plt" | "ver" => MeshFormat::Table,
            _ => return None,
        })
    }
}

/// Reads and checks the mesh at `path` in the format its extension names.
pub fn read_mesh(path: &Path) -> Result<(TriMesh, MeshReport)> {
    if path.is_dir() {
        return Err(RenderError::mesh(path, "is a directory, not a mesh file"));
    }
    if !path.is_file() {
        return Err(RenderError::mesh(path, "mesh file not found"));
    }
    let format = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|e| RenderError::io(path, e))?;
    parse_mesh(&bytes, format, path)
}

/// The format of `path`, or an error naming the extensions that are read.
pub fn format_of(path: &Path) -> Result<MeshFormat> {
    MeshFormat::from_path(path).ok_or_else(|| {
        RenderError::mesh(path, format!("unknown mesh format: expected {EXTENSIONS}"))
    })
}

/// Parses mesh bytes in `format`, checking that the content is of that format; `origin`
/// names the file in errors.
pub fn parse_mesh(
    bytes: &[u8],
    format: MeshFormat,
    origin: &Path,
) -> Result<(TriMesh, MeshReport)> {
    match format {
        MeshFormat::Obj => {
            if bytes.starts_with(b"ply") {
                return Err(RenderError::mesh(
                    origin,
                    "the file is PLY, not OBJ: name it .ply",
                ));
            }
            if bytes.contains(&0) {
                return Err(RenderError::mesh(
                    origin,
                    "not a text OBJ file (it holds NUL bytes)",
                ));
            }
            super::obj::parse(bytes, origin)
        }
        MeshFormat::Ply => super::ply::parse(bytes, origin),
        MeshFormat::Icq => super::icq::parse(bytes, origin),
        MeshFormat::Table => super::plate_table::parse(bytes, origin),
    }
}

impl TriMesh {
    /// Loads a mesh file in the format its extension names (OBJ, PLY, ICQ or a vertex/facet
    /// table: this module) and checks it as [`TriMesh::new`] does.
    pub fn load(path: &Path) -> Result<(TriMesh, MeshReport)> {
        read_mesh(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extension_chooses_and_the_content_must_agree() {
        assert_eq!(
            MeshFormat::from_path(Path::new("a/B.PLY")),
            Some(MeshFormat::Ply)
        );
        assert_eq!(
            MeshFormat::from_path(Path::new("x.ver")),
            Some(MeshFormat::Table)
        );
        assert_eq!(MeshFormat::from_path(Path::new("x.stl")), None);
        let ply = b"ply\nformat ascii 1.0\nend_header\n";
        let e = parse_mesh(ply, MeshFormat::Obj, Path::new("m.obj")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.obj: the file is PLY, not OBJ: name it .ply"
        );
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let e = parse_mesh(obj, MeshFormat::Ply, Path::new("m.ply")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.ply: PLY: not a PLY file (it does not start with `ply`)"
        );
        let (m, report) = parse_mesh(obj, MeshFormat::Table, Path::new("m.tab")).unwrap();
        assert_eq!(m.faces.len(), 1);
        assert_eq!(report.boundary_edges, 3);
        let e = format_of(Path::new("m.stl")).unwrap_err().to_string();
        assert!(
            e.starts_with("m.stl: unknown mesh format: expected .obj, .ply"),
            "{e}"
        );
    }
}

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
    check_memory(path, format)?;
    let bytes = std::fs::read(path).map_err(|e| RenderError::io(path, e))?;
    parse_mesh(&bytes, format, path)
}

/// Peak bytes of memory a render takes per face of its model: the mesh (vertices and
/// indices, 24 B), the face normals (16 B), the BVH with its triangles and the builder's
/// scratch (about 200 B), the horizon map (4 B, 8 B with its face groups, 24 B while they are
/// sorted) and the image's share. Measured: 1.46 GB of resident memory at 5.2 M faces (a
/// 131 MB binary PLY, 1024² pixels), 278 B per face, rounded up.
pub const PEAK_BYTES_PER_FACE: u64 = 300;

/// Bytes of text per face of a text mesh file, at the fewest: an OBJ of 5.2 M faces written
/// with nine decimals takes 40 B per face (a vertex line per two faces, a face line), and
/// files with fewer digits about 30. A text file's face count is estimated from its size.
pub const MIN_TEXT_BYTES_PER_FACE: u64 = 25;

/// What a model's render is estimated to need before its file is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FootprintEstimate {
    /// Faces: declared by a PLY header, else estimated from the file's size.
    pub faces: u64,
    /// Whether `faces` is the header's count (else the size's estimate).
    pub declared: bool,
    /// Bytes at the peak: the file read whole, and [`PEAK_BYTES_PER_FACE`] per face.
    pub bytes: u64,
}

/// The estimated footprint of rendering the model at `path`, from its PLY header or its size.
pub fn estimate_footprint(path: &Path, format: MeshFormat) -> Result<FootprintEstimate> {
    let size = std::fs::metadata(path)
        .map_err(|e| RenderError::io(path, e))?
        .len();
    let (faces, declared) = match format {
        MeshFormat::Ply => {
            use std::io::Read;
            let mut head = Vec::new();
            std::fs::File::open(path)
                .and_then(|f| {
                    f.take(super::ply::HEADER_BYTES as u64)
                        .read_to_end(&mut head)
                })
                .map_err(|e| RenderError::io(path, e))?;
            let (faces, _) = super::ply::declared_counts(&head, path)?;
            (faces as u64, true)
        }
        // ICQ (q ≤ 512) and tables are text: at most a face per MIN_TEXT_BYTES_PER_FACE.
        MeshFormat::Obj | MeshFormat::Icq | MeshFormat::Table => {
            (size / MIN_TEXT_BYTES_PER_FACE, false)
        }
    };
    Ok(FootprintEstimate {
        faces,
        declared,
        bytes: size.saturating_add(faces.saturating_mul(PEAK_BYTES_PER_FACE)),
    })
}

/// The machine's available memory (`MemAvailable` of `/proc/meminfo`), bytes; `None` where
/// the kernel does not say.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

fn parse_mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_ascii_whitespace().skip(1);
    let kib: u64 = words.next()?.parse().ok()?;
    (words.next() == Some("kB")).then(|| kib.saturating_mul(1024))
}

/// Refuses a model whose [`estimate_footprint`] exceeds the machine's available memory,
/// before anything of it is allocated, with an error naming the file, the estimate and what
/// is available. Passes where the available memory is not known.
pub fn check_memory(path: &Path, format: MeshFormat) -> Result<()> {
    let estimate = estimate_footprint(path, format)?;
    let Some(available) = available_memory() else {
        return Ok(());
    };
    refuse_over(path, estimate, available)
}

fn refuse_over(path: &Path, estimate: FootprintEstimate, available: u64) -> Result<()> {
    if estimate.bytes <= available {
        return Ok(());
    }
    let gb = |b: u64| b as f64 / 1e9;
    let faces = if estimate.declared {
        format!("{} faces declared by its header", estimate.faces)
    } else {
        format!("about {} faces from its size", estimate.faces)
    };
    Err(RenderError::mesh(
        path,
        format!(
            "the model would need about {:.1} GB ({faces}, {PEAK_BYTES_PER_FACE} B each, and the \
             file) but only {:.1} GB of memory is available (MemAvailable): not loaded",
            gb(estimate.bytes),
            gb(available)
        ),
    ))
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
    fn available_memory_reads_meminfo_and_an_estimate_over_it_is_refused() {
        let meminfo = "MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   2000000 kB\n";
        assert_eq!(parse_mem_available(meminfo), Some(2_048_000_000));
        assert_eq!(parse_mem_available("MemTotal: 1 kB\n"), None);
        let path = Path::new("big.obj");
        let estimate = |faces| FootprintEstimate {
            faces,
            declared: false,
            bytes: faces * PEAK_BYTES_PER_FACE,
        };
        assert!(refuse_over(path, estimate(1000), 1 << 30).is_ok());
        let e = refuse_over(path, estimate(10_000_000), 1 << 30)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "big.obj: the model would need about 3.0 GB (about 10000000 faces from its size, \
             300 B each, and the file) but only 1.1 GB of memory is available (MemAvailable): \
             not loaded"
        );
    }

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

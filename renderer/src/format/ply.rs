//! The Stanford PLY polygon format (ASCII, binary little-endian and binary big-endian), as the
//! 3D Asteroid Catalogue and DAMIT publish shape models.
//!
//! A PLY file is a text header (`ply`, `format ENCODING 1.0`, then `element NAME COUNT` lines
//! each followed by its `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME`
//! lines, `comment`/`obj_info` lines anywhere, `end_header`) and a body holding every
//! element's rows in header order. The mesh is the `vertex` element's `x`, `y`, `z` and the
//! `face` element's `vertex_indices` (or `vertex_index`) lists, indices from 0; a polygon of
//! n ≥ 3 corners becomes the fan (0, k, k+1), k = 1 … n−2, which keeps its winding. Every
//! other element and property is read (to stay in step) and ignored.
//!
//! The reader is hand-written with strict bounds rather than taken from a crate: a count in
//! the header is checked against the bytes that are left before anything is allocated (each
//! binary row needs at least its fixed size, each ASCII value at least two bytes), so a header
//! claiming 10⁹ vertices is an error, not an allocation, and every malformed value is an error
//! naming the element, the row and the property.

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec3;

use crate::error::{RenderError, Result};
use crate::geometry::{MeshReport, TriMesh};
use crate::output::write_atomically;

/// How a PLY body is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Whitespace-separated decimal text.
    Ascii,
    /// Packed binary, least significant byte first.
    BinaryLittleEndian,
    /// Packed binary, most significant byte first.
    BinaryBigEndian,
}

impl PlyEncoding {
    fn header_name(self) -> &'static str {
        match self {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// The largest header read (real headers are a few hundred bytes).
const MAX_HEADER_BYTES: usize = 1 << 16;
/// The most properties one element may declare.
const MAX_PROPERTIES: usize = 256;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar {
        name: String,
        ty: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }

    /// The fewest bytes one value of this property takes in the body.
    fn min_bytes(&self, encoding: PlyEncoding) -> usize {
        match (encoding, self) {
            (PlyEncoding::Ascii, _) => 2,
            (_, Property::Scalar { ty, .. }) => ty.size(),
            (_, Property::List { count, .. }) => count.size(),
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

struct Header {
    encoding: PlyEncoding,
    elements: Vec<Element>,
    body_start: usize,
}

fn err(origin: &Path, message: impl Into<String>) -> RenderError {
    RenderError::mesh(origin, format!("PLY: {}", message.into()))
}

fn parse_header(bytes: &[u8], origin: &Path) -> Result<Header> {
    if !bytes.starts_with(b"ply\n") && !bytes.starts_with(b"ply\r\n") {
        return Err(err(origin, "not a PLY file (it does not start with `ply`)"));
    }
    let end = bytes
        .windows(b"\nend_header".len())
        .take(MAX_HEADER_BYTES)
        .position(|w| w == b"\nend_header")
        .map(|at| at + 1)
        .ok_or_else(|| {
            err(
                origin,
                format!("no `end_header` line in the first {MAX_HEADER_BYTES} bytes"),
            )
        })?;
    let mut body_start = end + b"end_header".len();
    match bytes.get(body_start..) {
        Some([b'\r', b'\n', ..]) => body_start += 2,
        Some([b'\n', ..]) => body_start += 1,
        _ => return Err(err(origin, "`end_header` is not followed by a line break")),
    }
    let text = std::str::from_utf8(&bytes[..end])
        .map_err(|_| err(origin, "the header is not ASCII text"))?;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let line_no = n + 1;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", kind, version] => {
                if encoding.is_some() {
                    return Err(err(
                        origin,
                        format!("header line {line_no}: a second `format`"),
                    ));
                }
                if *version != "1.0" {
                    return Err(err(
                        origin,
                        format!("header line {line_no}: format version {version}, expected 1.0"),
                    ));
                }
                encoding = Some(match *kind {
                    "ascii" => PlyEncoding::Ascii,
                    "binary_little_endian" => PlyEncoding::BinaryLittleEndian,
                    "binary_big_endian" => PlyEncoding::BinaryBigEndian,
                    other => {
                        return Err(err(
                            origin,
                            format!("header line {line_no}: unknown format `{other}`"),
                        ));
                    }
                });
            }
            ["element", name, count] => {
                let count: usize = count.parse().map_err(|_| {
                    err(
                        origin,
                        format!("header line {line_no}: element count `{count}` is not a count"),
                    )
                })?;
                if elements.iter().any(|e| e.name == *name) {
                    return Err(err(
                        origin,
                        format!("header line {line_no}: element `{name}` is declared twice"),
                    ));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let element = elements.last_mut().ok_or_else(|| {
                    err(
                        origin,
                        format!("header line {line_no}: property before any element"),
                    )
                })?;
                let scalar = |t: &str| {
                    Scalar::parse(t).ok_or_else(|| {
                        err(origin, format!("header line {line_no}: unknown type `{t}`"))
                    })
                };
                let property = match rest {
                    ["list", count, item, name] => {
                        let count = scalar(count)?;
                        if !count.is_integer() {
                            return Err(err(
                                origin,
                                format!(
                                    "header line {line_no}: a list count must be an integer type"
                                ),
                            ));
                        }
                        Property::List {
                            name: name.to_string(),
                            count,
                            item: scalar(item)?,
                        }
                    }
                    [ty, name] => Property::Scalar {
                        name: name.to_string(),
                        ty: scalar(ty)?,
                    },
                    _ => {
                        return Err(err(
                            origin,
                            format!("header line {line_no}: malformed property line `{line}`"),
                        ));
                    }
                };
                if element
                    .properties
                    .iter()
                    .any(|p| p.name() == property.name())
                {
                    return Err(err(
                        origin,
                        format!(
                            "header line {line_no}: property `{}` of `{}` is declared twice",
                            property.name(),
                            element.name
                        ),
                    ));
                }
                if element.properties.len() >= MAX_PROPERTIES {
                    return Err(err(
                        origin,
                        format!(
                            "element `{}` has over {MAX_PROPERTIES} properties",
                            element.name
                        ),
                    ));
                }
                element.properties.push(property);
            }
            _ => {
                return Err(err(
                    origin,
                    format!("header line {line_no}: unexpected `{line}`"),
                ));
            }
        }
    }
    let encoding = encoding.ok_or_else(|| err(origin, "the header has no `format` line"))?;
    Ok(Header {
        encoding,
        elements,
        body_start,
    })
}

/// Reads values from a PLY body, ASCII or binary.
struct Body<'a> {
    bytes: &'a [u8],
    at: usize,
    encoding: PlyEncoding,
}

impl Body<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// The next ASCII token, or `None` at the end.
    fn token(&mut self) -> Option<&[u8]> {
        let b = self.bytes;
        while self.at < b.len() && b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        let start = self.at;
        while self.at < b.len() && !b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start).then(|| &b[start..self.at])
    }

    /// The next value of type `ty`, as f64 (exact for every PLY integer type).
    fn value(&mut self, ty: Scalar) -> std::result::Result<f64, String> {
        if self.encoding == PlyEncoding::Ascii {
            let token = self.token().ok_or("the file ends early")?;
            let text = std::str::from_utf8(token).map_err(|_| "a value is not ASCII text")?;
            let value = if ty.is_integer() {
                text.parse::<i64>()
                    .map(|v| v as f64)
                    .map_err(|_| format!("`{text}` is not an integer"))?
            } else {
                text.parse::<f64>()
                    .map_err(|_| format!("`{text}` is not a number"))?
            };
            let (lo, hi) = match ty {
                Scalar::I8 => (i8::MIN as f64, i8::MAX as f64),
                Scalar::U8 => (0.0, u8::MAX as f64),
                Scalar::I16 => (i16::MIN as f64, i16::MAX as f64),
                Scalar::U16 => (0.0, u16::MAX as f64),
                Scalar::I32 => (i32::MIN as f64, i32::MAX as f64),
                Scalar::U32 => (0.0, u32::MAX as f64),
                Scalar::F32 | Scalar::F64 => return Ok(value),
            };
            if !(lo..=hi).contains(&value) {
                return Err(format!("{text} is out of range for its type"));
            }
            return Ok(value);
        }
        let n = ty.size();
        let raw = self
            .bytes
            .get(self.at..self.at + n)
            .ok_or("the file ends early")?;
        self.at += n;
        let mut buf = [0u8; 8];
        buf[..n].copy_from_slice(raw);
        if self.encoding == PlyEncoding::BinaryBigEndian {
            buf[..n].reverse();
        }
        let b2 = [buf[0], buf[1]];
        let b4 = [buf[0], buf[1], buf[2], buf[3]];
        Ok(match ty {
            Scalar::I8 => buf[0] as i8 as f64,
            Scalar::U8 => buf[0] as f64,
            Scalar::I16 => i16::from_le_bytes(b2) as f64,
            Scalar::U16 => u16::from_le_bytes(b2) as f64,
            Scalar::I32 => i32::from_le_bytes(b4) as f64,
            Scalar::U32 => u32::from_le_bytes(b4) as f64,
            Scalar::F32 => f32::from_le_bytes(b4) as f64,
            Scalar::F64 => f64::from_le_bytes(buf),
        })
    }
}

/// The `face` and `vertex` counts a PLY header declares (0 for an element it lacks), from the
/// file's first bytes (at least its header): what the mesh will take before any row is read.
pub fn declared_counts(head: &[u8], origin: &Path) -> Result<(usize, usize)> {
    let header = parse_header(head, origin)?;
    let count = |name: &str| {
        header
            .elements
            .iter()
            .find(|e| e.name == name)
            .map_or(0, |e| e.count)
    };
    Ok((count("face"), count("vertex")))
}

/// How many bytes of a PLY file [`declared_counts`] needs at most.
pub const HEADER_BYTES: usize = MAX_HEADER_BYTES + b"end_header\r\n".len();

/// Parses a PLY file's bytes into a checked mesh (see the module docs); `origin` names the
/// file in errors.
pub fn parse(bytes: &[u8], origin: &Path) -> Result<(TriMesh, MeshReport)> {
    let header = parse_header(bytes, origin)?;
    let mut body = Body {
        bytes,
        at: header.body_start,
        encoding: header.encoding,
    };
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut saw_vertex = false;
    let mut saw_face = false;
    for element in &header.elements {
        let row_bytes: usize = element
            .properties
            .iter()
            .map(|p| p.min_bytes(header.encoding))
            .sum();
        if row_bytes == 0 && element.count > 0 {
            return Err(err(
                origin,
                format!("element `{}` has rows but no properties", element.name),
            ));
        }
        let room = body.remaining().checked_div(row_bytes).unwrap_or(0);
        if element.count > room {
            return Err(err(
                origin,
                format!(
                    "the header declares {} `{}` rows but the file has room for at most {room}",
                    element.count, element.name
                ),
            ));
        }
        let position = |name: &str| {
            element
                .properties
                .iter()
                .position(|p| matches!(p, Property::Scalar { name: n, .. } if n == name))
        };
        let is_vertex = element.name == "vertex";
        let is_face = element.name == "face";
        let xyz = if is_vertex {
            saw_vertex = true;
            match (position("x"), position("y"), position("z")) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => {
                    return Err(err(
                        origin,
                        "the `vertex` element lacks a scalar `x`, `y` or `z` property",
                    ));
                }
            }
        } else {
            None
        };
        let index_list = if is_face {
            saw_face = true;
            let k = element
                .properties
                .iter()
                .position(|p| {
                    matches!(p, Property::List { name, .. }
                        if name == "vertex_indices" || name == "vertex_index")
                })
                .ok_or_else(|| {
                    err(
                        origin,
                        "the `face` element lacks a `vertex_indices` list property",
                    )
                })?;
            if let Property::List { item, .. } = &element.properties[k]
                && !item.is_integer()
            {
                return Err(err(
                    origin,
                    "face vertex indices must be of an integer type",
                ));
            }
            Some(k)
        } else {
            None
        };
        if is_vertex {
            vertices.reserve_exact(element.count);
        }
        if is_face {
            faces.reserve(element.count);
        }
        let mut scalars = vec![0.0f64; element.properties.len()];
        let mut polygon: Vec<u32> = Vec::new();
        for row in 0..element.count {
            let at_row = |m: String, p: &str| {
                err(
                    origin,
                    format!("`{}` row {}, property `{p}`: {m}", element.name, row + 1),
                )
            };
            for (k, property) in element.properties.iter().enumerate() {
                match property {
                    Property::Scalar { name, ty } => {
                        scalars[k] = body.value(*ty).map_err(|m| at_row(m, name))?;
                    }
                    Property::List { name, count, item } => {
                        let n = body.value(*count).map_err(|m| at_row(m, name))?;
                        if n < 0.0 {
                            return Err(at_row(format!("negative list length {n}"), name));
                        }
                        let n = n as usize;
                        let min = if header.encoding == PlyEncoding::Ascii {
                            2
                        } else {
                            item.size()
                        };
                        if n > body.remaining() / min + 1 {
                            return Err(at_row(
                                format!("list length {n} is longer than the rest of the file"),
                                name,
                            ));
                        }
                        let keep = index_list == Some(k);
                        if keep {
                            polygon.clear();
                        }
                        for _ in 0..n {
                            let v = body.value(*item).map_err(|m| at_row(m, name))?;
                            if keep {
                                if v < 0.0 || v > u32::MAX as f64 {
                                    return Err(at_row(
                                        format!("vertex index {v} is out of range"),
                                        name,
                                    ));
                                }
                                polygon.push(v as u32);
                            }
                        }
                        if keep {
                            if n < 3 {
                                return Err(at_row(
                                    format!("a face needs at least 3 vertices, this one has {n}"),
                                    name,
                                ));
                            }
                            faces.extend(
                                (1..n - 1).map(|c| [polygon[0], polygon[c], polygon[c + 1]]),
                            );
                        }
                    }
                }
            }
            if let Some([x, y, z]) = xyz {
                vertices.push(DVec3::new(scalars[x], scalars[y], scalars[z]));
            }
        }
    }
    if !saw_vertex || !saw_face {
        return Err(err(
            origin,
            "the file needs a `vertex` and a `face` element",
        ));
    }
    if header.encoding == PlyEncoding::Ascii {
        if body.token().is_some() {
            return Err(err(origin, "data after the last element"));
        }
    } else if body.remaining() > 0 {
        return Err(err(
            origin,
            format!("{} bytes after the last element", body.remaining()),
        ));
    }
    if faces.is_empty() {
        return Err(err(origin, "the file contains no faces"));
    }
    TriMesh::new(vertices, faces, origin)
}

/// The mesh as a PLY file: `vertex` (double `x`, `y`, `z`) and `face` (`uchar` count, `int`
/// `vertex_indices`) elements. ASCII values are written in the shortest form that reads back
/// to the same `f64`, so every encoding round-trips exactly.
pub fn to_bytes(mesh: &TriMesh, encoding: PlyEncoding) -> Vec<u8> {
    let mut header = String::new();
    let _ = write!(
        header,
        "ply\nformat {} 1.0\ncomment written by shapecube\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        encoding.header_name(),
        mesh.vertices.len(),
        mesh.faces.len()
    );
    let mut out = header.into_bytes();
    match encoding {
        PlyEncoding::Ascii => {
            let mut text = String::with_capacity(mesh.vertices.len() * 60);
            for v in &mesh.vertices {
                let _ = writeln!(text, "{} {} {}", v.x, v.y, v.z);
            }
            for f in &mesh.faces {
                let _ = writeln!(text, "3 {} {} {}", f[0], f[1], f[2]);
            }
            out.extend_from_slice(text.as_bytes());
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let big = encoding == PlyEncoding::BinaryBigEndian;
            let f64_bytes = |x: f64| {
                if big {
                    x.to_be_bytes()
                } else {
                    x.to_le_bytes()
                }
            };
            let i32_bytes = |x: i32| {
                if big {
                    x.to_be_bytes()
                } else {
                    x.to_le_bytes()
                }
            };
            for v in &mesh.vertices {
                for c in [v.x, v.y, v.z] {
                    out.extend_from_slice(&f64_bytes(c));
                }
            }
            for f in &mesh.faces {
                out.push(3);
                for &i in f {
                    out.extend_from_slice(&i32_bytes(i as i32));
                }
            }
        }
    }
    out
}

/// Writes the mesh as a PLY file ([`to_bytes`]), atomically.
pub fn write(mesh: &TriMesh, path: &Path, encoding: PlyEncoding) -> Result<()> {
    let bytes = to_bytes(mesh, encoding);
    write_atomically(path, |w| std::io::Write::write_all(w, &bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> TriMesh {
        crate::geometry::mesh::corner_tetrahedron(1.0)
    }

    #[test]
    fn every_encoding_round_trips_exactly() {
        let m = tetra();
        for e in [
            PlyEncoding::Ascii,
            PlyEncoding::BinaryLittleEndian,
            PlyEncoding::BinaryBigEndian,
        ] {
            let (back, report) = parse(&to_bytes(&m, e), Path::new("t.ply")).unwrap();
            assert_eq!(back, m, "{e:?}");
            assert!(report.is_closed());
        }
    }

    #[test]
    fn polygons_are_fanned_and_extra_properties_skipped() {
        let text = "ply\nformat ascii 1.0\ncomment a unit square, two ways\n\
            element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
            property uchar red\nelement face 1\nproperty list uchar int vertex_indices\n\
            property float quality\nelement edge 1\nproperty int vertex1\nproperty int vertex2\n\
            end_header\n0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3 0.5\n0 1\n";
        let (m, report) = parse(text.as_bytes(), Path::new("q.ply")).unwrap();
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(report.boundary_edges, 4);
    }

    #[test]
    fn huge_counts_and_bad_values_are_errors_naming_the_problem() {
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n\
            property float x\nproperty float y\nproperty float z\nelement face 0\n\
            property list uchar int vertex_indices\nend_header\n";
        let e = parse(huge.as_bytes(), Path::new("h.ply"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "h.ply: PLY: the header declares 1000000000 `vertex` rows but the file has room \
             for at most 0"
        );
        let bad = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0\n1 0 0\n0 zebra 0\n3 0 1 2\n";
        let e = parse(bad.as_bytes(), Path::new("b.ply"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "b.ply: PLY: `vertex` row 3, property `y`: `zebra` is not a number"
        );
        let e = parse(b"solid x\n", Path::new("s.ply"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a PLY file"), "{e}");
        let mut short = to_bytes(&tetra(), PlyEncoding::BinaryBigEndian);
        short.truncate(short.len() - 3);
        let e = parse(&short, Path::new("t.ply")).unwrap_err().to_string();
        assert!(e.contains("ends early"), "{e}");
    }
}

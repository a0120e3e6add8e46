//! Plain vertex/facet ("plate") tables, the form radar and Thomas plate models and many PDS
//! shape-model bundles use (`.tab`, `.txt`, `.dat`, `.plt`, `.ver`).
//!
//! Three layouts are read, told apart by their content:
//!
//! * **vertex-facet** (`v x y z` lines, then `f i j k` lines, indices from 1; SPICE `mkdsk`
//!   input type 3, e.g. the NEAR Eros and Hayabusa Itokawa plate models on PDS SBN): this *is*
//!   OBJ syntax, and is read by the OBJ reader.
//! * **plate-vertex** (`mkdsk` type 1, the Thomas and radar models): a line `NV`, NV lines
//!   `id x y z`, a line `NP`, NP lines `id i j k`; ids count from 1 and must run 1, 2, 3, …
//! * **ver** (`mkdsk` type 2, Rosetta OSIRIS): a line `NV NP`, NV lines `x y z`, then per plate
//!   a line `3` and a line `i j k`, indices from 1.
//!
//! A Gaskell ICQ table saved as `.tab` is recognised too ([`super::icq::looks_like_icq`]) and
//! read as ICQ. Counts are checked against the lines that are left before anything is
//! allocated.

use std::path::Path;

use glam::DVec3;

use crate::error::{RenderError, Result};
use crate::geometry::{MeshReport, TriMesh};

fn err(origin: &Path, message: impl Into<String>) -> RenderError {
    RenderError::mesh(origin, format!("plate table: {}", message.into()))
}

/// Which layout a table has (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableLayout {
    /// `v x y z` / `f i j k` lines (OBJ syntax).
    VertexFacet,
    /// `NV`, `id x y z` × NV, `NP`, `id i j k` × NP.
    PlateVertex,
    /// `NV NP`, `x y z` × NV, (`3`, `i j k`) × NP.
    Ver,
    /// Gaskell's ICQ grid.
    Icq,
}

/// The non-empty lines of the table, numbered from 1, split into words.
struct Lines<'a> {
    lines: Vec<(usize, Vec<&'a str>)>,
    at: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        let lines = text
            .lines()
            .enumerate()
            .map(|(n, l)| (n + 1, l.split_ascii_whitespace().collect::<Vec<_>>()))
            .filter(|(_, w)| !w.is_empty() && !w[0].starts_with('#'))
            .collect();
        Lines { lines, at: 0 }
    }

    fn left(&self) -> usize {
        self.lines.len() - self.at
    }

    fn next(&mut self, origin: &Path, what: &str) -> Result<(usize, Vec<&'a str>)> {
        let (n, words) = self
            .lines
            .get(self.at)
            .ok_or_else(|| err(origin, format!("the file ends before {what}")))?;
        self.at += 1;
        Ok((*n, words.clone()))
    }

    /// `count` lines `k a b c` with `k` counting from 1, each `what` (`vertex`, `plate`) read
    /// from its `a b c` by `read`.
    fn numbered<T>(
        &mut self,
        origin: &Path,
        count: usize,
        what: &str,
        read: impl Fn(&Path, usize, &[&str]) -> Result<T>,
    ) -> Result<Vec<T>> {
        let (last, id) = (format!("the last {what}"), format!("a {what} id"));
        let mut out = Vec::with_capacity(count);
        for k in 1..=count {
            let (n, w) = self.next(origin, &last)?;
            expect_words(origin, n, &w, 4)?;
            if number::<usize>(origin, n, w[0], &id)? != k {
                return Err(err(origin, format!("line {n}: expected {what} id {k}")));
            }
            out.push(read(origin, n, &w[1..])?);
        }
        Ok(out)
    }

    /// Refuses a line after the last plate.
    fn end(&mut self, origin: &Path) -> Result<()> {
        if self.left() > 0 {
            let (n, _) = self.next(origin, "")?;
            return Err(err(origin, format!("line {n}: data after the last plate")));
        }
        Ok(())
    }
}

fn number<T: std::str::FromStr>(origin: &Path, line: usize, word: &str, what: &str) -> Result<T> {
    word.parse()
        .map_err(|_| err(origin, format!("line {line}: `{word}` is not {what}")))
}

fn count(origin: &Path, line: usize, word: &str, lines_each: usize, left: usize) -> Result<usize> {
    let n: usize = number(origin, line, word, "a count")?;
    if n > left / lines_each {
        return Err(err(
            origin,
            format!("line {line}: the count {n} is more than the {left} lines left can hold"),
        ));
    }
    Ok(n)
}

fn xyz(origin: &Path, line: usize, words: &[&str]) -> Result<DVec3> {
    let mut p = [0.0; 3];
    for (c, w) in p.iter_mut().zip(words) {
        *c = number(origin, line, w, "a number")?;
    }
    Ok(DVec3::from_array(p))
}

fn plate(origin: &Path, line: usize, words: &[&str]) -> Result<[u32; 3]> {
    let mut f = [0u32; 3];
    for (k, w) in f.iter_mut().zip(words) {
        let i: u32 = number(origin, line, w, "a vertex number")?;
        *k = i
            .checked_sub(1)
            .ok_or_else(|| err(origin, format!("line {line}: vertex numbers count from 1")))?;
    }
    Ok(f)
}

fn expect_words(origin: &Path, line: usize, words: &[&str], n: usize) -> Result<()> {
    if words.len() != n {
        return Err(err(
            origin,
            format!("line {line}: expected {n} values, got {}", words.len()),
        ));
    }
    Ok(())
}

/// The layout of a table, from its first lines (`None` when it is none of them).
pub fn layout(bytes: &[u8]) -> Option<TableLayout> {
    let text = std::str::from_utf8(bytes).ok()?;
    let mut lines = text
        .lines()
        .map(|l| l.split_ascii_whitespace().collect::<Vec<_>>())
        .filter(|w| !w.is_empty() && !w[0].starts_with('#'));
    let first = lines.next()?;
    if matches!(first[0], "v" | "f") {
        return Some(TableLayout::VertexFacet);
    }
    let second = lines.next()?;
    match (first.len(), second.len()) {
        (1, 4) => Some(TableLayout::PlateVertex),
        (2, 3) => Some(TableLayout::Ver),
        (1, 3) if super::icq::looks_like_icq(bytes) => Some(TableLayout::Icq),
        _ => None,
    }
}

/// Parses a plate table's bytes into a checked mesh, whichever layout it has.
pub fn parse(bytes: &[u8], origin: &Path) -> Result<(TriMesh, MeshReport)> {
    let layout = layout(bytes).ok_or_else(|| {
        err(
            origin,
            "not a vertex/facet table: expected `v`/`f` lines, `NV` then `id x y z` lines, \
             `NV NP` then `x y z` lines, or an ICQ grid",
        )
    })?;
    let text = || std::str::from_utf8(bytes).map_err(|_| err(origin, "not text (invalid UTF-8)"));
    let (vertices, faces) = match layout {
        TableLayout::VertexFacet => return TriMesh::parse_obj(bytes, origin),
        TableLayout::Icq => return super::icq::parse(bytes, origin),
        TableLayout::PlateVertex => {
            let mut lines = Lines::new(text()?);
            let (n, w) = lines.next(origin, "the vertex count")?;
            let nv = count(origin, n, w[0], 1, lines.left())?;
            let vertices = lines.numbered(origin, nv, "vertex", xyz)?;
            let (n, w) = lines.next(origin, "the plate count")?;
            expect_words(origin, n, &w, 1)?;
            let np = count(origin, n, w[0], 1, lines.left())?;
            let faces = lines.numbered(origin, np, "plate", plate)?;
            lines.end(origin)?;
            (vertices, faces)
        }
        TableLayout::Ver => {
            let mut lines = Lines::new(text()?);
            let (n, w) = lines.next(origin, "the counts")?;
            let nv = count(origin, n, w[0], 1, lines.left())?;
            let np = count(origin, n, w[1], 2, lines.left() - nv)?;
            let mut vertices = Vec::with_capacity(nv);
            for _ in 0..nv {
                let (n, w) = lines.next(origin, "the last vertex")?;
                expect_words(origin, n, &w, 3)?;
                vertices.push(xyz(origin, n, &w)?);
            }
            let mut faces = Vec::with_capacity(np);
            for _ in 0..np {
                let (n, w) = lines.next(origin, "the last plate")?;
                if w != ["3"] {
                    return Err(err(
                        origin,
                        format!("line {n}: expected `3` (a plate's corner count)"),
                    ));
                }
                let (n, w) = lines.next(origin, "the last plate")?;
                expect_words(origin, n, &w, 3)?;
                faces.push(plate(origin, n, &w)?);
            }
            lines.end(origin)?;
            (vertices, faces)
        }
    };
    if faces.is_empty() {
        return Err(err(origin, "the table contains no plates"));
    }
    TriMesh::new(vertices, faces, origin)
}

/// The mesh as a plate-vertex table (`mkdsk` type 1, ids from 1), exact decimals.
pub fn to_plate_vertex_text(mesh: &TriMesh) -> String {
    use std::fmt::Write as _;
    let mut t = String::with_capacity(mesh.vertices.len() * 64 + mesh.faces.len() * 32);
    let _ = writeln!(t, "{}", mesh.vertices.len());
    for (k, v) in mesh.vertices.iter().enumerate() {
        let _ = writeln!(t, "{} {} {} {}", k + 1, v.x, v.y, v.z);
    }
    let _ = writeln!(t, "{}", mesh.faces.len());
    for (k, f) in mesh.faces.iter().enumerate() {
        let _ = writeln!(t, "{} {} {} {}", k + 1, f[0] + 1, f[1] + 1, f[2] + 1);
    }
    t
}

/// The mesh as a `ver` table (`mkdsk` type 2, indices from 1), exact decimals.
pub fn to_ver_text(mesh: &TriMesh) -> String {
    use std::fmt::Write as _;
    let mut t = String::with_capacity(mesh.vertices.len() * 60 + mesh.faces.len() * 32);
    let _ = writeln!(t, "{} {}", mesh.vertices.len(), mesh.faces.len());
    for v in &mesh.vertices {
        let _ = writeln!(t, "{} {} {}", v.x, v.y, v.z);
    }
    for f in &mesh.faces {
        let _ = writeln!(t, "3\n{} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> TriMesh {
        crate::geometry::mesh::corner_tetrahedron(1.5)
    }

    #[test]
    fn each_layout_is_recognised_and_reads_back() {
        let m = tetra();
        let o = Path::new("t.tab");
        for (text, want) in [
            (to_plate_vertex_text(&m), TableLayout::PlateVertex),
            (to_ver_text(&m), TableLayout::Ver),
        ] {
            assert_eq!(layout(text.as_bytes()), Some(want));
            assert_eq!(parse(text.as_bytes(), o).unwrap().0, m);
        }
        let vf = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1.5\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
        assert_eq!(layout(vf.as_bytes()), Some(TableLayout::VertexFacet));
        let (back, report) = parse(vf.as_bytes(), o).unwrap();
        assert!(report.is_closed());
        assert!((back.mass_properties().volume - 0.25).abs() < 1e-12);
    }

    #[test]
    fn bad_tables_are_errors() {
        let o = Path::new("p.tab");
        let e = |t: &str| parse(t.as_bytes(), o).unwrap_err().to_string();
        assert_eq!(
            e("1000000000\n1 0 0 0\n"),
            "p.tab: plate table: line 1: the count 1000000000 is more than the 1 lines left can hold"
        );
        assert!(e("2 1\n0 0 0\n1 0 0\n3\n1 2 0\n").contains("vertex numbers count from 1"));
        assert!(e("hello world\n").contains("not a vertex/facet table"));
    }

    #[test]
    fn a_misnumbered_or_overlong_table_is_an_error_naming_the_line() {
        let o = Path::new("p.tab");
        let e = |t: &str| parse(t.as_bytes(), o).unwrap_err().to_string();
        let pv = to_plate_vertex_text(&tetra());
        let ver = to_ver_text(&tetra());
        let last_plate = pv.lines().last().unwrap().to_owned();
        for (text, message) in [
            (
                pv.replacen("\n2 ", "\n3 ", 1),
                "line 3: expected vertex id 2",
            ),
            (
                pv.replace(&last_plate, &last_plate.replacen('4', "5", 1)),
                "line 10: expected plate id 4",
            ),
            (
                pv.replace(&last_plate, &last_plate.replacen('4', "x", 1)),
                "line 10: `x` is not a plate id",
            ),
            (
                pv.clone() + "5 0 0 0\n",
                "line 11: data after the last plate",
            ),
            (
                ver.clone() + "1 2 3\n",
                "line 14: data after the last plate",
            ),
        ] {
            assert_eq!(e(&text), format!("p.tab: plate table: {message}"), "{text}");
        }
    }
}

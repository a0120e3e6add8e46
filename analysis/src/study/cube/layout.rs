//! The layout of the cube: which model sits at which coordinate and how it is made.
//!
//! Intermediates lie on lines between two bases: for a weight `w` on the first end `A`, the
//! model sits at `A + (1 − w)·(B − A)` (it must be a whole coordinate) and is
//! `w·A ⊕ (1 − w)·B`.
//!
//! This module knows the grid only (coordinates, lines, weights), not the cube spec: the spec
//! ([`super::spec`]) builds on it and checks its layout with [`expand`].

use serde::{Deserialize, Serialize};

/// A cube coordinate `(layer, row, column)`, each 1..=9.
pub type Coord = [u8; 3];

/// A line from one base to another; intermediates keep the topology of `from` and carry the
/// weights on `from`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// The first end (S1).
    pub from: Coord,
    /// The second end (S2).
    pub to: Coord,
}

/// How one model of the cube is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelKind {
    /// A base model: index into the bases (the spec's
    /// [`bases`](super::spec::CubeSpec::bases), in order).
    Base(usize),
    /// `w·S1 ⊕ (1 − w)·S2` with S1, S2 indices into the bases.
    Morph {
        /// The first end (topology donor, weight `w`).
        s1: usize,
        /// The second end.
        s2: usize,
        /// The weight on S1.
        w: f64,
    },
}

/// One model: its coordinate and recipe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelPlan {
    /// Cube coordinate `(layer, row, column)`.
    pub coords: Coord,
    /// How it is made.
    pub kind: ModelKind,
}

impl ModelPlan {
    /// The file stem `l-r-c`.
    pub fn stem(&self) -> String {
        stem(self.coords)
    }
}

/// The file stem `l-r-c` of a coordinate.
pub fn stem(c: Coord) -> String {
    format!("{}-{}-{}", c[0], c[1], c[2])
}

/// Expands bases (their coordinates, in spec order), lines and weights into the list of models
/// (bases first, then intermediates line by line), checking that line ends are bases,
/// positions are whole coordinates and no two models share a coordinate.
pub fn expand(
    bases: &[Coord],
    lines: &[LineSpec],
    weights: &[f64],
) -> Result<Vec<ModelPlan>, String> {
    let base_at = |c: Coord| bases.iter().position(|&b| b == c);
    let mut out: Vec<ModelPlan> = bases
        .iter()
        .enumerate()
        .map(|(i, &coords)| ModelPlan {
            coords,
            kind: ModelKind::Base(i),
        })
        .collect();
    for (li, line) in lines.iter().enumerate() {
        let s1 = base_at(line.from)
            .ok_or_else(|| format!("line {}: {:?} is not a base coordinate", li + 1, line.from))?;
        let s2 = base_at(line.to)
            .ok_or_else(|| format!("line {}: {:?} is not a base coordinate", li + 1, line.to))?;
        if s1 == s2 {
            return Err(format!("line {}: both ends are {:?}", li + 1, line.from));
        }
        for &w in weights {
            let mut c = [0u8; 3];
            for (k, ck) in c.iter_mut().enumerate() {
                let a = line.from[k] as f64;
                let b = line.to[k] as f64;
                let x = a + (1.0 - w) * (b - a);
                if (x - x.round()).abs() > 1e-9 {
                    return Err(format!(
                        "line {} ({:?} → {:?}): weight {w} falls between coordinates",
                        li + 1,
                        line.from,
                        line.to
                    ));
                }
                *ck = x.round() as u8;
            }
            out.push(ModelPlan {
                coords: c,
                kind: ModelKind::Morph { s1, s2, w },
            });
        }
    }
    let mut seen = std::collections::HashMap::new();
    for m in &out {
        if let Some(prev) = seen.insert(m.coords, *m) {
            return Err(format!(
                "two models at {:?}: {:?} and {:?}",
                m.coords, prev.kind, m.kind
            ));
        }
    }
    Ok(out)
}

/// The study's rules for the lines, for a cube whose bases sit at the centre `(l, 5, 5)` and
/// the four corners of layers 1, 5 and 9: in each layer the four square edges and the four
/// centre-to-corner diagonals; the vertical edges between corresponding corners of layers 1–5
/// and 5–9; each corner of layer 5 to the centre of layer 1; each corner of layer 9 to the
/// centre of layer 5. The first end of each line is the one with the smaller coordinates
/// (lexicographic), which gives the study's Toutatis–Mithra at (9,9,5) and 67P–Mithra at
/// (9,5,9). 40 lines.
pub fn standard_lines() -> Vec<LineSpec> {
    let corners = [(1u8, 1u8), (1, 9), (9, 1), (9, 9)];
    let ordered = |a: Coord, b: Coord| {
        if a <= b {
            LineSpec { from: a, to: b }
        } else {
            LineSpec { from: b, to: a }
        }
    };
    let mut lines = Vec::new();
    for l in [1u8, 5, 9] {
        for (a, b) in [
            ((1, 1), (1, 9)),
            ((1, 1), (9, 1)),
            ((1, 9), (9, 9)),
            ((9, 1), (9, 9)),
        ] {
            lines.push(ordered([l, a.0, a.1], [l, b.0, b.1]));
        }
        for (r, c) in corners {
            lines.push(ordered([l, r, c], [l, 5, 5]));
        }
    }
    for (lo, hi) in [(1u8, 5u8), (5, 9)] {
        for (r, c) in corners {
            lines.push(ordered([lo, r, c], [hi, r, c]));
        }
    }
    for (r, c) in corners {
        lines.push(ordered([1, 5, 5], [5, r, c]));
    }
    for (r, c) in corners {
        lines.push(ordered([5, 5, 5], [9, r, c]));
    }
    lines
}

/// Parses a list of coordinates as given on a command line: items separated by commas, each
/// either `l-r-c` (`1-5-5`) or three comma-separated numbers (`1,5,5`); the forms may be mixed
/// (`1-5-5,9,9,5`). Each number must be within 1..=9. Spaces around items are ignored.
pub fn parse_coords(text: &str) -> Result<Vec<Coord>, String> {
    let number = |t: &str| -> Result<u8, String> {
        match t.trim().parse::<u8>() {
            Ok(n) if (1..=9).contains(&n) => Ok(n),
            _ => Err(format!(
                "`{}` in `{text}` is not a coordinate number (1..=9)",
                t.trim()
            )),
        }
    };
    let incomplete = |p: &[u8]| {
        format!(
            "`{}` in `{text}` is not a coordinate: give l-r-c or l,r,c",
            p.iter().map(u8::to_string).collect::<Vec<_>>().join(",")
        )
    };
    let mut out = Vec::new();
    let mut pending: Vec<u8> = Vec::new();
    for item in text.split(',') {
        let item = item.trim();
        if item.is_empty() {
            return Err(format!("empty item in coordinate list `{text}`"));
        }
        if item.contains('-') {
            if !pending.is_empty() {
                return Err(incomplete(&pending));
            }
            let parts: Vec<&str> = item.split('-').collect();
            if parts.len() != 3 {
                return Err(format!(
                    "`{item}` in `{text}` is not a coordinate: give l-r-c or l,r,c"
                ));
            }
            out.push([number(parts[0])?, number(parts[1])?, number(parts[2])?]);
        } else {
            pending.push(number(item)?);
            if pending.len() == 3 {
                out.push([pending[0], pending[1], pending[2]]);
                pending.clear();
            }
        }
    }
    if !pending.is_empty() {
        return Err(incomplete(&pending));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_lists_parse_in_both_forms() {
        assert_eq!(parse_coords("1-5-5").unwrap(), vec![[1, 5, 5]]);
        assert_eq!(parse_coords("1,5,5").unwrap(), vec![[1, 5, 5]]);
        assert_eq!(
            parse_coords(" 1-5-5, 9,9,5 ,2-6-4").unwrap(),
            vec![[1, 5, 5], [9, 9, 5], [2, 6, 4]]
        );
    }

    #[test]
    fn bad_coordinate_lists_are_refused_clearly() {
        for (text, says) in [
            ("", "empty item"),
            ("1-5-5,", "empty item"),
            ("1-5", "not a coordinate"),
            ("1-5-5-5", "not a coordinate"),
            ("1,5", "`1,5` in `1,5` is not a coordinate"),
            ("1,5,1-1-1", "`1,5` in"),
            ("0-5-5", "`0`"),
            ("1-x-5", "`x`"),
            ("1-5-10", "`10`"),
        ] {
            let e = parse_coords(text).unwrap_err();
            assert!(e.contains(says), "{text:?}: {e}");
        }
    }

    #[test]
    fn expand_checks_the_layout() {
        let bases = [[1, 1, 1], [1, 1, 9]];
        let line = [LineSpec {
            from: [1, 1, 1],
            to: [1, 1, 9],
        }];
        let m = expand(&bases, &line, &[0.75, 0.5, 0.25]).unwrap();
        let cs: Vec<Coord> = m.iter().map(|m| m.coords).collect();
        assert_eq!(cs, [[1, 1, 1], [1, 1, 9], [1, 1, 3], [1, 1, 5], [1, 1, 7]]);
        assert!(
            expand(&bases, &line, &[0.6])
                .unwrap_err()
                .contains("falls between")
        );
        let off = [LineSpec {
            from: [1, 1, 1],
            to: [1, 1, 8],
        }];
        assert!(
            expand(&bases, &off, &[0.5])
                .unwrap_err()
                .contains("not a base")
        );
        // Two lines through the same point.
        let both = [line[0], line[0]];
        assert!(
            expand(&bases, &both, &[0.5])
                .unwrap_err()
                .contains("two models")
        );
    }
}

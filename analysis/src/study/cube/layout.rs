//! The layout of the cube: which model sits at which coordinate and how it is made.
//!
//! Intermediates lie on lines between two bases: for a weight `w` on the first end `A`, the
//! model sits at `A + (1 − w)·(B − A)` (it must be a whole coordinate) and is
//! `w·A ⊕ (1 − w)·B`.

use super::spec::{Coord, CubeSpec, LineSpec};

/// How one model of the cube is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelKind {
    /// A base model: index into [`CubeSpec::bases`].
    Base(usize),
    /// `w·S1 ⊕ (1 − w)·S2` with S1, S2 indices into [`CubeSpec::bases`].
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
        format!("{}-{}-{}", self.coords[0], self.coords[1], self.coords[2])
    }
}

/// Expands the spec into the list of models (bases first, then intermediates line by line),
/// checking that line ends are bases, positions are whole coordinates and no two models share
/// a coordinate.
pub fn plan(spec: &CubeSpec) -> Result<Vec<ModelPlan>, String> {
    let base_at = |c: Coord| spec.bases.iter().position(|b| b.coords == c);
    let mut out: Vec<ModelPlan> = spec
        .bases
        .iter()
        .enumerate()
        .map(|(i, b)| ModelPlan {
            coords: b.coords,
            kind: ModelKind::Base(i),
        })
        .collect();
    for (li, line) in spec.lines.iter().enumerate() {
        let s1 = base_at(line.from)
            .ok_or_else(|| format!("line {}: {:?} is not a base coordinate", li + 1, line.from))?;
        let s2 = base_at(line.to)
            .ok_or_else(|| format!("line {}: {:?} is not a base coordinate", li + 1, line.to))?;
        if s1 == s2 {
            return Err(format!("line {}: both ends are {:?}", li + 1, line.from));
        }
        for &w in &spec.weights {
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

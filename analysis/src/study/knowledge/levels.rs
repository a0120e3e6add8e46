//! The knowledge levels of one model: what CbC assumes about the body, from the true model to
//! the sphere of its volume, and the a-priori errors of the true model's attitude and range.
//!
//! For the model at cell `c` of the cube:
//! - `true`: its own model;
//! - `decimated`: its model decimated to `decimate_fraction` of the faces ([`super::decimate`]);
//! - `layer-`, `layer+`, `row-`, `row+`, `column-`, `column+`: its neighbours, the first model
//!   of the cube one or more steps from `c` along each of the cube's six directions (the cube's
//!   models sit on lines, so the next cell along an axis is often empty; a direction with no
//!   model before the cube's face is left out);
//! - `corner`: the base model at its layer's nearest corner (`row, column ∈ {1, 9}`), other
//!   than the model itself; for a cell of a layer without bases (2–4, 6–8), the nearest corner
//!   base of any layer; ties go to the lowest layer, row, column;
//! - `ellipsoid`, `sphere`: the ellipsoid of its inertia and the sphere of its volume
//!   ([`crate::methods::cbc::ShapeModel::substitute`]);
//! - `attitude-D`: the true model, its attitude off by `D` degrees about a seeded axis;
//! - `range-S`: the true model, the a-priori range `S` times the true one.

use serde::{Deserialize, Serialize};

use super::spec::KnowledgeSpec;
use crate::study::cube::spec::Coord;

/// What a level changes of the true knowledge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assumed {
    /// The true model.
    True,
    /// The true model, decimated.
    Decimated,
    /// The model of another cell.
    Cell(Coord),
    /// The ellipsoid of the true model's inertia.
    Ellipsoid,
    /// The sphere of the true model's volume.
    Sphere,
}

/// One knowledge level of one model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// Its name, the same for every model (`true`, `row+`, `attitude-5`, …).
    pub label: String,
    /// The assumed model.
    pub assumed: Assumed,
    /// The a-priori attitude error, degrees.
    pub attitude_error_deg: f64,
    /// The a-priori range over the true one.
    pub range_scale: f64,
}

impl Level {
    fn shape(label: &str, assumed: Assumed) -> Level {
        Level {
            label: label.into(),
            assumed,
            attitude_error_deg: 0.0,
            range_scale: 1.0,
        }
    }

    /// Whether the level changes the shape (else the geometry of the true model).
    pub fn is_shape_level(&self) -> bool {
        self.label == "true" || (self.attitude_error_deg == 0.0 && self.range_scale == 1.0)
    }
}

/// A short form of a number for a label: `5`, `1.05`.
pub fn number_label(x: f64) -> String {
    let s = format!("{x:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The first model of `cells` from `c` along each of the six directions, labelled.
pub fn neighbours(c: Coord, cells: &[Coord]) -> Vec<(String, Coord)> {
    let mut out = Vec::new();
    for (axis, name) in ["layer", "row", "column"].iter().enumerate() {
        for (sign, s) in [(-1i32, "-"), (1, "+")] {
            let mut p = [c[0] as i32, c[1] as i32, c[2] as i32];
            loop {
                p[axis] += sign;
                if !(1..=9).contains(&p[axis]) {
                    break;
                }
                let q = [p[0] as u8, p[1] as u8, p[2] as u8];
                if cells.contains(&q) {
                    out.push((format!("{name}{s}"), q));
                    break;
                }
            }
        }
    }
    out
}

/// The nearest corner base of a layer square other than `c` (module doc), if any.
pub fn nearest_corner(c: Coord, bases: &[Coord]) -> Option<Coord> {
    let d2 = |b: &Coord| {
        (0..3)
            .map(|k| (b[k] as i32 - c[k] as i32).pow(2))
            .sum::<i32>()
    };
    let mut corners: Vec<Coord> = bases
        .iter()
        .copied()
        .filter(|b| [1, 9].contains(&b[1]) && [1, 9].contains(&b[2]) && *b != c)
        .collect();
    if corners.iter().any(|b| b[0] == c[0]) {
        corners.retain(|b| b[0] == c[0]);
    }
    corners.sort_by_key(|b| (d2(b), *b));
    corners.first().copied()
}

/// Every level of the model at `c`, in the report's order.
pub fn levels(k: &KnowledgeSpec, c: Coord, cells: &[Coord], bases: &[Coord]) -> Vec<Level> {
    let mut out = vec![
        Level::shape("true", Assumed::True),
        Level::shape("decimated", Assumed::Decimated),
    ];
    for (label, cell) in neighbours(c, cells) {
        out.push(Level::shape(&label, Assumed::Cell(cell)));
    }
    if let Some(corner) = nearest_corner(c, bases) {
        out.push(Level::shape("corner", Assumed::Cell(corner)));
    }
    out.push(Level::shape("ellipsoid", Assumed::Ellipsoid));
    out.push(Level::shape("sphere", Assumed::Sphere));
    for &a in &k.attitude_errors_deg {
        out.push(Level {
            attitude_error_deg: a,
            ..Level::shape(&format!("attitude-{}", number_label(a)), Assumed::True)
        });
    }
    for &s in &k.range_scales {
        out.push(Level {
            range_scale: s,
            ..Level::shape(&format!("range-{}", number_label(s)), Assumed::True)
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_are_the_first_models_along_each_axis() {
        let cells = [
            [1, 5, 5],
            [1, 9, 5],
            [1, 5, 1],
            [5, 5, 5],
            [1, 4, 4],
            [3, 5, 5],
        ];
        let n = neighbours([1, 5, 5], &cells);
        assert_eq!(
            n,
            vec![
                ("layer+".to_string(), [3, 5, 5]),
                ("row+".to_string(), [1, 9, 5]),
                ("column-".to_string(), [1, 5, 1]),
            ]
        );
    }

    #[test]
    fn the_nearest_corner_is_another_base() {
        let bases = [
            [1, 1, 1],
            [1, 1, 9],
            [1, 9, 1],
            [1, 9, 9],
            [1, 5, 5],
            [5, 1, 1],
        ];
        assert_eq!(nearest_corner([1, 5, 5], &bases), Some([1, 1, 1]));
        assert_eq!(nearest_corner([1, 1, 1], &bases), Some([1, 1, 9]));
        assert_eq!(nearest_corner([4, 2, 2], &bases), Some([5, 1, 1]));
        assert_eq!(number_label(1.05), "1.05");
        assert_eq!(number_label(15.0), "15");
    }
}

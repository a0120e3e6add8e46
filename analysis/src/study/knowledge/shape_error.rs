//! How far an assumed shape model is from the true one, after aligning their centres of mass:
//! the volume IoU and the symmetric Hausdorff distance.
//!
//! **Volume IoU** `|A ∩ B| / |A ∪ B|` on a grid of lines parallel to x: the box of both models'
//! y–z extents is cut into `n × n` equal cells, and through each cell one line runs at a point
//! drawn uniformly inside the cell (seeded). Along a line, each closed mesh's inside is a set
//! of intervals (its crossings with the line, sorted, taken in pairs), so the lengths of the
//! intersection and the union are exact along x; the estimate is stratified Monte Carlo over
//! y–z only. A line whose crossings with a mesh are odd in number (it grazed an edge) is
//! dropped for both meshes and counted. With `n = 384` the volume of a unit sphere's
//! icosphere comes out within 0.05 % and the IoU of two nested spheres within 0.001 of the
//! exact ratio (tests below).
//!
//! **Hausdorff distance** `max(sup_a d(a, B), sup_b d(b, A))`, each side over the mesh's
//! vertices and `samples` points drawn uniformly by area on its surface (seeded), the
//! distance to the other surface exact (closest point through a BVH,
//! [`renderer::geometry::ClosestPoint`]). The distance to a surface is 1-Lipschitz, so a
//! sampled side falls short of the true supremum by at most the distance from the worst point
//! to its nearest sample: about `sqrt(area / samples)`, 0.02 radii for a normalised model
//! (area ≈ 8) at 20 000 samples. Both figures are in units of the normalisation radius (the
//! models' largest vertex distance).

use glam::DVec3;
use renderer::geometry::measures::one_sided_hausdorff_bounded;
use renderer::geometry::{ClosestPoint, TriMesh};
use serde::{Deserialize, Serialize};

/// The distance of an assumed shape from the true one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeError {
    /// Volume IoU after aligning the centres of mass (1: the same solid).
    pub iou: f64,
    /// Symmetric Hausdorff distance after aligning the centres of mass, radii.
    pub hausdorff: f64,
    /// Lines of the IoU grid dropped because they grazed an edge.
    pub dropped_lines: usize,
}

/// The IoU and Hausdorff distance of `assumed` from `truth` (module doc), in units of `radius`.
pub fn shape_error(
    truth: &TriMesh,
    assumed: &TriMesh,
    radius: f64,
    lines: usize,
    samples: usize,
    seed: u64,
) -> ShapeError {
    let a = centred(truth);
    let b = centred(assumed);
    let (iou, dropped_lines) = volume_iou(&a, &b, lines, seed);
    let hausdorff =
        if a == b {
            0.0
        } else {
            let (ca, cb) = (ClosestPoint::build(&a), ClosestPoint::build(&b));
            let pa = surface_points(&a, samples, seed);
            let pb = surface_points(&b, samples, seed ^ 0x9e37_79b9_7f4a_7c15);
            one_sided_hausdorff_bounded(&pa, &cb, |_| f64::INFINITY)
                .max(one_sided_hausdorff_bounded(&pb, &ca, |_| f64::INFINITY))
        };
    ShapeError {
        iou,
        hausdorff: hausdorff / radius,
        dropped_lines,
    }
}

/// `mesh` moved so that its centre of mass is at the origin.
fn centred(mesh: &TriMesh) -> TriMesh {
    let c = mesh.mass_properties().centroid;
    let mut m = mesh.clone();
    m.map_vertices(|x| x - c);
    m
}

/// A uniform number in `[0, 1)` from `seed` and `k`.
fn unit(seed: u64, k: &[u64]) -> f64 {
    (renderer::sampling::hash(seed, k) >> 11) as f64 / (1u64 << 53) as f64
}

/// The mesh's vertices and `n` points drawn uniformly by area on its surface.
fn surface_points(mesh: &TriMesh, n: usize, seed: u64) -> Vec<DVec3> {
    let mut cumulative = Vec::with_capacity(mesh.faces.len());
    let mut total = 0.0;
    for f in 0..mesh.faces.len() {
        let [p, q, r] = mesh.triangle(f);
        total += 0.5 * (q - p).cross(r - p).length();
        cumulative.push(total);
    }
    let mut points = mesh.vertices.clone();
    if total <= 0.0 {
        return points;
    }
    for k in 0..n as u64 {
        let target = unit(seed, &[k, 0]) * total;
        let f = cumulative
            .partition_point(|&c| c <= target)
            .min(mesh.faces.len() - 1);
        let [p, q, r] = mesh.triangle(f);
        let (mut s, mut t) = (unit(seed, &[k, 1]), unit(seed, &[k, 2]));
        if s + t > 1.0 {
            (s, t) = (1.0 - s, 1.0 - t);
        }
        points.push(p + s * (q - p) + t * (r - p));
    }
    points
}

/// The grid of lines parallel to x through the y–z box `[lo, hi]`: `n × n` cells, one line
/// each at a seeded point inside it.
struct LineGrid {
    n: usize,
    lo: [f64; 2],
    cell: [f64; 2],
    points: Vec<[f64; 2]>,
}

impl LineGrid {
    fn new(lo: [f64; 2], hi: [f64; 2], n: usize, seed: u64) -> LineGrid {
        let cell = [(hi[0] - lo[0]) / n as f64, (hi[1] - lo[1]) / n as f64];
        let points = (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                [
                    lo[0] + (i as f64 + unit(seed, &[k as u64, 10])) * cell[0],
                    lo[1] + (j as f64 + unit(seed, &[k as u64, 11])) * cell[1],
                ]
            })
            .collect();
        LineGrid {
            n,
            lo,
            cell,
            points,
        }
    }

    /// Per line, the sorted x of its crossings with `mesh`.
    fn crossings(&self, mesh: &TriMesh) -> Vec<Vec<f64>> {
        let mut out = vec![Vec::new(); self.n * self.n];
        let cell_of = |x: f64, axis: usize| ((x - self.lo[axis]) / self.cell[axis]).floor();
        for f in 0..mesh.faces.len() {
            let [p, q, r] = mesh.triangle(f);
            let (ymin, ymax) = (p.y.min(q.y).min(r.y), p.y.max(q.y).max(r.y));
            let (zmin, zmax) = (p.z.min(q.z).min(r.z), p.z.max(q.z).max(r.z));
            let last = (self.n - 1) as f64;
            let i0 = cell_of(ymin, 0).clamp(0.0, last) as usize;
            let i1 = cell_of(ymax, 0).clamp(0.0, last) as usize;
            let j0 = cell_of(zmin, 1).clamp(0.0, last) as usize;
            let j1 = cell_of(zmax, 1).clamp(0.0, last) as usize;
            // Twice the signed area of the triangle's y–z projection.
            let det = (q.y - p.y) * (r.z - p.z) - (r.y - p.y) * (q.z - p.z);
            if det == 0.0 {
                continue;
            }
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let k = j * self.n + i;
                    let [y, z] = self.points[k];
                    let s = ((y - p.y) * (r.z - p.z) - (r.y - p.y) * (z - p.z)) / det;
                    let t = ((q.y - p.y) * (z - p.z) - (y - p.y) * (q.z - p.z)) / det;
                    if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
                        out[k].push(p.x + s * (q.x - p.x) + t * (r.x - p.x));
                    }
                }
            }
        }
        for c in &mut out {
            c.sort_by(f64::total_cmp);
        }
        out
    }
}

/// The length inside both interval sets and inside either (intervals: sorted crossings in
/// pairs).
fn overlap(a: &[f64], b: &[f64]) -> (f64, f64) {
    let length = |s: &[f64]| s.chunks(2).map(|c| c[1] - c[0]).sum::<f64>();
    let (mut i, mut j, mut inter) = (0, 0, 0.0);
    while i + 1 < a.len() && j + 1 < b.len() {
        let lo = a[i].max(b[j]);
        let hi = a[i + 1].min(b[j + 1]);
        if hi > lo {
            inter += hi - lo;
        }
        if a[i + 1] < b[j + 1] {
            i += 2;
        } else {
            j += 2;
        }
    }
    (inter, length(a) + length(b) - inter)
}

/// The volume IoU of `a` and `b` on an `n × n` line grid, and the lines dropped.
fn volume_iou(a: &TriMesh, b: &TriMesh, n: usize, seed: u64) -> (f64, usize) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in a.vertices.iter().chain(&b.vertices) {
        lo = [lo[0].min(v.y), lo[1].min(v.z)];
        hi = [hi[0].max(v.y), hi[1].max(v.z)];
    }
    let grid = LineGrid::new(lo, hi, n, seed);
    let (ca, cb) = (grid.crossings(a), grid.crossings(b));
    let (mut inter, mut union, mut dropped) = (0.0, 0.0, 0);
    for (x, y) in ca.iter().zip(&cb) {
        if x.len() % 2 == 1 || y.len() % 2 == 1 {
            dropped += 1;
            continue;
        }
        let (i, u) = overlap(x, y);
        inter += i;
        union += u;
    }
    (if union > 0.0 { inter / union } else { f64::NAN }, dropped)
}

/// The volume of `mesh` by the line grid (for the accuracy tests).
#[cfg(test)]
fn grid_volume(mesh: &TriMesh, n: usize, seed: u64) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in &mesh.vertices {
        lo = [lo[0].min(v.y), lo[1].min(v.z)];
        hi = [hi[0].max(v.y), hi[1].max(v.z)];
    }
    let grid = LineGrid::new(lo, hi, n, seed);
    let length: f64 = grid.crossings(mesh).iter().map(|c| overlap(c, c).0).sum();
    length * grid.cell[0] * grid.cell[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_grid_measures_a_sphere_volume() {
        let s = TriMesh::icosphere(1.0, DVec3::new(0.1, -0.2, 0.3), 5);
        let exact = s.mass_properties().volume;
        let v = grid_volume(&s, 384, 1);
        assert!((v / exact - 1.0).abs() < 5e-4, "{v} vs {exact}");
    }

    #[test]
    fn nested_spheres_have_the_ratio_of_their_volumes() {
        let big = TriMesh::icosphere(1.0, DVec3::ZERO, 5);
        let small = TriMesh::icosphere(0.8, DVec3::new(0.05, 0.0, 0.0), 5);
        let exact = small.mass_properties().volume / big.mass_properties().volume;
        let e = shape_error(&big, &small, 1.0, 384, 5000, 1);
        assert!((e.iou - exact).abs() < 1e-3, "{} vs {exact}", e.iou);
        // Centres aligned first: the gap between the surfaces is 0.2 everywhere (to facets).
        assert!((e.hausdorff - 0.2).abs() < 0.01, "{}", e.hausdorff);
        assert_eq!(e.dropped_lines, 0);
    }

    #[test]
    fn a_model_is_at_no_distance_from_itself() {
        let s = TriMesh::icosphere(1.0, DVec3::ZERO, 4);
        let e = shape_error(&s, &s, 1.0, 128, 1000, 1);
        assert_eq!(e.iou, 1.0);
        assert_eq!(e.hausdorff, 0.0);
        // A displaced copy is the same shape once the centres of mass are aligned.
        let mut moved = s.clone();
        moved.map_vertices(|x| x + DVec3::new(0.3, 0.0, 0.0));
        let e = shape_error(&s, &moved, 1.0, 128, 1000, 1);
        assert!((e.iou - 1.0).abs() < 1e-9 && e.hausdorff < 1e-9, "{e:?}");
    }

    #[test]
    fn overlap_of_interval_sets() {
        assert_eq!(overlap(&[0.0, 2.0], &[1.0, 3.0]), (1.0, 3.0));
        assert_eq!(overlap(&[0.0, 1.0, 2.0, 3.0], &[0.5, 2.5]), (1.0, 3.0));
        assert_eq!(overlap(&[], &[0.0, 1.0]), (0.0, 1.0));
    }
}

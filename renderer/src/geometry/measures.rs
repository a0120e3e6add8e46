//! Shape measures (elongation, irregularity, convexity) of closed meshes, and the Hausdorff distance.
//!
//! Definitions (all on the normalised model: centre of mass at the origin, principal axes along
//! x, y, z, largest vertex distance 1, unit density):
//! - principal moments `A ≤ B ≤ C`: the diagonal of the inertia tensor;
//! - DEEVE semi-axes `a ≥ b ≥ c`: the *dynamically equivalent equal-volume ellipsoid*, the
//!   ellipsoid with the same moment ratios (`a² ∝ B + C − A`, `b² ∝ A + C − B`,
//!   `c² ∝ A + B − C`) scaled to the body's volume `V = 4/3·π·a·b·c`;
//! - elongation: `a/c` and `b/c` of the DEEVE (and `a/b`); 1 for a sphere;
//! - irregularity, two figures: the convexity deficiency `1 − V / V_hull` (0 for a convex body,
//!   0.30 for 67P), and the area-weighted RMS of the radial deviation of the surface from the
//!   DEEVE (`|p| − r_ellipsoid(p/|p|)`), in units of the largest vertex distance.
//! - Hausdorff distances are vertex-sampled: the largest distance from a vertex of one mesh
//!   to the surface of the other, each way.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::closest::ClosestPoint;
use super::hull::hull_volume;
use crate::geometry::TriMesh;

/// The shape figures of one normalised model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeMeasures {
    /// Enclosed volume (normalised units, signed: positive for outward winding).
    pub volume: f64,
    /// Surface area.
    pub area: f64,
    /// Principal moments of inertia `[A, B, C]` (unit density), ascending.
    pub principal_moments: [f64; 3],
    /// DEEVE semi-axes `[a, b, c]`.
    pub deeve_semi_axes: [f64; 3],
    /// `a / c` of the DEEVE.
    pub elongation_ac: f64,
    /// `b / c` of the DEEVE.
    pub elongation_bc: f64,
    /// `a / b` of the DEEVE.
    pub elongation_ab: f64,
    /// Volume of the convex hull of the vertices.
    pub hull_volume: f64,
    /// `1 − V / V_hull`.
    pub convexity_deficiency: f64,
    /// Area-weighted RMS radial deviation from the DEEVE.
    pub rms_deviation: f64,
}

/// Computes the [`ShapeMeasures`] of a normalised mesh.
pub fn measure(mesh: &TriMesh) -> ShapeMeasures {
    let props = mesh.mass_properties();
    let v = props.volume;
    let i = props.inertia;
    let mut m = [i.x_axis.x, i.y_axis.y, i.z_axis.z];
    m.sort_by(f64::total_cmp);
    let [a_, b_, c_] = m;
    let sq = |x: f64| (x.max(0.0) * 5.0 / (2.0 * v.abs().max(1e-300))).sqrt();
    let (mut a, mut b, mut c) = (sq(b_ + c_ - a_), sq(a_ + c_ - b_), sq(a_ + b_ - c_));
    let ell_volume = 4.0 / 3.0 * std::f64::consts::PI * a * b * c;
    if ell_volume > 0.0 && v > 0.0 {
        let k = (v / ell_volume).cbrt();
        a *= k;
        b *= k;
        c *= k;
    }
    let hull = hull_volume(&mesh.vertices);
    // Vertex areas: a third of each adjacent face's area.
    let mut vertex_area = vec![0.0; mesh.vertices.len()];
    for (fi, f) in mesh.faces.iter().enumerate() {
        let [p, q, r] = mesh.triangle(fi);
        let area = 0.5 * (q - p).cross(r - p).length();
        for &k in f {
            vertex_area[k as usize] += area / 3.0;
        }
    }
    let total_area: f64 = vertex_area.iter().sum();
    let axes = DVec3::new(a, b, c);
    let sum_sq: f64 = mesh
        .vertices
        .iter()
        .zip(&vertex_area)
        .map(|(p, w)| {
            let r = p.length();
            if r == 0.0 || axes.min_element() <= 0.0 {
                return 0.0;
            }
            let u = *p / r;
            let re = 1.0 / (u / axes).length();
            w * (r - re).powi(2)
        })
        .sum();
    let ratio = |x: f64, y: f64| if y > 0.0 { x / y } else { f64::NAN };
    ShapeMeasures {
        volume: v,
        area: total_area,
        principal_moments: m,
        deeve_semi_axes: [a, b, c],
        elongation_ac: ratio(a, c),
        elongation_bc: ratio(b, c),
        elongation_ab: ratio(a, b),
        hull_volume: hull,
        convexity_deficiency: if hull > 0.0 { 1.0 - v / hull } else { f64::NAN },
        rms_deviation: (sum_sq / total_area.max(1e-300)).sqrt(),
    }
}

/// One-sided vertex-sampled Hausdorff distance: the largest distance from a vertex of `from`
/// to the surface indexed by `to`.
pub fn one_sided_hausdorff(from: &TriMesh, to: &ClosestPoint) -> f64 {
    one_sided_hausdorff_bounded(&from.vertices, to, |_| f64::INFINITY)
}

/// [`one_sided_hausdorff`] over `points`, given for each point an upper bound of its distance
/// to the surface (e.g. the distance to a known surface point; `INFINITY` when none is known).
///
/// Exact, but fast: a running maximum is shared between threads, a point whose bound does not
/// exceed it is skipped, and a search stops as soon as it finds a surface point within it.
pub fn one_sided_hausdorff_bounded(
    points: &[DVec3],
    to: &ClosestPoint,
    bound: impl Fn(usize) -> f64 + Sync,
) -> f64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    // Non-negative f64 compare like their bit patterns as u64.
    let running = AtomicU64::new(0f64.to_bits());
    (0..points.len())
        .into_par_iter()
        .with_min_len(1024)
        .for_each(|i| {
            let current = f64::from_bits(running.load(Ordering::Relaxed));
            let b = bound(i);
            if b <= current {
                return;
            }
            // Search a hair beyond the bound so a point exactly at it is still found.
            let reach = if b.is_finite() {
                b * (1.0 + 1e-12) + 1e-300
            } else {
                b
            };
            if let Some(d) = to.distance_if_beyond(points[i], current, reach) {
                let d = d.min(b);
                running.fetch_max(d.to_bits(), Ordering::Relaxed);
            }
        });
    f64::from_bits(running.load(Ordering::Relaxed))
}

/// Symmetric vertex-sampled Hausdorff distance between two meshes, given their closest-point
/// structures: the larger of the two one-sided distances.
pub fn hausdorff(a: &TriMesh, a_cp: &ClosestPoint, b: &TriMesh, b_cp: &ClosestPoint) -> f64 {
    one_sided_hausdorff(a, b_cp).max(one_sided_hausdorff(b, a_cp))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_measures_recover_its_axes() {
        let mut m = TriMesh::icosphere(1.0, DVec3::ZERO, 5);
        let axes = DVec3::new(1.0, 0.6, 0.4);
        m.map_vertices(|p| p * axes);
        let s = measure(&m);
        assert!((s.elongation_ac - 2.5).abs() < 0.01, "{}", s.elongation_ac);
        assert!((s.elongation_bc - 1.5).abs() < 0.01, "{}", s.elongation_bc);
        assert!(
            s.convexity_deficiency.abs() < 1e-6,
            "{}",
            s.convexity_deficiency
        );
        assert!(s.rms_deviation < 2e-3, "{}", s.rms_deviation);
        assert!((s.deeve_semi_axes[0] - 1.0).abs() < 0.01);
    }

    #[test]
    fn dented_body_is_irregular_and_hausdorff_sees_the_dent() {
        let s = TriMesh::icosphere(1.0, DVec3::ZERO, 4);
        let mut d = s.clone();
        d.map_vertices(|p| p * (1.0 - 0.3 * (-(p - DVec3::X).length_squared() / 0.05).exp()));
        let m = measure(&d);
        assert!(m.convexity_deficiency > 0.002, "{}", m.convexity_deficiency);
        let (cs, cd) = (ClosestPoint::build(&s), ClosestPoint::build(&d));
        let h = hausdorff(&s, &cs, &d, &cd);
        assert!((h - 0.3).abs() < 0.01, "{h}");
        assert_eq!(hausdorff(&s, &cs, &s, &cs), 0.0);
        // The bounded form gives the same answer, whatever valid bounds it is given.
        let exact: f64 = d
            .vertices
            .iter()
            .map(|&p| cs.query(p).distance)
            .fold(0.0, f64::max);
        assert_eq!(one_sided_hausdorff(&d, &cs), exact);
        let bounded = one_sided_hausdorff_bounded(&d.vertices, &cs, |i| {
            d.vertices[i].distance(s.vertices[i])
        });
        assert!((bounded - exact).abs() < 1e-12, "{bounded} vs {exact}");
    }
}

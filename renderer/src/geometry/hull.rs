//! The convex hull of a point set (incremental quickhull with conflict lists), for the
//! irregularity measure `1 − V / V_hull`.
//!
//! Points within a tolerance of a face (1e-9 of the set's extent) are treated as on it, so the
//! hull may omit points that lie that close to it; its volume is then exact to that tolerance.

use std::collections::HashMap;

use glam::DVec3;

use crate::geometry::TriMesh;

struct Face {
    v: [u32; 3],
    normal: DVec3,
    offset: f64,
    outside: Vec<u32>,
    alive: bool,
}

impl Face {
    fn new(v: [u32; 3], pts: &[DVec3]) -> Face {
        let [a, b, c] = v.map(|i| pts[i as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        Face {
            v,
            normal,
            offset: normal.dot(a),
            outside: Vec::new(),
            alive: true,
        }
    }
    #[inline]
    fn height(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// The convex hull of `points` as a closed, outward-wound mesh over (a subset of) the points;
/// `None` when the points span no volume (fewer than 4 points, or all coplanar).
pub fn convex_hull(points: &[DVec3]) -> Option<TriMesh> {
    if points.len() < 4 {
        return None;
    }
    let (lo, hi) = points.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let extent = (hi - lo).max_element();
    if !extent.is_finite() || extent <= 0.0 {
        return None;
    }
    let eps = 1e-9 * extent;
    // Initial tetrahedron from extreme points.
    let mut extremes = [0usize; 6];
    for (i, p) in points.iter().enumerate() {
        for k in 0..3 {
            if p[k] < points[extremes[2 * k]][k] {
                extremes[2 * k] = i;
            }
            if p[k] > points[extremes[2 * k + 1]][k] {
                extremes[2 * k + 1] = i;
            }
        }
    }
    let mut best = (0usize, 0usize, -1.0);
    for &i in &extremes {
        for &j in &extremes {
            let d = points[i].distance_squared(points[j]);
            if d > best.2 {
                best = (i, j, d);
            }
        }
    }
    let (i0, i1) = (best.0, best.1);
    let (a, b) = (points[i0], points[i1]);
    let ab = (b - a).normalize_or_zero();
    let i2 = (0..points.len()).max_by(|&i, &j| {
        let di = (points[i] - a).reject_from_normalized(ab).length_squared();
        let dj = (points[j] - a).reject_from_normalized(ab).length_squared();
        di.total_cmp(&dj)
    })?;
    let n = (b - a).cross(points[i2] - a);
    if n.length() <= eps * extent {
        return None;
    }
    let n = n.normalize();
    let i3 = (0..points.len()).max_by(|&i, &j| {
        (points[i] - a)
            .dot(n)
            .abs()
            .total_cmp(&(points[j] - a).dot(n).abs())
    })?;
    if (points[i3] - a).dot(n).abs() <= eps {
        return None;
    }
    let (i0, i1, i2, i3) = (i0 as u32, i1 as u32, i2 as u32, i3 as u32);
    let mut faces: Vec<Face> = Vec::new();
    let tet = if (points[i3 as usize] - a).dot(n) < 0.0 {
        [[i0, i1, i2], [i0, i3, i1], [i1, i3, i2], [i2, i3, i0]]
    } else {
        [[i0, i2, i1], [i0, i1, i3], [i1, i2, i3], [i2, i0, i3]]
    };
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for v in tet {
        let fi = faces.len();
        for k in 0..3 {
            edges.insert((v[k], v[(k + 1) % 3]), fi);
        }
        faces.push(Face::new(v, points));
    }
    for (pi, &p) in points.iter().enumerate() {
        if let Some(f) = faces.iter_mut().find(|f| f.height(p) > eps) {
            f.outside.push(pi as u32);
        }
    }
    let mut pending: Vec<usize> = (0..faces.len()).collect();
    while let Some(fi) = pending.pop() {
        if !faces[fi].alive || faces[fi].outside.is_empty() {
            continue;
        }
        let eye = *faces[fi]
            .outside
            .iter()
            .max_by(|&&i, &&j| {
                faces[fi]
                    .height(points[i as usize])
                    .total_cmp(&faces[fi].height(points[j as usize]))
            })
            .expect("non-empty");
        let e = points[eye as usize];
        // The faces the eye sees, by flood fill from `fi`.
        let mut visible = vec![fi];
        let mut seen: HashMap<usize, bool> = HashMap::from([(fi, true)]);
        let mut k = 0;
        while k < visible.len() {
            let f = visible[k];
            k += 1;
            let v = faces[f].v;
            for j in 0..3 {
                if let Some(&g) = edges.get(&(v[(j + 1) % 3], v[j]))
                    && let std::collections::hash_map::Entry::Vacant(slot) = seen.entry(g)
                {
                    let vis = faces[g].height(e) > eps;
                    slot.insert(vis);
                    if vis {
                        visible.push(g);
                    }
                }
            }
        }
        let mut horizon: Vec<(u32, u32)> = Vec::new();
        for &f in &visible {
            let v = faces[f].v;
            for j in 0..3 {
                let (p, q) = (v[j], v[(j + 1) % 3]);
                let other = edges.get(&(q, p)).copied();
                if other.is_none_or(|g| !seen.get(&g).copied().unwrap_or(false)) {
                    horizon.push((p, q));
                }
            }
        }
        let mut orphans: Vec<u32> = Vec::new();
        for &f in &visible {
            faces[f].alive = false;
            orphans.append(&mut faces[f].outside);
            let v = faces[f].v;
            for j in 0..3 {
                edges.remove(&(v[j], v[(j + 1) % 3]));
            }
        }
        let first_new = faces.len();
        for (p, q) in horizon {
            let fi = faces.len();
            let v = [p, q, eye];
            for j in 0..3 {
                edges.insert((v[j], v[(j + 1) % 3]), fi);
            }
            faces.push(Face::new(v, points));
        }
        for o in orphans {
            if o == eye {
                continue;
            }
            let p = points[o as usize];
            if let Some(f) = faces[first_new..].iter_mut().find(|f| f.height(p) > eps) {
                f.outside.push(o);
            }
        }
        pending.extend(first_new..faces.len());
    }
    // Compact the vertices used by the hull.
    let mut remap: HashMap<u32, u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut out_faces = Vec::new();
    for f in faces.iter().filter(|f| f.alive) {
        out_faces.push(f.v.map(|i| {
            *remap.entry(i).or_insert_with(|| {
                vertices.push(points[i as usize]);
                (vertices.len() - 1) as u32
            })
        }));
    }
    Some(TriMesh {
        vertices,
        faces: out_faces,
    })
}

/// Volume of the convex hull of `points` (0 when they span no volume).
pub fn hull_volume(points: &[DVec3]) -> f64 {
    convex_hull(points).map_or(0.0, |h| h.mass_properties().volume)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::noise::SplitMix64;

    #[test]
    fn hull_of_a_cube_with_interior_points_is_the_cube() {
        let mut g = SplitMix64::new(4, 0);
        let mut pts: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        pts.extend((0..500).map(|_| DVec3::new(g.uniform(), g.uniform(), g.uniform())));
        // Points on the faces (coplanar with hull faces) as well.
        pts.extend((0..100).map(|_| DVec3::new(g.uniform(), g.uniform(), 1.0)));
        let h = convex_hull(&pts).unwrap();
        assert!(h.edge_report().is_closed());
        assert!((h.mass_properties().volume - 1.0).abs() < 1e-9);
    }

    #[test]
    fn hull_of_a_sphere_mesh_is_the_mesh_and_concavities_are_filled() {
        let s = TriMesh::icosphere(1.0, DVec3::ZERO, 4);
        let v = s.mass_properties().volume;
        let h = convex_hull(&s.vertices).unwrap();
        assert!(h.edge_report().is_closed());
        assert!((h.mass_properties().volume - v).abs() < 1e-9 * v);
        // A dented sphere: the hull volume exceeds the body's.
        let mut d = s.clone();
        d.map_vertices(|p| if p.x > 0.8 { p * 0.7 } else { p });
        assert!(hull_volume(&d.vertices) > d.mass_properties().volume * 1.01);
        // Random cloud: every point inside or on the hull.
        let mut g = SplitMix64::new(8, 1);
        let pts: Vec<DVec3> = (0..3000)
            .map(|_| g.unit_vector() * g.uniform().cbrt())
            .collect();
        let h = convex_hull(&pts).unwrap();
        assert!(h.edge_report().is_closed());
        for p in &pts {
            for i in 0..h.faces.len() {
                let [a, _, _] = h.triangle(i);
                assert!(h.face_normal(i).dot(*p - a) < 1e-8);
            }
        }
    }

    #[test]
    fn flat_sets_have_no_hull() {
        let pts: Vec<DVec3> = (0..10)
            .map(|i| DVec3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        assert!(convex_hull(&pts).is_none());
        assert_eq!(hull_volume(&pts[..3]), 0.0);
    }
}

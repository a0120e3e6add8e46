//! Where the body rises above each face's horizon, and a sampling strategy for bounce
//! directions that aims at it.
//!
//! A small body is nearly convex: a bounce ray leaving a face escapes to black space unless it
//! runs low over the face's horizon into a crater wall, a boulder or the far side of a neck.
//! Sampling the bounce from the BRDF alone, 1–2 % of the rays hit the body (Bennu, 3 bounces),
//! and those few carry the whole interreflection: its noise, not the direct light's, then sets
//! the samples a pixel needs.
//!
//! The map records, per face and per azimuth bin `b` of [`AZIMUTH_BINS`] (in the face's
//! geometric [`Frame`]), an elevation bound `e_b`: rays are cast from the face's centroid at the
//! bin's central azimuth and the elevations of [`PROBE_ELEVATIONS_DEG`], lowest first, while
//! they hit the body; `e_b` is the probe elevation above the last hit (0 when the lowest probe
//! escapes). The face's *region* is `{ω : θ ≥ 90° − e_b(φ)}`, and the strategy draws
//! cosine-weighted directions in it:
//!
//! ```text
//! p_h(ω) = cos θ / (π M)   in the region (0 outside),   M = (1/B) Σ_b sin² e_b,
//! ```
//!
//! `M` being the region's share of the cosine-weighted hemisphere. A bin is chosen with
//! probability `sin² e_b / Σ sin² e`, the azimuth uniformly in it, and `cos² θ = u · sin² e_b`.
//! The integrator mixes this strategy with BRDF sampling (one-sample multiple importance
//! sampling with the mixture density, in the integrator), so the estimate stays unbiased
//! whatever the map misses: it only decides where the samples go.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3A};
use rayon::prelude::*;

use super::body::Body;
use super::bvh::packet::{LANES, RayPacket, SimdLevel};
use super::bvh::to_f32;
use super::mesh::TriMesh;
use crate::sampling::Frame;

/// Azimuth bins of a face's horizon: a packet's lanes (16 bins spent 5 % fewer samples on
/// Bennu, for twice the probes).
pub const AZIMUTH_BINS: usize = LANES;

/// The elevations probed in each bin, degrees, lowest first.
pub const PROBE_ELEVATIONS_DEG: [f32; 5] = [3.0, 8.0, 16.0, 28.0, 45.0];

/// The elevation bound recorded when the probe `k` is the highest that hits: the next probe's
/// elevation (70° above the highest).
const BOUND_ELEVATIONS_DEG: [f32; 5] = [8.0, 16.0, 28.0, 45.0, 70.0];

/// The horizon region of every face of a mesh body.
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonMap {
    /// Per face and bin, `sin² e_b` (0: nothing of the body found above the horizon there).
    sin2_elevation: Vec<[f32; AZIMUTH_BINS]>,
    /// Per face, `Σ_b sin² e_b` (0: the face has no region).
    total: Vec<f32>,
    /// [`HorizonMap::fingerprint_of`] the geometry it was built for.
    fingerprint: u64,
}

/// One face's region, as the sampler reads it.
#[derive(Clone, Copy, Debug)]
pub struct HorizonRegion<'a> {
    sin2_elevation: &'a [f32; AZIMUTH_BINS],
    total: f32,
}

impl HorizonMap {
    /// Probes every face of `mesh` (the mesh of `body`, whose BVH answers the rays), faces in
    /// parallel: each face's entry is a pure function of the geometry, so the map does not depend
    /// on the number of threads.
    pub fn build(body: &Body, mesh: &TriMesh) -> HorizonMap {
        let probes: Vec<(f32, f32)> = PROBE_ELEVATIONS_DEG
            .iter()
            .map(|e| (e.to_radians().cos(), e.to_radians().sin()))
            .collect();
        let bounds: Vec<f32> = BOUND_ELEVATIONS_DEG
            .iter()
            .map(|e| e.to_radians().sin().powi(2))
            .collect();
        let azimuths: Vec<(f32, f32)> = (0..AZIMUTH_BINS)
            .map(|b| {
                let phi = TAU * (b as f32 + 0.5) / AZIMUTH_BINS as f32;
                (phi.cos(), phi.sin())
            })
            .collect();
        let level = SimdLevel::selected();
        let sin2_elevation: Vec<[f32; AZIMUTH_BINS]> = (0..mesh.faces.len())
            .into_par_iter()
            .map(|face| {
                let [a, b, c] = mesh.triangle(face).map(to_f32);
                let normal = to_f32(mesh.face_normal(face));
                let frame = Frame::new(normal);
                let origin = (a + b + c) / 3.0 + body.ray_epsilon * normal;
                // The bins' probes at one elevation go as one packet (a fan from one origin);
                // a bin climbs while its probes hit.
                let mut bins = [0.0f32; AZIMUTH_BINS];
                let mut climbing: u32 = (1 << AZIMUTH_BINS) - 1;
                for (k, &(cos_e, sin_e)) in probes.iter().enumerate() {
                    let mut packet = RayPacket::new();
                    for (bin, &(cos_phi, sin_phi)) in azimuths.iter().enumerate() {
                        if climbing >> bin & 1 == 1 {
                            let local = Vec3A::new(cos_e * cos_phi, cos_e * sin_phi, sin_e);
                            let dir = frame.to_world(local).normalize();
                            packet.set(bin, origin, dir, 0.0, f32::INFINITY);
                        }
                    }
                    climbing &= !body.unoccluded_packet(level, &packet);
                    for (bin, value) in bins.iter_mut().enumerate() {
                        if climbing >> bin & 1 == 1 {
                            *value = bounds[k];
                        }
                    }
                    if climbing == 0 {
                        break;
                    }
                }
                bins
            })
            .collect();
        let total = sin2_elevation.iter().map(|b| b.iter().sum()).collect();
        HorizonMap {
            sin2_elevation,
            total,
            fingerprint: Self::fingerprint_of(body, mesh),
        }
    }

    /// A fingerprint of everything the map is a function of: the mesh's vertices and faces
    /// (bit for bit) and the body's ray offset. A map is reused for another render of a body
    /// (another view, phase or sampling) only when the fingerprints agree, so that reusing
    /// it gives the image a fresh build would (`World::reuse_horizon`).
    pub fn fingerprint_of(body: &Body, mesh: &TriMesh) -> u64 {
        use std::hash::{Hash, Hasher};
        // SipHash with fixed keys: the same value in every process.
        let mut h = std::collections::hash_map::DefaultHasher::new();
        body.ray_epsilon.to_bits().hash(&mut h);
        mesh.vertices.len().hash(&mut h);
        for v in &mesh.vertices {
            [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()].hash(&mut h);
        }
        mesh.faces.hash(&mut h);
        h.finish()
    }

    /// The fingerprint of the geometry the map was built for ([`HorizonMap::fingerprint_of`]).
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// Face `face`'s region, `None` when its probes found nothing above the horizon.
    #[inline]
    pub fn region(&self, face: u32) -> Option<HorizonRegion<'_>> {
        let total = *self.total.get(face as usize)?;
        (total > 0.0).then(|| HorizonRegion {
            sin2_elevation: &self.sin2_elevation[face as usize],
            total,
        })
    }

    /// The mean share `M` of the cosine-weighted hemisphere the faces' regions cover.
    pub fn mean_measure(&self) -> f64 {
        let n = self.total.len().max(1) as f64;
        self.total
            .iter()
            .map(|&t| t as f64 / AZIMUTH_BINS as f64)
            .sum::<f64>()
            / n
    }
}

impl HorizonRegion<'_> {
    /// A direction in the region (face's geometric frame, `z > 0`) from `u ∈ [0, 1)²`.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec3A {
        let mut t = u.x * self.total;
        let mut bin = 0;
        while bin + 1 < AZIMUTH_BINS && t >= self.sin2_elevation[bin] {
            t -= self.sin2_elevation[bin];
            bin += 1;
        }
        // Skip trailing empty bins that rounding could leave `bin` on.
        while self.sin2_elevation[bin] == 0.0 {
            bin -= 1;
        }
        let s2 = self.sin2_elevation[bin];
        let within = (t / s2).clamp(0.0, 1.0 - f32::EPSILON);
        let phi = TAU * (bin as f32 + within) / AZIMUTH_BINS as f32;
        let cos2 = u.y * s2;
        let cos_theta = cos2.sqrt();
        let sin_theta = (1.0 - cos2).max(0.0).sqrt();
        Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
    }

    /// The density per solid angle of [`HorizonRegion::sample`] at `w` (face's geometric
    /// frame, unit length).
    #[inline]
    pub fn pdf(&self, w: Vec3A) -> f32 {
        if w.z <= 0.0 {
            return 0.0;
        }
        if w.z * w.z > self.sin2_elevation[octant(w.x, w.y)] {
            return 0.0;
        }
        w.z * AZIMUTH_BINS as f32 / (PI * self.total)
    }
}

/// The azimuth bin of `(x, y)`: `⌊φ / 45°⌋` for `φ = atan2(y, x)` in `[0°, 360°)`, from the
/// signs and the larger of `|x|`, `|y|` instead of an arctangent (a bin's lower edge belongs
/// to it, as in the arctangent's form; the origin is bin 0).
#[inline]
fn octant(x: f32, y: f32) -> usize {
    const _: () = assert!(AZIMUTH_BINS == 8, "octant() assumes 8 azimuth bins");
    if y >= 0.0 && x > 0.0 {
        if y < x { 0 } else { 1 }
    } else if y > 0.0 {
        // x ≤ 0
        if y > -x { 2 } else { 3 }
    } else if x < 0.0 {
        // y ≤ 0
        if y > x { 4 } else { 5 }
    } else if y < 0.0 {
        // x ≥ 0
        if -y > x { 6 } else { 7 }
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::sampling::owen_sobol_2d;

    fn region(bins: [f32; AZIMUTH_BINS]) -> (Vec<[f32; AZIMUTH_BINS]>, f32) {
        let total = bins.iter().sum();
        (vec![bins], total)
    }

    #[test]
    fn octants_are_the_arctangent_bins() {
        let by_atan = |x: f32, y: f32| {
            let phi = y.atan2(x).rem_euclid(TAU);
            ((phi / TAU * AZIMUTH_BINS as f32) as usize).min(AZIMUTH_BINS - 1)
        };
        // Away from the bin edges (where rounding may put either side) the two agree.
        for k in 0..100_000 {
            let phi = TAU * (k as f32 + 0.5) / 100_000.0;
            let (x, y) = (phi.cos(), phi.sin());
            let edge = (phi / (TAU / 8.0)).fract();
            if edge.min(1.0 - edge) > 1e-4 {
                assert_eq!(octant(x, y), by_atan(x, y), "at {phi}");
                assert_eq!(octant(3.0 * x, 3.0 * y), by_atan(x, y));
            }
        }
        // The axes and diagonals start their bins, as in the arctangent's form.
        let edges = [
            (1.0, 0.0, 0),
            (1.0, -0.0, 0),
            (1.0, 1.0, 1),
            (0.0, 1.0, 2),
            (-1.0, 1.0, 3),
            (-1.0, 0.0, 4),
            (-1.0, -0.0, 4),
            (-1.0, -1.0, 5),
            (0.0, -1.0, 6),
            (-0.0, -1.0, 6),
            (1.0, -1.0, 7),
        ];
        for (x, y, bin) in edges {
            assert_eq!(octant(x, y), bin, "({x}, {y})");
            assert_eq!(by_atan(x, y), bin, "({x}, {y}) by atan2");
        }
    }

    #[test]
    fn samples_fall_in_the_region_with_the_density_pdf_states() {
        let mut bins = [0.0; AZIMUTH_BINS];
        bins[0] = 0.3;
        bins[3] = 0.05;
        bins[7] = 0.8;
        let (s2, total) = region(bins);
        let r = HorizonRegion {
            sin2_elevation: &s2[0],
            total,
        };
        // E[g/p] over the strategy's samples is ∫ g over the region: with g = cos θ/π the
        // region's cosine-weighted share, (1/B)·Σ sin² e_b.
        let n = 1 << 16;
        let mut sum = 0.0f64;
        for i in 0..n {
            let w = r.sample(owen_sobol_2d(i, 0x1234_5678_9abc_def0));
            assert!((w.length() - 1.0).abs() < 1e-5 && w.z > 0.0);
            let p = r.pdf(w);
            assert!(p > 0.0, "sample {i} {w:?} outside its own region");
            sum += (w.z / PI / p) as f64;
        }
        let expected = total as f64 / AZIMUTH_BINS as f64;
        assert!((sum / n as f64 - expected).abs() < 1e-4 * expected.max(1.0));
        // Outside the region, and below the horizon, the density is 0.
        assert_eq!(r.pdf(Vec3A::new(0.0, 0.0, 1.0)), 0.0);
        assert_eq!(r.pdf(Vec3A::new(1.0, 0.0, -0.1).normalize()), 0.0);
        let bin_5 = TAU * 5.5 / AZIMUTH_BINS as f32;
        assert_eq!(
            r.pdf(Vec3A::new(bin_5.cos(), bin_5.sin(), 0.01).normalize()),
            0.0
        );
    }

    #[test]
    fn a_sphere_has_no_region_and_a_concave_body_has_some() {
        let sphere = TriMesh::icosphere(1.0, DVec3::ZERO, 3);
        let body = Body::from_mesh(sphere.clone(), false);
        let map = HorizonMap::build(&body, &sphere);
        assert!((0..sphere.faces.len() as u32).all(|f| map.region(f).is_none()));
        assert_eq!(map.mean_measure(), 0.0);

        // The Itokawa analog's neck and craters rise over some faces' horizons.
        let mesh = crate::geometry::analogs::find("itokawa")
            .expect("the Itokawa analog exists")
            .mesh(1);
        let body = Body::from_mesh(mesh.clone(), false);
        let map = HorizonMap::build(&body, &mesh);
        assert!((0..mesh.faces.len() as u32).any(|f| map.region(f).is_some()));
        assert!(map.mean_measure() > 0.0 && map.mean_measure() < 0.5);
    }

    #[test]
    fn the_fingerprint_tells_geometries_of_one_topology_apart() {
        // A morph of the shape cube has its base's faces: only the vertices tell them apart.
        let mesh = TriMesh::icosphere(1.0, DVec3::ZERO, 2);
        let body = Body::from_mesh(mesh.clone(), false);
        let print = HorizonMap::fingerprint_of(&body, &mesh);
        assert_eq!(print, HorizonMap::build(&body, &mesh).fingerprint());
        assert_eq!(
            print,
            HorizonMap::fingerprint_of(&Body::from_mesh(mesh.clone(), false), &mesh.clone())
        );
        let mut moved = mesh.clone();
        moved.vertices[7].x = f64::from_bits(moved.vertices[7].x.to_bits() + 1);
        let moved_body = Body::from_mesh(moved.clone(), false);
        assert_ne!(print, HorizonMap::fingerprint_of(&moved_body, &moved));
        let mut rewound = mesh.clone();
        rewound.faces[3].swap(1, 2);
        assert_ne!(print, HorizonMap::fingerprint_of(&body, &rewound));
    }
}

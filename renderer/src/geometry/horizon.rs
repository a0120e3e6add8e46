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
//! escapes). A face is probed the first time a path asks for its region ([`HorizonMap`]). The
//! face's *region* is `{ω : θ ≥ 90° − e_b(φ)}`, and the strategy draws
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
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Instant;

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

/// The horizon region of every face of a mesh body, each probed on first use.
///
/// An entry is a pure function of the geometry, so it does not matter which thread probes it
/// first, or whether two probe it at once (both store the same value): the map, and the image,
/// are the same on any number of threads. A render reads only the entries of the faces its
/// camera rays meet (the strategy serves the first bounce), a fraction of a large model's.
///
/// An entry takes 4 bytes: a bin's bound is one of six levels (0, or the elevation above the
/// highest probe that hit: 8°, 16°, 28°, 45°, 70°), 3 bits, and eight bins fit a `u32` with a
/// flag for "probed".
#[derive(Debug)]
pub struct HorizonMap {
    /// Per face, 0 until probed, then [`PROBED`] with 3 bits per bin: 0 when nothing of the
    /// body was found above the horizon there, `k + 1` for the bound `BOUND_ELEVATIONS_DEG[k]`.
    entries: Vec<AtomicU32>,
    /// Per face, the face whose entry it uses, when faces are grouped by cell
    /// ([`HorizonMap::lazy_grouped`]); empty when every face has its own.
    representative: Vec<u32>,
    /// The side of the grouping cells (0: not grouped).
    cell: f64,
    /// [`HorizonMap::fingerprint_of`] the geometry it was built for.
    fingerprint: u64,
    /// The constants the probes use (computed once, the same expressions for every entry).
    probe: ProbeTables,
    /// Nanoseconds spent probing, summed over threads.
    probe_nanos: AtomicU64,
}

/// The flag of a probed entry of [`HorizonMap::entries`].
const PROBED: u32 = 1 << 31;

/// Bits per bin in an entry.
const LEVEL_BITS: u32 = 3;

/// Directions and bounds of the probes, shared by all entries.
#[derive(Clone, Debug)]
struct ProbeTables {
    /// `(cos e, sin e)` of [`PROBE_ELEVATIONS_DEG`].
    elevations: [(f32, f32); PROBE_ELEVATIONS_DEG.len()],
    /// `sin² e_b` of each level: 0, then [`BOUND_ELEVATIONS_DEG`].
    level_sin2: [f32; BOUND_ELEVATIONS_DEG.len() + 1],
    /// `(cos φ, sin φ)` of each bin's central azimuth.
    azimuths: [(f32, f32); AZIMUTH_BINS],
}

impl ProbeTables {
    fn new() -> ProbeTables {
        let mut level_sin2 = [0.0f32; BOUND_ELEVATIONS_DEG.len() + 1];
        for (level, e) in level_sin2[1..].iter_mut().zip(BOUND_ELEVATIONS_DEG) {
            *level = e.to_radians().sin().powi(2);
        }
        ProbeTables {
            elevations: PROBE_ELEVATIONS_DEG.map(|e| (e.to_radians().cos(), e.to_radians().sin())),
            level_sin2,
            azimuths: std::array::from_fn(|b| {
                let phi = TAU * (b as f32 + 0.5) / AZIMUTH_BINS as f32;
                (phi.cos(), phi.sin())
            }),
        }
    }
}

/// One face's region, as the sampler reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonRegion {
    sin2_elevation: [f32; AZIMUTH_BINS],
    total: f32,
}

impl HorizonMap {
    /// A map of `mesh` (the mesh of `body`, whose BVH answers the probes) with no face probed
    /// yet: entries are probed as [`HorizonMap::region`] asks for them.
    pub fn lazy(body: &Body, mesh: &TriMesh) -> HorizonMap {
        HorizonMap {
            entries: (0..mesh.faces.len()).map(|_| AtomicU32::new(0)).collect(),
            representative: Vec::new(),
            cell: 0.0,
            fingerprint: Self::fingerprint_of(body, mesh),
            probe: ProbeTables::new(),
            probe_nanos: AtomicU64::new(0),
        }
    }

    /// As [`HorizonMap::lazy`], but faces share entries: those whose centroids fall in one
    /// cube of side `cell` (a grid from the origin) and whose normals lean the same way
    /// (the same largest component, with its sign) use the entry of the lowest-numbered of
    /// them, probed from that face and read in each face's own frame. For models whose faces
    /// are smaller than a pixel's footprint, the map's resolution then follows the image's
    /// rather than the model's (`World::horizon` chooses the cell). The groups are a function
    /// of the geometry and `cell` alone. `cell ≤ 0` (or not finite) groups nothing.
    pub fn lazy_grouped(body: &Body, mesh: &TriMesh, cell: f64) -> HorizonMap {
        let mut map = Self::lazy(body, mesh);
        if !(cell.is_finite() && cell > 0.0) {
            return map;
        }
        let key = |face: usize| {
            let [a, b, c] = mesh.triangle(face);
            let centroid = (a + b + c) / 3.0;
            let cell_of =
                |x: f64| (x / cell).floor().clamp(i32::MIN as f64, i32::MAX as f64) as i32;
            let n = mesh.face_normal(face);
            let axis = n.abs().max_position();
            let lean = 2 * axis as u8 + u8::from(n[axis] < 0.0);
            (
                [
                    cell_of(centroid.x),
                    cell_of(centroid.y),
                    cell_of(centroid.z),
                ],
                lean,
                face as u32,
            )
        };
        let mut keys: Vec<([i32; 3], u8, u32)> =
            (0..mesh.faces.len()).into_par_iter().map(key).collect();
        keys.par_sort_unstable();
        let mut representative = vec![0u32; mesh.faces.len()];
        for group in keys.chunk_by(|a, b| (a.0, a.1) == (b.0, b.1)) {
            // Sorted by face within a group: the first is the lowest-numbered.
            let first = group[0].2;
            for &(_, _, face) in group {
                representative[face as usize] = first;
            }
        }
        map.representative = representative;
        map.cell = cell;
        map
    }

    /// A map with every face probed, faces in parallel (the entries [`HorizonMap::lazy`]
    /// probes one by one, bit for bit).
    pub fn build(body: &Body, mesh: &TriMesh) -> HorizonMap {
        let map = Self::lazy(body, mesh);
        let level = SimdLevel::selected();
        map.entries
            .par_iter()
            .enumerate()
            .for_each(|(face, entry)| {
                entry.store(map.probe_face(level, body, mesh, face), Ordering::Relaxed);
            });
        map
    }

    /// Casts face `face`'s probes and packs its entry (with [`PROBED`] set).
    fn probe_face(&self, level: SimdLevel, body: &Body, mesh: &TriMesh, face: usize) -> u32 {
        let [a, b, c] = mesh.triangle(face).map(to_f32);
        let normal = to_f32(mesh.face_normal(face));
        let frame = Frame::new(normal);
        let origin = (a + b + c) / 3.0 + body.ray_epsilon * normal;
        // The bins' probes at one elevation go as one packet (a fan from one origin); a bin
        // climbs while its probes hit.
        let mut levels = [0u32; AZIMUTH_BINS];
        let mut climbing: u32 = (1 << AZIMUTH_BINS) - 1;
        for (k, &(cos_e, sin_e)) in self.probe.elevations.iter().enumerate() {
            let mut packet = RayPacket::new();
            for (bin, &(cos_phi, sin_phi)) in self.probe.azimuths.iter().enumerate() {
                if climbing >> bin & 1 == 1 {
                    let local = Vec3A::new(cos_e * cos_phi, cos_e * sin_phi, sin_e);
                    let dir = frame.to_world(local).normalize();
                    packet.set(bin, origin, dir, 0.0, f32::INFINITY);
                }
            }
            climbing &= !body.unoccluded_packet(level, &packet);
            for (bin, value) in levels.iter_mut().enumerate() {
                if climbing >> bin & 1 == 1 {
                    *value = k as u32 + 1;
                }
            }
            if climbing == 0 {
                break;
            }
        }
        levels.iter().enumerate().fold(PROBED, |entry, (bin, &l)| {
            entry | l << (LEVEL_BITS * bin as u32)
        })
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

    /// The side of the cells faces are grouped by ([`HorizonMap::lazy_grouped`]); 0 when every
    /// face has its own entry.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Seconds spent probing entries on first use ([`HorizonMap::region`]), summed over the
    /// threads that probed (CPU time, not wall clock).
    pub fn probe_seconds(&self) -> f64 {
        self.probe_nanos.load(Ordering::Relaxed) as f64 * 1e-9
    }

    /// The face whose probes give face `face`'s entry: itself, or the first face of its cell
    /// ([`HorizonMap::lazy_grouped`]).
    pub fn entry_face(&self, face: u32) -> u32 {
        self.representative
            .get(face as usize)
            .copied()
            .unwrap_or(face)
    }

    /// The number of faces the map covers.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the map covers no face.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The number of entries probed so far (faces probed for themselves or for their group).
    pub fn probed(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| e.load(Ordering::Relaxed) != 0)
            .count()
    }

    /// Face `face`'s region, `None` when its probes found nothing above the horizon (or there
    /// is no such face). The face is probed on the first call, in `body` and `mesh`: the
    /// geometry the map was made for (the same [`HorizonMap::fingerprint_of`]).
    #[inline]
    pub fn region(&self, body: &Body, mesh: &TriMesh, face: u32) -> Option<HorizonRegion> {
        let face = self.entry_face(face);
        let slot = self.entries.get(face as usize)?;
        let mut entry = slot.load(Ordering::Relaxed);
        if entry == 0 {
            let start = Instant::now();
            entry = self.probe_face(SimdLevel::selected(), body, mesh, face as usize);
            slot.store(entry, Ordering::Relaxed);
            let nanos = start.elapsed().as_nanos() as u64;
            self.probe_nanos.fetch_add(nanos, Ordering::Relaxed);
        }
        self.decode(entry)
    }

    /// The region of an entry already probed, `None` for an empty one or one not probed.
    #[inline]
    fn decode(&self, entry: u32) -> Option<HorizonRegion> {
        if entry & !PROBED == 0 {
            return None;
        }
        let mask = (1 << LEVEL_BITS) - 1;
        let sin2_elevation: [f32; AZIMUTH_BINS] = std::array::from_fn(|bin| {
            self.probe.level_sin2[(entry >> (LEVEL_BITS * bin as u32) & mask) as usize]
        });
        let total = sin2_elevation.iter().sum();
        Some(HorizonRegion {
            sin2_elevation,
            total,
        })
    }

    /// The mean share `M` of the cosine-weighted hemisphere the faces' regions cover, over the
    /// faces probed so far (every face of a [`HorizonMap::build`] map); 0 when none is.
    pub fn mean_measure(&self) -> f64 {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for e in &self.entries {
            let e = e.load(Ordering::Relaxed);
            if e != 0 {
                n += 1;
                sum += self.decode(e).map_or(0.0, |r| r.total as f64) / AZIMUTH_BINS as f64;
            }
        }
        sum / n.max(1) as f64
    }
}

impl Clone for HorizonMap {
    fn clone(&self) -> HorizonMap {
        HorizonMap {
            entries: self
                .entries
                .iter()
                .map(|e| AtomicU32::new(e.load(Ordering::Relaxed)))
                .collect(),
            representative: self.representative.clone(),
            cell: self.cell,
            fingerprint: self.fingerprint,
            probe: self.probe.clone(),
            probe_nanos: AtomicU64::new(self.probe_nanos.load(Ordering::Relaxed)),
        }
    }
}

impl HorizonRegion {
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

    /// The Itokawa analog's mesh (seed 1) and its body, flat-shaded.
    fn itokawa() -> (TriMesh, Body) {
        let mesh = crate::geometry::analogs::find("itokawa")
            .expect("the Itokawa analog exists")
            .mesh(1);
        let body = Body::from_mesh(mesh.clone(), false);
        (mesh, body)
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
            sin2_elevation: s2[0],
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
        assert!((0..sphere.faces.len() as u32).all(|f| map.region(&body, &sphere, f).is_none()));
        assert_eq!(map.mean_measure(), 0.0);

        // The Itokawa analog's neck and craters rise over some faces' horizons.
        let (mesh, body) = itokawa();
        let map = HorizonMap::build(&body, &mesh);
        assert!((0..mesh.faces.len() as u32).any(|f| map.region(&body, &mesh, f).is_some()));
        assert!(map.mean_measure() > 0.0 && map.mean_measure() < 0.5);
    }

    #[test]
    fn lazy_entries_are_the_built_ones_in_any_order_and_on_any_thread() {
        let (mesh, body) = itokawa();
        let built = HorizonMap::build(&body, &mesh);
        assert_eq!(built.probed(), mesh.faces.len());
        let lazy = HorizonMap::lazy(&body, &mesh);
        assert_eq!((lazy.probed(), lazy.len()), (0, mesh.faces.len()));
        // Every third face, from the last backwards, from many threads at once (some faces
        // asked for by two threads), then all of them: each entry as the built map's.
        let n = mesh.faces.len() as u32;
        let touched: Vec<u32> = (0..n).rev().step_by(3).collect();
        touched.par_iter().chain(touched.par_iter()).for_each(|&f| {
            lazy.region(&body, &mesh, f);
        });
        assert_eq!(lazy.probed(), touched.len());
        for f in (0..n).rev() {
            let (a, b) = (lazy.region(&body, &mesh, f), built.region(&body, &mesh, f));
            assert_eq!(a.is_some(), b.is_some(), "face {f}");
            if let (Some(a), Some(b)) = (a, b) {
                assert_eq!(
                    a.sin2_elevation.map(f32::to_bits),
                    b.sin2_elevation.map(f32::to_bits)
                );
                assert_eq!(a.total.to_bits(), b.total.to_bits(), "face {f}");
            }
        }
        assert_eq!(lazy.probed(), mesh.faces.len());
        assert_eq!(lazy.mean_measure(), built.mean_measure());
        // The bounds are the sin² of the bound elevations, and a bin's bound rises with the
        // probes that hit: some faces reach the highest.
        let levels: Vec<f32> = BOUND_ELEVATIONS_DEG
            .iter()
            .map(|e| e.to_radians().sin().powi(2))
            .collect();
        let mut highest = false;
        for f in 0..n {
            if let Some(r) = built.region(&body, &mesh, f) {
                assert!(
                    r.sin2_elevation
                        .iter()
                        .all(|s| *s == 0.0 || levels.contains(s))
                );
                highest |= r.sin2_elevation.contains(&levels[4]);
            }
        }
        assert!(highest);
        // A face past the end has no region, and probes nothing.
        assert!(lazy.region(&body, &mesh, n).is_none());
    }

    #[test]
    fn grouped_faces_share_the_entry_of_their_cells_first_face() {
        let (mesh, body) = itokawa();
        let per_face = HorizonMap::lazy(&body, &mesh);
        let n = mesh.faces.len() as u32;
        assert!((0..n).all(|f| per_face.entry_face(f) == f));
        assert_eq!(HorizonMap::lazy_grouped(&body, &mesh, 0.0).cell(), 0.0);
        // Cells of about three mean edges: a handful of faces each.
        let edge = (2.0 * mesh.area() / n as f64).sqrt();
        let cell = 3.0 * edge;
        let grouped = HorizonMap::lazy_grouped(&body, &mesh, cell);
        assert_eq!(grouped.cell(), cell);
        let cell_of = |f: u32| {
            let [a, b, c] = mesh.triangle(f as usize);
            ((a + b + c) / 3.0 / cell).floor()
        };
        let lean = |f: u32| {
            let n = mesh.face_normal(f as usize);
            let axis = n.abs().max_position();
            (axis, n[axis] < 0.0)
        };
        let mut firsts = std::collections::HashSet::new();
        for f in 0..n {
            let first = grouped.entry_face(f);
            assert!(first <= f);
            assert_eq!(cell_of(first), cell_of(f), "face {f}");
            assert_eq!(lean(first), lean(f), "face {f}");
            assert_eq!(grouped.entry_face(first), first);
            firsts.insert(first);
        }
        assert!(
            firsts.len() * 2 < n as usize,
            "{} groups of {n} faces",
            firsts.len()
        );
        // The same groups built again, and each face's region its first face's own, probed
        // from two threads in opposite orders.
        let again = HorizonMap::lazy_grouped(&body, &mesh, cell);
        assert!((0..n).all(|f| again.entry_face(f) == grouped.entry_face(f)));
        rayon::join(
            || {
                (0..n).for_each(|f| {
                    grouped.region(&body, &mesh, f);
                })
            },
            || {
                (0..n).rev().for_each(|f| {
                    grouped.region(&body, &mesh, f);
                })
            },
        );
        assert_eq!(grouped.probed(), firsts.len());
        for f in 0..n {
            assert_eq!(
                grouped.region(&body, &mesh, f),
                per_face.region(&body, &mesh, grouped.entry_face(f)),
                "face {f}"
            );
        }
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

//! Surface detail as seeded displacements of a refined mesh: craters (power-law sizes, bowl
//! and raised rim), boulders (half-buried domes) and fractal roughness (fBm gradient noise).
//!
//! All sizes are fractions of the body's size (largest vertex distance from the centre of
//! mass), so the same settings suit every body. Displacements are along the area-weighted
//! vertex normals of the refined, undisplaced mesh; distances to crater and boulder centres are
//! measured in 3-D from a centre placed on the surface (area-uniformly), so bilobed bodies get
//! craters on either lobe.

use std::path::Path;

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::noise::{SplitMix64, fbm};
use super::subdivide::refine;
use crate::error::{RenderError, Result};
use crate::geometry::TriMesh;

/// The detail settings (a shape spec's `[detail]`; analogs use their own presets). A key left
/// out of a table takes its value from the table's `Default`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetailSpec {
    /// Add detail to the base models.
    pub enabled: bool,
    /// Refine (midpoint subdivision) to about this many faces first.
    pub refine_faces: usize,
    /// Craters.
    pub craters: CraterSpec,
    /// Boulders.
    pub boulders: BoulderSpec,
    /// Fractal roughness.
    pub roughness: RoughnessSpec,
}

impl Default for DetailSpec {
    fn default() -> Self {
        DetailSpec {
            enabled: false,
            refine_faces: 40_000,
            craters: CraterSpec::default(),
            boulders: BoulderSpec::default(),
            roughness: RoughnessSpec::default(),
        }
    }
}

/// Craters: `count` bowls with radii from a power law `N(>R) ∝ R^-slope` on
/// `[min_radius, max_radius]`. Profile at `x = d/R`: a paraboloid bowl
/// `h = −depth + (depth + rim)·x²` inside, a rim falling smoothly (cubic Hermite) to zero at
/// `x = 2` outside; `depth = depth_ratio·2R`, `rim = rim_ratio·2R`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CraterSpec {
    /// Number of craters.
    pub count: u32,
    /// Smallest radius (fraction of the body's size).
    pub min_radius: f64,
    /// Largest radius.
    pub max_radius: f64,
    /// Cumulative power-law slope.
    pub slope: f64,
    /// Depth (below the surrounding surface) over diameter.
    pub depth_ratio: f64,
    /// Rim height over diameter.
    pub rim_ratio: f64,
}

impl Default for CraterSpec {
    fn default() -> Self {
        CraterSpec {
            count: 40,
            min_radius: 0.04,
            max_radius: 0.3,
            slope: 2.0,
            depth_ratio: 0.1,
            rim_ratio: 0.02,
        }
    }
}

/// Boulders: `count` half-buried domes `h = height_ratio·R·√(1 − x²)`, radii from a power law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoulderSpec {
    /// Number of boulders.
    pub count: u32,
    /// Smallest radius (fraction of the body's size).
    pub min_radius: f64,
    /// Largest radius.
    pub max_radius: f64,
    /// Cumulative power-law slope.
    pub slope: f64,
    /// Height over radius.
    pub height_ratio: f64,
}

impl Default for BoulderSpec {
    fn default() -> Self {
        BoulderSpec {
            count: 0,
            min_radius: 0.02,
            max_radius: 0.06,
            slope: 2.5,
            height_ratio: 0.5,
        }
    }
}

/// Fractal roughness: `amplitude · fbm(p)` with `octaves` octaves from `base_frequency`
/// (cycles per body size), amplitude ratio `gain` per octave.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoughnessSpec {
    /// Amplitude (fraction of the body's size); 0 disables.
    pub amplitude: f64,
    /// Lowest frequency.
    pub base_frequency: f64,
    /// Octaves.
    pub octaves: u32,
    /// Amplitude ratio between octaves.
    pub gain: f64,
}

impl Default for RoughnessSpec {
    fn default() -> Self {
        RoughnessSpec {
            amplitude: 0.005,
            base_frequency: 3.0,
            octaves: 5,
            gain: 0.5,
        }
    }
}

impl DetailSpec {
    /// Checks ranges; errors name the spec file and key.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |key: &str, message: &str| {
            Err(RenderError::SceneValue {
                path: path.to_path_buf(),
                key: format!("detail.{key}"),
                message: message.to_string(),
            })
        };
        let c = &self.craters;
        if !(c.min_radius > 0.0 && c.min_radius <= c.max_radius && c.max_radius < 1.0) {
            return bad("craters", "need 0 < min_radius ≤ max_radius < 1");
        }
        if !(c.depth_ratio >= 0.0 && c.depth_ratio < 0.5 && c.rim_ratio >= 0.0 && c.rim_ratio < 0.5)
        {
            return bad(
                "craters",
                "depth_ratio and rim_ratio must be within [0, 0.5)",
            );
        }
        let b = &self.boulders;
        if !(b.min_radius > 0.0 && b.min_radius <= b.max_radius && b.max_radius < 1.0) {
            return bad("boulders", "need 0 < min_radius ≤ max_radius < 1");
        }
        if !(b.height_ratio >= 0.0 && b.height_ratio <= 1.0) {
            return bad("boulders.height_ratio", "must be within [0, 1]");
        }
        let r = &self.roughness;
        if !(r.amplitude >= 0.0 && r.amplitude < 0.2 && r.base_frequency > 0.0 && r.octaves <= 12) {
            return bad(
                "roughness",
                "need 0 ≤ amplitude < 0.2, base_frequency > 0, octaves ≤ 12",
            );
        }
        Ok(())
    }
}

/// A random point on the surface, uniform in area.
fn surface_sampler(mesh: &TriMesh) -> impl Fn(&mut SplitMix64) -> DVec3 + '_ {
    let mut cdf = Vec::with_capacity(mesh.faces.len());
    let mut acc = 0.0;
    for i in 0..mesh.faces.len() {
        let [a, b, c] = mesh.triangle(i);
        acc += 0.5 * (b - a).cross(c - a).length();
        cdf.push(acc);
    }
    move |g: &mut SplitMix64| {
        let x = g.uniform() * acc;
        let i = cdf.partition_point(|&c| c < x).min(cdf.len() - 1);
        let [a, b, c] = mesh.triangle(i);
        let (mut u, mut v) = (g.uniform(), g.uniform());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        a + u * (b - a) + v * (c - a)
    }
}

/// The crater height profile at `x = d/R` for depth `depth` and rim height `rim`.
pub fn crater_profile(x: f64, depth: f64, rim: f64) -> f64 {
    if x < 1.0 {
        -depth + (depth + rim) * x * x
    } else if x < 2.0 {
        let s = x - 1.0;
        rim * (1.0 - s) * (1.0 - s) * (1.0 + 2.0 * s)
    } else {
        0.0
    }
}

/// Refines `mesh` and displaces it with craters, boulders and roughness from `seed`.
pub fn apply_detail(mesh: &TriMesh, spec: &DetailSpec, seed: u64) -> TriMesh {
    let mut m = refine(mesh, spec.refine_faces);
    let centre = m.mass_properties().centroid;
    let size = m.max_distance_from(centre);
    let normals = m.vertex_normals();
    let (c, b) = (&spec.craters, &spec.boulders);
    let (craters, boulders) = {
        let sample = surface_sampler(&m);
        // `count` (centre, radius) pairs from their own stream of `seed`.
        let place = |stream: u64, count: u32, min_radius: f64, max_radius: f64, slope: f64| {
            let mut g = SplitMix64::new(seed, stream);
            (0..count)
                .map(|_| {
                    let r = size * g.power_law(min_radius, max_radius, slope);
                    (sample(&mut g), r)
                })
                .collect::<Vec<(DVec3, f64)>>()
        };
        (
            place(0xC4A7, c.count, c.min_radius, c.max_radius, c.slope),
            place(0xB017, b.count, b.min_radius, b.max_radius, b.slope),
        )
    };
    let rough = spec.roughness;
    let noise_seed = crate::sampling::splitmix64_finalise(seed ^ 0x5EED);
    let heights: Vec<f64> = m
        .vertices
        .par_iter()
        .map(|&p| {
            let mut h = 0.0;
            for &(q, r) in &craters {
                let d = p.distance(q);
                if d < 2.0 * r {
                    h += crater_profile(d / r, c.depth_ratio * 2.0 * r, c.rim_ratio * 2.0 * r);
                }
            }
            for &(q, r) in &boulders {
                let x = p.distance(q) / r;
                if x < 1.0 {
                    h += b.height_ratio * r * (1.0 - x * x).sqrt();
                }
            }
            if rough.amplitude > 0.0 && rough.octaves > 0 {
                h += rough.amplitude
                    * size
                    * fbm(
                        noise_seed,
                        (p - centre) / size,
                        rough.base_frequency,
                        rough.octaves,
                        rough.gain,
                    );
            }
            h
        })
        .collect();
    for ((v, n), h) in m.vertices.iter_mut().zip(&normals).zip(heights) {
        *v += h * *n;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_left_out_takes_its_tables_default() {
        let spec: DetailSpec =
            toml::from_str("enabled = true\n[craters]\ncount = 3\n[roughness]\ngain = 0.25")
                .unwrap();
        let expected = DetailSpec {
            enabled: true,
            craters: CraterSpec {
                count: 3,
                ..CraterSpec::default()
            },
            roughness: RoughnessSpec {
                gain: 0.25,
                ..RoughnessSpec::default()
            },
            ..DetailSpec::default()
        };
        assert_eq!(spec, expected);
        assert_eq!(
            toml::from_str::<DetailSpec>("").unwrap(),
            DetailSpec::default()
        );
    }

    #[test]
    fn crater_profile_is_a_bowl_with_a_rim_and_continuous() {
        assert_eq!(crater_profile(0.0, 0.2, 0.04), -0.2);
        assert!((crater_profile(1.0 - 1e-12, 0.2, 0.04) - 0.04).abs() < 1e-9);
        assert!((crater_profile(1.0, 0.2, 0.04) - 0.04).abs() < 1e-12);
        assert!(crater_profile(1.999_999, 0.2, 0.04).abs() < 1e-9);
        assert_eq!(crater_profile(3.0, 0.2, 0.04), 0.0);
    }

    #[test]
    fn detail_is_seeded_closed_and_bounded() {
        let s = TriMesh::icosphere(1.0, DVec3::ZERO, 3);
        let spec = DetailSpec {
            enabled: true,
            refine_faces: 5000,
            boulders: BoulderSpec {
                count: 20,
                ..BoulderSpec::default()
            },
            ..DetailSpec::default()
        };
        let a = apply_detail(&s, &spec, 11);
        let b = apply_detail(&s, &spec, 11);
        let c = apply_detail(&s, &spec, 12);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.faces.len() >= 2500 && a.edge_report().is_closed());
        let r: Vec<f64> = a.vertices.iter().map(|v| v.length()).collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(lo > 0.8 && hi < 1.1, "{lo} {hi}");
        // Something was displaced: craters deepen the surface somewhere by > 1 %.
        assert!(lo < 0.99);
        assert!(a.mass_properties().volume > 0.0);
    }
}

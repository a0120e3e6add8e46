//! Built-in *analog* shapes: generated stand-ins for the 15 bodies of the study, used when no
//! shapes directory is given, so that the study runs on a fresh machine.
//!
//! They are **not** the real shape models. Each is a tri-axial ellipsoid with the body's
//! published overall dimensions, or, for the two-lobed bodies (67P, Itokawa, Toutatis, Mithra),
//! two ellipsoidal lobes blended by a smooth union, with seeded craters and fractal roughness
//! (and boulders on the rubble piles Bennu and Itokawa). Everything that reports them labels
//! them "(analog)".
//!
//! Dimensions are full axes in km, approximate, from the sources named per body. Where no
//! tri-axial figure is published to our knowledge, the mean diameter is used with assumed axis
//! ratios, and the source says so. The lobe placement of the bilobed bodies is our own
//! approximation of the published overall size. Units do not matter for a study that normalises (every shape
//! is normalised), but the proportions do.
//!
//! The surface is a radial (star-shaped) mesh about a point inside both lobes: an icosphere
//! whose vertices are moved to the outermost root of the lobes' implicit function.

use glam::DVec3;

use super::detail::{BoulderSpec, CraterSpec, DetailSpec, RoughnessSpec, apply_detail};
use crate::geometry::TriMesh;

/// One ellipsoidal lobe: full axes (km) and centre (km).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    /// Full axes along x, y, z.
    pub axes: [f64; 3],
    /// Centre.
    pub centre: [f64; 3],
}

/// The description of one analog.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Analog {
    /// Key used in scenes (`body.analog`) and shape specs (default the lower-case name).
    pub key: &'static str,
    /// The body's name.
    pub name: &'static str,
    /// One lobe (ellipsoid) or two (contact binary / bilobed).
    pub lobes: &'static [Lobe],
    /// Rubble pile: boulders are added.
    pub rubble_pile: bool,
    /// Where the dimensions come from.
    pub source: &'static str,
}

/// A lobe centred at the origin.
const fn ell(a: f64, b: f64, c: f64) -> Lobe {
    lobe([a, b, c], [0.0, 0.0, 0.0])
}

/// A lobe of semi-axes `axes` centred at `centre`.
const fn lobe(axes: [f64; 3], centre: [f64; 3]) -> Lobe {
    Lobe { axes, centre }
}

/// The 15 analogs (plus the Hebe stand-in's own analog).
pub const ANALOGS: &[Analog] = &[
    Analog {
        key: "bennu",
        name: "Bennu",
        lobes: &[ell(0.565, 0.535, 0.508)],
        rubble_pile: true,
        source: "Lauretta et al. 2019, Nature 568, 55 (OSIRIS-REx)",
    },
    Analog {
        key: "pallas",
        name: "Pallas",
        lobes: &[ell(569.0, 525.0, 500.0)],
        rubble_pile: false,
        source: "Marsset et al. 2020, Nature Astronomy 4, 569 (VLT/SPHERE), approximate",
    },
    Analog {
        key: "juno",
        name: "Juno",
        lobes: &[ell(320.0, 267.0, 200.0)],
        rubble_pile: false,
        source: "commonly quoted tri-axial dimensions (cf. Viikinkoski et al. 2015), approximate",
    },
    Analog {
        key: "iris",
        name: "Iris",
        lobes: &[ell(268.0, 234.0, 180.0)],
        rubble_pile: false,
        source: "approximate tri-axial figure (cf. Hanuš et al. 2019, D ≈ 214 km)",
    },
    Analog {
        key: "flora",
        name: "Flora",
        lobes: &[ell(154.0, 140.0, 126.0)],
        rubble_pile: false,
        source: "mean diameter ≈ 140 km (Hanuš et al. 2017); axis ratios 1.1 : 1 : 0.9 assumed",
    },
    Analog {
        key: "astraea",
        name: "Astraea",
        lobes: &[ell(167.0, 123.0, 82.0)],
        rubble_pile: false,
        source: "approximate tri-axial figure quoted for 5 Astraea (cf. Hanuš et al. 2017)",
    },
    Analog {
        key: "lutetia",
        name: "Lutetia",
        lobes: &[ell(121.0, 101.0, 75.0)],
        rubble_pile: false,
        source: "Sierks et al. 2011, Science 334, 487 (Rosetta OSIRIS)",
    },
    Analog {
        key: "gaspra",
        name: "Gaspra",
        lobes: &[ell(18.2, 10.5, 8.9)],
        rubble_pile: false,
        source: "Thomas et al. 1994, Icarus 107, 23 (Galileo)",
    },
    Analog {
        key: "ida",
        name: "Ida",
        lobes: &[ell(59.8, 25.4, 18.6)],
        rubble_pile: false,
        source: "Thomas et al. 1996, Icarus 120, 20 (Galileo)",
    },
    Analog {
        key: "parthenope",
        name: "Parthenope",
        lobes: &[ell(168.0, 153.0, 138.0)],
        rubble_pile: false,
        source: "mean diameter ≈ 153 km (IRAS/NEOWISE); axis ratios 1.1 : 1 : 0.9 assumed",
    },
    Analog {
        key: "hebe",
        name: "Hebe",
        lobes: &[ell(205.0, 185.0, 170.0)],
        rubble_pile: false,
        source: "Marsset et al. 2017, A&A 604, A64 (VLT/SPHERE), approximate",
    },
    Analog {
        key: "eros",
        name: "Eros",
        lobes: &[ell(34.4, 11.2, 11.2)],
        rubble_pile: false,
        source: "Veverka et al. 2000, Science 289, 2088 (NEAR)",
    },
    Analog {
        key: "toutatis",
        name: "Toutatis",
        lobes: &[
            lobe([2.9, 2.3, 1.95], [0.0, 0.0, 0.0]),
            lobe([1.95, 1.75, 1.6], [2.325, 0.0, 0.1]),
        ],
        rubble_pile: false,
        source: "overall 4.75 × 1.95 km, bilobed (Huang et al. 2013, Sci. Rep. 3, 3411, Chang'e-2); \
                 lobe sizes approximate",
    },
    Analog {
        key: "mithra",
        name: "Mithra",
        lobes: &[
            lobe([1.3, 1.65, 1.44], [0.0, 0.0, 0.0]),
            lobe([1.2, 1.5, 1.35], [1.1, 0.05, 0.0]),
        ],
        rubble_pile: false,
        source: "overall 2.35 × 1.65 × 1.44 km, contact binary (Brozović et al. 2010, Icarus \
                 208, 207); lobe sizes approximate",
    },
    Analog {
        key: "itokawa",
        name: "Itokawa",
        lobes: &[
            lobe([0.35, 0.294, 0.209], [0.0, 0.0, 0.0]),
            lobe([0.22, 0.2, 0.17], [0.25, 0.0, 0.01]),
        ],
        rubble_pile: true,
        source: "overall 0.535 × 0.294 × 0.209 km, body and head (Fujiwara et al. 2006, \
                 Science 312, 1330); lobe sizes approximate",
    },
    Analog {
        key: "67p",
        name: "67P",
        lobes: &[
            lobe([4.1, 3.3, 1.8], [0.0, 0.0, 0.0]),
            lobe([2.6, 2.3, 1.8], [1.2, 0.0, 1.5]),
        ],
        rubble_pile: false,
        source: "large lobe 4.1 × 3.3 × 1.8 km, small lobe 2.6 × 2.3 × 1.8 km (Sierks et al. \
                 2015, Science 347, aaa1044); lobe placement approximate",
    },
];

/// The analog with `key` (case-insensitive).
pub fn find(key: &str) -> Option<&'static Analog> {
    ANALOGS.iter().find(|a| a.key.eq_ignore_ascii_case(key))
}

/// Icosphere subdivisions of the analog meshes (20,480 faces).
pub const ANALOG_SUBDIVISIONS: u32 = 5;

/// Smooth-union blend width of two lobes (in units of the implicit function).
const BLEND: f64 = 0.12;

impl Analog {
    /// Implicit function: negative inside. One lobe: `|(p − c)/s| − 1`; two: their smooth
    /// minimum `−k·ln(e^(−f1/k) + e^(−f2/k))`, which rounds the neck.
    fn implicit(&self, p: DVec3) -> f64 {
        let f = |l: &Lobe| {
            let s = 0.5 * DVec3::from_array(l.axes);
            ((p - DVec3::from_array(l.centre)) / s).length() - 1.0
        };
        match self.lobes {
            [one] => f(one),
            [a, b] => {
                let (fa, fb) = (f(a), f(b));
                let m = fa.min(fb);
                m - BLEND * ((-(fa - m) / BLEND).exp() + (-(fb - m) / BLEND).exp()).ln()
            }
            _ => unreachable!("analogs have one or two lobes"),
        }
    }

    /// A point inside every lobe, from which the body is star-shaped.
    fn star_centre(&self) -> DVec3 {
        match self.lobes {
            [one] => DVec3::from_array(one.centre),
            [a, b] => {
                let (ca, cb) = (DVec3::from_array(a.centre), DVec3::from_array(b.centre));
                let u = (cb - ca).normalize();
                let radius =
                    |l: &Lobe, dir: DVec3| 1.0 / (dir / (0.5 * DVec3::from_array(l.axes))).length();
                // Along the centre line, lobe a covers [0, ra], lobe b covers [d − rb, d].
                let d = ca.distance(cb);
                let lo = d - radius(b, -u);
                let hi = radius(a, u);
                ca + u * (0.5 * (lo.max(0.0) + hi.min(d)))
            }
            _ => unreachable!("analogs have one or two lobes"),
        }
    }

    /// The smooth (detail-free) analog surface, in km.
    pub fn smooth_mesh(&self) -> TriMesh {
        let o = self.star_centre();
        let far = self
            .lobes
            .iter()
            .map(|l| {
                DVec3::from_array(l.centre).distance(o)
                    + 0.5 * l.axes[0].max(l.axes[1]).max(l.axes[2])
            })
            .fold(0.0, f64::max)
            * 1.5;
        let mut m = TriMesh::icosphere(1.0, DVec3::ZERO, ANALOG_SUBDIVISIONS);
        m.map_vertices(|u| {
            // March in from outside to the first point inside, then bisect: the outermost root.
            let steps = 400;
            let mut outer = far;
            let mut inner = 0.0;
            for k in 1..=steps {
                let r = far * (1.0 - k as f64 / steps as f64);
                if self.implicit(o + u * r) < 0.0 {
                    inner = r;
                    break;
                }
                outer = r;
            }
            for _ in 0..60 {
                let mid = 0.5 * (inner + outer);
                if self.implicit(o + u * mid) < 0.0 {
                    inner = mid;
                } else {
                    outer = mid;
                }
            }
            o + u * (0.5 * (inner + outer))
        });
        m
    }

    /// The detail preset of the analogs: craters and roughness on every body, boulders on the
    /// rubble piles.
    pub fn detail(&self) -> DetailSpec {
        DetailSpec {
            enabled: true,
            refine_faces: 0,
            craters: CraterSpec {
                count: 30,
                min_radius: 0.04,
                max_radius: 0.25,
                ..CraterSpec::default()
            },
            boulders: BoulderSpec {
                count: if self.rubble_pile { 40 } else { 0 },
                ..BoulderSpec::default()
            },
            roughness: RoughnessSpec {
                amplitude: 0.004,
                ..RoughnessSpec::default()
            },
        }
    }

    /// The analog mesh with its surface detail, seeded by `seed` (km, body frame of the lobes).
    pub fn mesh(&self, seed: u64) -> TriMesh {
        let key_hash = self.key.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        });
        apply_detail(&self.smooth_mesh(), &self.detail(), seed ^ key_hash)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_study_body_has_an_analog() {
        for k in [
            "bennu",
            "pallas",
            "juno",
            "iris",
            "flora",
            "astraea",
            "lutetia",
            "gaspra",
            "ida",
            "parthenope",
            "eros",
            "toutatis",
            "mithra",
            "itokawa",
            "67p",
        ] {
            assert!(find(k).is_some(), "{k}");
        }
        assert!(find("Eros").is_some());
        assert!(find("vesta").is_none());
    }

    #[test]
    fn ellipsoid_analog_has_its_dimensions() {
        let a = find("eros").unwrap();
        let m = a.smooth_mesh();
        let (lo, hi) = m.vertices.iter().fold(
            (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
            |(l, h), v| (l.min(*v), h.max(*v)),
        );
        let size = hi - lo;
        assert!(
            (size.x - 34.4).abs() < 0.05 && (size.y - 11.2).abs() < 0.05,
            "{size:?}"
        );
    }

    #[test]
    fn bilobed_analog_is_closed_positive_and_has_a_neck() {
        let a = find("67p").unwrap();
        let m = a.mesh(1);
        assert!(m.edge_report().is_closed());
        let p = m.mass_properties();
        assert!(p.volume > 0.0);
        // The hull is noticeably larger than the body: concave neck.
        let hull = crate::geometry::hull::hull_volume(&m.vertices);
        assert!(1.0 - p.volume / hull > 0.05, "{}", 1.0 - p.volume / hull);
        assert_eq!(m, a.mesh(1));
    }
}

//! The Sun of a scene (`[sun]`, docs/conventions.md §2): a directional source, given either as a world
//! direction or as phase angle and image azimuth at the body's centre of mass.

use glam::DVec3;
use serde::Serialize;

use super::{Invalid, bad, finite, finite_vector, in_range, positive};

/// How the Sun's direction is given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SunDirection {
    /// Vector from the body's centre of mass toward the Sun, world frame (normalised when the
    /// world is built).
    World(DVec3),
    /// Phase angle and image azimuth at the centre of mass (docs/conventions.md §2), degrees; see
    /// [`crate::camera::sun_from_phase_azimuth`] for the frame they are measured in.
    PhaseAzimuth {
        /// Phase angle α in [0, 180].
        phase_deg: f64,
        /// Azimuth from image +u toward image up.
        azimuth_deg: f64,
    },
}

/// The Sun: a directional source.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SunSpec {
    /// Direction toward the Sun.
    pub direction: SunDirection,
    /// Irradiance on a surface normal to the Sun, W/m².
    pub irradiance: f64,
    /// Angular radius of the solar disc (0 = a delta light, hard shadows).
    pub angular_radius_deg: f64,
}

impl Default for SunSpec {
    /// Phase 0 (the Sun behind the camera), irradiance 1, a point Sun.
    fn default() -> Self {
        SunSpec::phase_azimuth(0.0, 0.0)
    }
}

impl SunSpec {
    /// A point Sun of unit irradiance at the given phase and azimuth (degrees).
    pub fn phase_azimuth(phase_deg: f64, azimuth_deg: f64) -> Self {
        SunSpec {
            direction: SunDirection::PhaseAzimuth {
                phase_deg,
                azimuth_deg,
            },
            irradiance: 1.0,
            angular_radius_deg: 0.0,
        }
    }

    /// A point Sun of unit irradiance toward world direction `direction`.
    pub fn toward(direction: DVec3) -> Self {
        SunSpec {
            direction: SunDirection::World(direction),
            ..SunSpec::default()
        }
    }

    /// Checks every value; on failure returns the offending key (relative to `[sun]`) and the
    /// problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        match self.direction {
            SunDirection::World(d) => {
                finite_vector("direction", d)?;
                if d.length() < 1e-12 {
                    return bad("direction", "must not be the zero vector");
                }
            }
            SunDirection::PhaseAzimuth {
                phase_deg,
                azimuth_deg,
            } => {
                in_range("phase_deg", phase_deg, 0.0, 180.0)?;
                finite("azimuth_deg", azimuth_deg)?;
            }
        }
        positive("irradiance", self.irradiance)?;
        in_range("angular_radius_deg", self.angular_radius_deg, 0.0, 10.0)
    }
}

//! The body of a scene (`[body]`): its geometry (a mesh file, a built-in analog or an analytic
//! shape) and its reflectance model.

use std::path::PathBuf;

use glam::DVec3;
use serde::Serialize;

use super::{Invalid, bad, finite_vector, positive};
use crate::brdf::BrdfSpec;

/// The body's geometry.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeSpec {
    /// A Wavefront OBJ: an absolute path, or one relative to [`super::SceneSpec::base_dir`].
    Mesh(PathBuf),
    /// An analytic sphere.
    Sphere {
        /// Radius.
        radius: f64,
        /// Centre.
        center: DVec3,
    },
    /// One of the built-in analog shapes (generated stand-ins for the study's bodies, in km),
    /// by lower-case key.
    Analog(String),
    /// An analytic axis-aligned ellipsoid.
    Ellipsoid {
        /// Semi-axes along x, y, z.
        radii: DVec3,
        /// Centre.
        center: DVec3,
    },
}

/// The body: geometry and reflectance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodySpec {
    /// Geometry.
    pub shape: ShapeSpec,
    /// Reflectance model.
    pub brdf: BrdfSpec,
    /// Interpolate vertex normals (meshes only; default: face normals).
    pub smooth_normals: bool,
}

impl Default for BodySpec {
    /// A unit sphere at the origin, Lambertian with albedo 0.2, face normals.
    fn default() -> Self {
        BodySpec::new(
            ShapeSpec::Sphere {
                radius: 1.0,
                center: DVec3::ZERO,
            },
            BrdfSpec::Lambert { albedo: 0.2 },
        )
    }
}

impl BodySpec {
    /// A body of `shape` and `brdf` with face normals.
    pub fn new(shape: ShapeSpec, brdf: BrdfSpec) -> Self {
        BodySpec {
            shape,
            brdf,
            smooth_normals: false,
        }
    }

    /// Checks the shape and the reflectance model; on failure returns the offending key
    /// (relative to `[body]`) and the problem. A mesh file is only read when the world is built.
    pub fn validate(&self) -> Result<(), Invalid> {
        match &self.shape {
            ShapeSpec::Mesh(path) => {
                if path.as_os_str().to_string_lossy().trim().is_empty() {
                    return bad("mesh", "is empty");
                }
            }
            ShapeSpec::Analog(key) => {
                if crate::geometry::analogs::find(key).is_none() {
                    let known: Vec<&str> = crate::geometry::analogs::ANALOGS
                        .iter()
                        .map(|a| a.key)
                        .collect();
                    return bad(
                        "analog",
                        format!("unknown analog \"{key}\"; known: {}", known.join(", ")),
                    );
                }
            }
            ShapeSpec::Sphere { radius, center } => {
                positive("sphere.radius", *radius)?;
                finite_vector("sphere.center", *center)?;
            }
            ShapeSpec::Ellipsoid { radii, center } => {
                finite_vector("ellipsoid.radii", *radii)?;
                if radii.min_element() <= 0.0 {
                    return bad("ellipsoid.radii", "must all be positive");
                }
                finite_vector("ellipsoid.center", *center)?;
            }
        }
        self.brdf
            .validate()
            .map_err(|(key, message)| (format!("brdf.{key}"), message))
    }
}

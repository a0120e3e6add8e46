//! Writing a [`SceneSpec`] back as the scene TOML that [`SceneSpec::parse`] reads, so that a
//! scene built in code (a study's image, say) can be rendered, kept and varied as a file.
//!
//! Every key is written, defaults included, and every spec is taken apart field by field with
//! no `..`: a field added to a spec does not compile here until the writer writes it. Floats
//! are written in Rust's shortest form that reads back to the same `f64` (`{:?}`), so
//! `parse(write(spec))` equals `spec` exactly. The mesh path is written as the spec holds it,
//! relative to [`SceneSpec::base_dir`] (or absolute): the file belongs in `base_dir`, as a
//! parsed scene's file is. `path` and `base_dir` themselves are not written; reading the file
//! sets them.

use std::fmt::{Display, Write as _};
use std::path::Path;

use glam::DVec3;

use super::{
    BlurSpec, BodySpec, BounceSampling, CameraSpec, Exposure, ImageFormat, Invalid, LookAt,
    NoiseSpec, OutputSpec, RenderSpec, Response, SceneSpec, SensorSpec, ShapeSpec, SunDirection,
    SunSpec, bad,
};
use crate::brdf::{BrdfSpec, HapkeSpec};

/// A TOML float that reads back as `x` exactly.
fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        // `{:?}` is the shortest round-tripping form and always has a `.` or an exponent,
        // both of which TOML reads as a float.
        format!("{x:?}")
    }
}

/// A TOML array of three floats.
fn vector(v: DVec3) -> String {
    format!("[{}, {}, {}]", float(v.x), float(v.y), float(v.z))
}

/// A TOML basic string.
fn string(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// The seed: an integer when TOML's signed 64-bit integers hold it, else its decimal digits
/// as a string (which the reader accepts for seeds above 2⁶³ − 1).
fn seed(seed: u64) -> String {
    match i64::try_from(seed) {
        Ok(_) => seed.to_string(),
        Err(_) => string(&seed.to_string()),
    }
}

/// Starts the table `[name]`, after a blank line.
fn table(t: &mut String, name: &str) {
    let _ = writeln!(t, "\n[{name}]");
}

/// The line `key = value`, `value` already written as TOML.
fn entry(t: &mut String, key: &str, value: impl Display) {
    let _ = writeln!(t, "{key} = {value}");
}

/// The line `key = value` when there is a value; nothing when there is none.
fn optional(t: &mut String, key: &str, value: Option<impl Display>) {
    if let Some(value) = value {
        entry(t, key, value);
    }
}

impl SceneSpec {
    /// The scene as TOML text that [`SceneSpec::parse`] reads back to this spec (with `path`
    /// the file's path and `base_dir` its directory, which should be this spec's `base_dir`
    /// for a relative mesh path to name the same file). Fails only on a mesh path that is not
    /// UTF-8, naming the key.
    pub fn to_toml(&self) -> Result<String, Invalid> {
        let SceneSpec {
            path: _,
            base_dir: _,
            name,
            seed: scene_seed,
            units,
            camera,
            sun,
            body,
            render,
            sensor,
            output,
        } = self;
        let mut t = String::new();
        entry(&mut t, "name", string(name));
        entry(&mut t, "seed", seed(*scene_seed));
        entry(&mut t, "units", string(units));
        write_camera(&mut t, camera);
        write_sun(&mut t, sun);
        write_body(&mut t, body)?;
        write_render(&mut t, render);
        write_sensor(&mut t, sensor);
        write_output(&mut t, output);
        Ok(t)
    }
}

fn write_camera(t: &mut String, camera: &CameraSpec) {
    let CameraSpec {
        resolution: [width, height],
        fov_deg,
        position,
        look_at,
        up,
        distortion,
    } = camera;
    table(t, "camera");
    entry(t, "resolution", format!("[{width}, {height}]"));
    entry(t, "fov_deg", float(*fov_deg));
    entry(t, "position", vector(*position));
    match look_at {
        LookAt::Point(p) => entry(t, "look_at", vector(*p)),
        LookAt::CenterOfMass => entry(t, "look_at_com", true),
    }
    entry(t, "up", vector(*up));
    if let Some(lens) = distortion {
        let mut keys = vec![format!("model = \"{}\"", lens.model.name())];
        for (name, value) in lens.model.coefficients() {
            keys.push(format!("{name} = {}", float(value)));
        }
        if let Some(fx) = lens.fx {
            keys.push(format!("fx = {}", float(fx)));
        }
        if let Some(fy) = lens.fy {
            keys.push(format!("fy = {}", float(fy)));
        }
        if lens.skew != 0.0 {
            keys.push(format!("skew = {}", float(lens.skew)));
        }
        if let Some([u, v]) = lens.principal_point {
            keys.push(format!("principal_point = [{}, {}]", float(u), float(v)));
        }
        entry(t, "distortion", format!("{{ {} }}", keys.join(", ")));
    }
}

fn write_sun(t: &mut String, sun: &SunSpec) {
    let SunSpec {
        direction,
        irradiance,
        angular_radius_deg,
    } = sun;
    table(t, "sun");
    match direction {
        SunDirection::World(d) => entry(t, "direction", vector(*d)),
        SunDirection::PhaseAzimuth {
            phase_deg,
            azimuth_deg,
        } => {
            entry(t, "phase_deg", float(*phase_deg));
            entry(t, "azimuth_deg", float(*azimuth_deg));
        }
    }
    entry(t, "irradiance", float(*irradiance));
    entry(t, "angular_radius_deg", float(*angular_radius_deg));
}

fn write_body(t: &mut String, body: &BodySpec) -> Result<(), Invalid> {
    let BodySpec {
        shape,
        brdf,
        smooth_normals,
    } = body;
    table(t, "body");
    let (key, value) = match shape {
        ShapeSpec::Mesh(path) => ("mesh", string(utf8("body.mesh", path)?)),
        ShapeSpec::Sphere { radius, center } => (
            "sphere",
            format!(
                "{{ radius = {}, center = {} }}",
                float(*radius),
                vector(*center)
            ),
        ),
        ShapeSpec::Analog(key) => ("analog", string(key)),
        ShapeSpec::Ellipsoid { radii, center } => (
            "ellipsoid",
            format!(
                "{{ radii = {}, center = {} }}",
                vector(*radii),
                vector(*center)
            ),
        ),
    };
    entry(t, key, value);
    entry(t, "brdf", format!("{{ {} }}", brdf_keys(brdf)));
    entry(t, "smooth_normals", smooth_normals);
    Ok(())
}

fn utf8<'a>(key: &str, path: &'a Path) -> Result<&'a str, Invalid> {
    path.to_str().map_or_else(
        || bad(key, format!("{} is not valid UTF-8", path.display())),
        Ok,
    )
}

/// The keys of an inline `brdf = { ... }` table.
fn brdf_keys(brdf: &BrdfSpec) -> String {
    let model = string(brdf.model_name());
    match brdf {
        BrdfSpec::Lambert { albedo }
        | BrdfSpec::LommelSeeliger { albedo }
        | BrdfSpec::Mcewen { albedo } => format!("model = {model}, albedo = {}", float(*albedo)),
        BrdfSpec::Principled {
            base_color,
            roughness,
            metallic,
            specular,
        } => format!(
            "model = {model}, base_color = {}, roughness = {}, metallic = {}, specular = {}",
            float(*base_color),
            float(*roughness),
            float(*metallic),
            float(*specular)
        ),
        BrdfSpec::Hapke(HapkeSpec {
            preset,
            w,
            b,
            c,
            b_s0,
            h_s,
            b_c0,
            h_c,
            theta_bar_deg,
            k,
        }) => {
            // With every value given, a preset only names where they came from.
            let preset = preset.map_or(String::new(), |p| {
                format!(", preset = {}", string(p.name()))
            });
            format!(
                "model = {model}{preset}, w = {}, b = {}, c = {}, B0 = {}, h = {}, Bc0 = {}, \
                 hc = {}, theta_bar_deg = {}, K = {}",
                float(*w),
                float(*b),
                float(*c),
                float(*b_s0),
                float(*h_s),
                float(*b_c0),
                float(*h_c),
                float(*theta_bar_deg),
                float(*k)
            )
        }
    }
}

fn write_render(t: &mut String, render: &RenderSpec) {
    let RenderSpec {
        spp,
        max_bounces,
        target,
        centroid_target_px,
        bounce_sampling,
        indirect_fraction,
        indirect_filter_px,
    } = render;
    table(t, "render");
    entry(t, "spp", spp);
    entry(t, "max_bounces", max_bounces);
    optional(t, "target", target.map(float));
    optional(t, "centroid_target_px", centroid_target_px.map(float));
    let sampling: BounceSampling = *bounce_sampling;
    entry(t, "bounce_sampling", string(sampling.name()));
    entry(t, "indirect_fraction", float(*indirect_fraction));
    entry(t, "indirect_filter_px", indirect_filter_px);
}

fn write_sensor(t: &mut String, sensor: &SensorSpec) {
    let SensorSpec {
        bits,
        exposure,
        auto_level,
        full_well_e,
        noise,
        blur,
        format,
        response,
    } = sensor;
    table(t, "sensor");
    entry(t, "bits", bits);
    let exposure = match exposure {
        Exposure::Auto => string("auto"),
        Exposure::SunFacing => string("sun_facing"),
        Exposure::ElectronsPerRadiance(e) => float(*e),
    };
    entry(t, "exposure", exposure);
    entry(t, "auto_level", float(*auto_level));
    entry(t, "full_well_e", float(*full_well_e));
    match response {
        Response::Linear => {}
        Response::Srgb => entry(t, "response", "\"srgb\""),
        Response::Gamma(g) => entry(t, "response", format!("{{ gamma = {} }}", float(*g))),
    }
    match format {
        ImageFormat::Png => entry(t, "format", "\"png\""),
        ImageFormat::Jpeg { quality } => {
            entry(t, "format", "\"jpeg\"");
            entry(t, "jpeg_quality", quality);
        }
    }
    let NoiseSpec {
        shot,
        read_sigma_e,
        dark_current_e,
    } = noise;
    table(t, "sensor.noise");
    entry(t, "shot", shot);
    entry(t, "read_sigma_e", float(*read_sigma_e));
    entry(t, "dark_current_e", float(*dark_current_e));
    if let Some(blur) = blur {
        table(t, "sensor.blur");
        match blur {
            BlurSpec::Gaussian { sigma_px } => entry(t, "gaussian_sigma_px", float(*sigma_px)),
            BlurSpec::Defocus { radius_px } => entry(t, "defocus_radius_px", float(*radius_px)),
            BlurSpec::Motion {
                length_px,
                angle_deg,
            } => {
                entry(t, "motion_length_px", float(*length_px));
                entry(t, "motion_angle_deg", float(*angle_deg));
            }
        }
    }
}

fn write_output(t: &mut String, output: &OutputSpec) {
    let OutputSpec {
        depth,
        normals,
        mask,
    } = output;
    table(t, "output");
    entry(t, "depth", depth);
    entry(t, "normals", normals);
    entry(t, "mask", mask);
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::brdf::HapkePreset;

    /// Writes `spec`, reads it back as the file `dir/written.toml`, and checks it is `spec`.
    fn round_trip(spec: &SceneSpec) {
        let text = spec.to_toml().unwrap();
        let path = spec.base_dir.join("written.toml");
        let back = SceneSpec::parse(&text, &path)
            .unwrap_or_else(|e| panic!("{e}\nin the written scene:\n{text}"));
        let expected = SceneSpec {
            path,
            ..spec.clone()
        };
        assert_eq!(back, expected, "written as:\n{text}");
        // Writing is a function of the spec: the reread spec writes the same text.
        assert_eq!(back.to_toml().unwrap(), text);
    }

    /// Floats that need every digit (or an exponent) to read back exactly.
    const AWKWARD: [f64; 5] = [0.1 + 0.2, 1.0 / 3.0, 1e-7, 123_456_789.123_456_79, 5e-324];

    #[test]
    fn every_shape_round_trips() {
        let shapes = [
            ShapeSpec::Sphere {
                radius: 1.0 / 3.0,
                center: DVec3::new(0.1 + 0.2, -2.5, 1e-9),
            },
            ShapeSpec::Ellipsoid {
                radii: DVec3::new(1.5, 0.7000000000000001, 0.3),
                center: DVec3::new(-0.0, 0.25, 3.0),
            },
            ShapeSpec::Analog("itokawa".into()),
            ShapeSpec::Mesh("models/a \"quoted\" name ü.obj".into()),
            ShapeSpec::Mesh("/abs/eros.obj".into()),
        ];
        for shape in shapes {
            for smooth_normals in [false, true] {
                let mut s = SceneSpec::default().with_shape(shape.clone());
                s.base_dir = "some/dir".into();
                s.body.smooth_normals = smooth_normals;
                round_trip(&s);
            }
        }
    }

    #[test]
    fn every_brdf_round_trips() {
        let brdfs = [
            BrdfSpec::Lambert { albedo: 0.1 + 0.2 },
            BrdfSpec::LommelSeeliger { albedo: 1.0 / 3.0 },
            BrdfSpec::Mcewen { albedo: 0.07 },
            BrdfSpec::Principled {
                base_color: 0.3,
                roughness: 0.123_456_789,
                metallic: 0.0,
                specular: 1.0,
            },
            BrdfSpec::Hapke(HapkeSpec {
                b_c0: 0.4,
                h_c: 0.05,
                k: 1.3,
                ..HapkeSpec::isotropic(0.2)
            }),
        ]
        .into_iter()
        .chain(HapkePreset::ALL.map(|p| BrdfSpec::Hapke(p.spec())));
        for brdf in brdfs {
            round_trip(&SceneSpec::default().with_brdf(brdf));
        }
    }

    #[test]
    fn every_camera_and_sun_round_trips() {
        use crate::camera::distortion::{Distortion, OpenCv, Owen};
        use crate::scene::LensSpec;
        for (i, &x) in AWKWARD.iter().enumerate() {
            let camera = CameraSpec {
                resolution: [17 + i as u32, 65_536],
                fov_deg: 10.0 + x.fract(),
                position: DVec3::new(x, -20.0 - x, 1e10 * x),
                look_at: if i % 2 == 0 {
                    LookAt::CenterOfMass
                } else {
                    LookAt::Point(DVec3::new(x, 0.0, -x))
                },
                up: DVec3::new(0.0, x, 1.0),
                distortion: match i % 3 {
                    0 => None,
                    1 => Some(LensSpec::new(Distortion::Owen(Owen {
                        e1: x,
                        e2: -x,
                        e3: 1e-17,
                        e4: 0.0,
                        e5: x / 3.0,
                        e6: -0.0,
                    }))),
                    _ => Some(LensSpec {
                        fx: Some(1234.5 + x),
                        fy: Some(1000.0 / 3.0),
                        skew: x,
                        principal_point: Some([x, -x]),
                        ..LensSpec::new(Distortion::OpenCv(OpenCv {
                            k1: x,
                            k2: 0.1,
                            k3: -x,
                            k4: 1e-300,
                            k5: 0.0,
                            k6: x * x,
                            p1: 1.0 / 7.0,
                            p2: -x,
                            s1: 2.0,
                            s2: 0.0,
                            s3: x,
                            s4: -1e10,
                        }))
                    }),
                },
            };
            let sun = if i % 2 == 0 {
                SunSpec {
                    direction: SunDirection::World(DVec3::new(x, 1.0, -0.5)),
                    irradiance: 1361.0 + x,
                    angular_radius_deg: 0.266_5,
                }
            } else {
                SunSpec {
                    irradiance: x,
                    ..SunSpec::phase_azimuth(180.0 * x.min(1.0), -33.3 - x)
                }
            };
            let s = SceneSpec::default()
                .with_camera(camera)
                .with_sun(sun)
                .with_name(format!("awkward-{i}"))
                .with_seed(u64::MAX - i as u64);
            round_trip(&s);
        }
    }

    #[test]
    fn seeds_beyond_a_toml_integer_round_trip() {
        for seed in [0, 1, i64::MAX as u64, i64::MAX as u64 + 1, u64::MAX] {
            round_trip(&SceneSpec::default().with_seed(seed));
        }
        let text = SceneSpec::default().with_seed(u64::MAX).to_toml().unwrap();
        assert!(text.contains("seed = \"18446744073709551615\""), "{text}");
        for bad_seed in ["-1", "\"x1\"", "\"18446744073709551616\""] {
            let text = text.replace(
                "seed = \"18446744073709551615\"",
                &format!("seed = {bad_seed}"),
            );
            let e = SceneSpec::parse(&text, Path::new("s.toml")).unwrap_err();
            assert!(e.to_string().contains("seed"), "{bad_seed}: {e}");
        }
    }

    #[test]
    fn every_sensor_and_render_setting_round_trips() {
        let blurs = [
            None,
            Some(BlurSpec::Gaussian {
                sigma_px: 1.0 / 3.0,
            }),
            Some(BlurSpec::Defocus { radius_px: 2.5 }),
            Some(BlurSpec::Motion {
                length_px: 7.25,
                angle_deg: -0.1 - 0.2,
            }),
        ];
        let exposures = [
            Exposure::Auto,
            Exposure::SunFacing,
            Exposure::ElectronsPerRadiance(12_345.678_9),
        ];
        let mut i = 0;
        for blur in blurs {
            for exposure in exposures {
                for format in [ImageFormat::Png, ImageFormat::Jpeg { quality: 73 }] {
                    i += 1;
                    let sensor = SensorSpec {
                        bits: if format == ImageFormat::Png { 12 } else { 8 },
                        exposure,
                        auto_level: 0.9 - 1e-12,
                        full_well_e: 31_000.5,
                        noise: NoiseSpec {
                            shot: i % 2 == 0,
                            read_sigma_e: 0.1 * i as f64,
                            dark_current_e: 1.0 / i as f64,
                        },
                        blur,
                        format,
                        response: match i % 3 {
                            0 => Response::Linear,
                            1 => Response::Srgb,
                            _ => Response::Gamma(2.2 + 1e-13),
                        },
                    };
                    let render = RenderSpec {
                        spp: i,
                        max_bounces: 1 + i % 5,
                        target: (i % 3 == 0).then_some(0.01 + 1e-17),
                        centroid_target_px: (i % 4 == 0).then_some(0.05),
                        bounce_sampling: if i % 2 == 0 {
                            BounceSampling::Brdf
                        } else {
                            BounceSampling::Horizon
                        },
                        indirect_fraction: 1.0 / (1 + i % 7) as f64,
                        indirect_filter_px: i % 17,
                    };
                    let output = OutputSpec {
                        depth: i % 2 == 0,
                        normals: i % 3 == 0,
                        mask: i % 5 == 0,
                    };
                    let s = SceneSpec::default().with_sensor(sensor).with_output(output);
                    round_trip(&SceneSpec { render, ..s });
                }
            }
        }
    }

    #[test]
    fn every_shipped_scene_round_trips() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let spec = SceneSpec::load(&path).unwrap();
                round_trip(&spec);
                n += 1;
            }
        }
        assert!(n >= 10, "only {n} scenes in {}", dir.display());
    }

    #[test]
    fn a_mesh_path_that_is_not_utf8_is_refused_by_key() {
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let name = std::ffi::OsStr::from_bytes(b"bad\xff.obj");
            let s = SceneSpec::mesh(PathBuf::from(name));
            assert_eq!(s.to_toml().unwrap_err().0, "body.mesh");
        }
    }
}

//! The four methods on synthetic images with known answers, all made here: anti-aliased uniform
//! discs and ellipses, and closed-form Lambertian spheres (orthographic: a distant observer).

#![allow(clippy::too_many_arguments)]

use analysis::methods::{Context, Method, Options, REGISTRY, by_name};
use analysis::synthetic::{gaussian, quantise};
use analysis::{Image, Lighting, Refusal};

const ALL: [&str; 7] = [
    "cob",
    "iwc",
    "cls",
    "cls-bin",
    "ef",
    "ef-algebraic",
    "ef-trim",
];

fn method(name: &str) -> Box<dyn Method> {
    by_name(name, &Options::default()).unwrap()
}

fn lit(phase: f64, az: f64) -> Context {
    Context {
        lighting: Some(Lighting::new(phase, az)),
        ..Context::default()
    }
}

/// Mean of `f` over each pixel by `n × n` sub-samples, where a pixel is near an edge (the
/// centre and corner values of `inside` disagree); `f` at the centre elsewhere.
fn render(w: usize, h: usize, n: usize, f: impl Fn(f64, f64) -> f64) -> Image {
    Image::from_fn(w, h, |i, j| {
        let mut acc = 0.0;
        for sj in 0..n {
            for si in 0..n {
                acc += f(
                    i as f64 + (si as f64 + 0.5) / n as f64,
                    j as f64 + (sj as f64 + 0.5) / n as f64,
                );
            }
        }
        (acc / (n * n) as f64) as f32
    })
}

fn ellipse_image(
    w: usize,
    h: usize,
    cu: f64,
    cv: f64,
    a: f64,
    b: f64,
    angle: f64,
    level: f64,
) -> Image {
    let (s, c) = angle.sin_cos();
    render(w, h, 16, |x, y| {
        let (dx, dy) = (x - cu, y - cv);
        let (p, q) = ((c * dx + s * dy) / a, (-s * dx + c * dy) / b);
        if p * p + q * q < 1.0 { level } else { 0.0 }
    })
}

/// Lambert reflectance of a sphere of radius `r` px, peak 1 (independent of the library's own).
fn sphere_image(
    w: usize,
    h: usize,
    cu: f64,
    cv: f64,
    r: f64,
    phase: f64,
    az: f64,
    n: usize,
) -> Image {
    let (sa, ca) = phase.to_radians().sin_cos();
    let (sz, cz) = az.to_radians().sin_cos();
    // Sun in the camera frame (x right, y down, z forward).
    let sun = [sa * cz, -sa * sz, -ca];
    render(w, h, n, |x, y| {
        let (px, py) = ((x - cu) / r, (y - cv) / r);
        let rho2 = px * px + py * py;
        if rho2 >= 1.0 {
            return 0.0;
        }
        let normal = [px, py, -(1.0 - rho2).sqrt()];
        (normal[0] * sun[0] + normal[1] * sun[1] + normal[2] * sun[2]).max(0.0)
    })
}

#[test]
fn uniform_discs_and_ellipses_every_method_within_005_px() {
    let cases = [
        (100.37, 91.81, 40.0, 40.0, 0.0),
        (128.5, 127.0, 55.5, 55.5, 0.0),
        (111.13, 140.62, 70.0, 42.0, 0.5),
        (140.9, 119.2, 60.0, 35.0, -1.2),
    ];
    let ctx = lit(0.0, 0.0);
    for (cu, cv, a, b, angle) in cases {
        let img = ellipse_image(256, 256, cu, cv, a, b, angle, 200.0);
        for name in ALL {
            // Binarised CLS on an ellipse: a binary disc slides along the major axis with nearly
            // equal overlap, so its NCC peak is flat there (see the report).
            if name == "cls-bin" && a != b {
                continue;
            }
            let e = method(name)
                .estimate(&img, &ctx)
                .unwrap_or_else(|err| panic!("{name}: {err}"));
            let err = (e.u - cu).hypot(e.v - cv);
            println!(
                "{name:8} ({cu}, {cv}) a={a} b={b}: error {err:.4} px, radius {:?}",
                e.radius_px
            );
            assert!(
                err < 0.05,
                "{name} on ({cu}, {cv}, {a}, {b}): ({}, {}) is {err} px off",
                e.u,
                e.v
            );
            // EF's radius of a disc is its radius (CLS's templates are limb-darkened, so its
            // best sphere for a uniform disc is larger).
            if a == b && name.starts_with("ef") {
                let r = e.radius_px.unwrap();
                assert!((r - a).abs() < 0.05, "{name} radius {r} vs {a}");
            }
        }
    }
}

/// Closed-form photocentre offsets toward the Sun, in units of R (`docs/design.md`).
fn cob_offset(alpha: f64) -> f64 {
    let pi = std::f64::consts::PI;
    3.0 * pi / 16.0 * alpha.sin() * (1.0 + alpha.cos()) / (alpha.sin() + (pi - alpha) * alpha.cos())
}

fn iwc_offset(alpha: f64) -> f64 {
    let pi = std::f64::consts::PI;
    16.0 * ((pi - alpha) * (2.0 * alpha).sin() + 1.0 - (2.0 * alpha).cos())
        / (15.0 * pi * (1.0 + alpha.cos()).powi(2))
}

#[test]
fn lambertian_spheres_at_phase_0_to_150() {
    // R = 240 px: at the study's scale (R ≈ 200 px) pixelisation alone moves IWC by up to
    // 0.09 % of R at 150°; a little larger keeps that well inside the 0.1 % budget.
    let r = 240.0;
    let mut worst = [0.0f64; ALL.len()];
    for (k, phase) in [0.0, 30.0, 60.0, 90.0, 120.0, 150.0]
        .into_iter()
        .enumerate()
    {
        let az = 37.0 * k as f64 - 20.0;
        let (cu, cv) = (280.0 + 0.31 * k as f64, 279.0 - 0.23 * k as f64);
        let img = sphere_image(560, 560, cu, cv, r, phase, az, 8);
        let ctx = lit(phase, az);
        let [sx, sy] = Lighting::new(phase, az).image_direction();
        for (m, name) in ALL.iter().enumerate() {
            let e = method(name)
                .estimate(&img, &ctx)
                .unwrap_or_else(|err| panic!("{name} at {phase}°: {err}"));
            let (du, dv) = (e.u - cu, e.v - cv);
            let report = match *name {
                "cob" | "iwc" => {
                    let expect = if *name == "cob" {
                        cob_offset(phase.to_radians())
                    } else {
                        iwc_offset(phase.to_radians())
                    };
                    let (eu, ev) = (expect * r * sx, expect * r * sy);
                    let off = (du - eu).hypot(dv - ev) / r;
                    println!(
                        "{name:8} α={phase:5}: offset {:.4} R, closed form {expect:.4} R, miss {:.4} % of R",
                        du.hypot(dv) / r,
                        100.0 * off
                    );
                    assert!(
                        off < 1e-3,
                        "{name} at {phase}°: off the closed form by {:.4} % of R",
                        100.0 * off
                    );
                    off * r
                }
                _ => {
                    let err = du.hypot(dv);
                    let rad = e.radius_px.unwrap();
                    println!(
                        "{name:8} α={phase:5}: centre error {err:.3} px, radius {rad:.2} (true {r})"
                    );
                    let tol = if name.starts_with("ef") { 1.0 } else { 0.5 };
                    assert!(err < tol, "{name} at {phase}°: {err} px off");
                    if name.starts_with("cls") {
                        assert!(
                            (rad - r).abs() < 0.01 * r,
                            "{name} at {phase}°: radius {rad}"
                        );
                    }
                    err
                }
            };
            worst[m] = worst[m].max(report);
        }
    }
    println!("worst: {:?}", ALL.iter().zip(worst).collect::<Vec<_>>());
}

/// A sphere on the boresight of a pinhole camera (focal length `f` px), its limb of radius `r` px
/// centred at `(cu, cv)`: each sub-sample's ray is intersected with the sphere.
fn perspective_sphere(size: usize, cu: f64, cv: f64, r: f64, f: f64, phase: f64, az: f64) -> Image {
    let (sa, ca) = phase.to_radians().sin_cos();
    let (sz, cz) = az.to_radians().sin_cos();
    let sun = [sa * cz, -sa * sz, -ca];
    // Unit radius, centre at distance d: tan(angular radius) = r / f.
    let d = 1.0 / (r / f).atan().sin();
    render(size, size, 8, |x, y| {
        let ray = [x - cu, y - cv, f];
        let len = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
        let ray = ray.map(|c| c / len);
        // |t·ray − (0, 0, d)|² = 1
        let b = ray[2] * d;
        let disc = b * b - (d * d - 1.0);
        if disc <= 0.0 {
            return 0.0;
        }
        let t = b - disc.sqrt();
        let n = [t * ray[0], t * ray[1], t * ray[2] - d];
        (n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2]).max(0.0)
    })
}

#[test]
fn perspective_spheres_with_a_known_focal_length() {
    // Distance / radius = 20, as in the example scenes: orthographic templates would miss by up
    // to ~1 px; with the focal length CLS's templates are seen in perspective too.
    let (cu, cv, r, f) = (256.0, 256.0, 146.5, 2926.0);
    for (phase, az) in [(30.0, 30.0), (90.0, 200.0), (135.0, -60.0)] {
        let img = perspective_sphere(512, cu, cv, r, f, phase, az);
        let ctx = Context {
            lighting: Some(Lighting::new(phase, az)),
            f_px: Some(f),
            body_radius: Some(1.0),
            ..Context::default()
        };
        for name in ["cls", "ef"] {
            let e = method(name).estimate(&img, &ctx).unwrap();
            let err = (e.u - cu).hypot(e.v - cv);
            let range = e.range(&ctx).unwrap();
            let true_range = 1.0 / (r / f).atan().sin();
            println!(
                "{name:8} perspective α={phase}: {err:.3} px, range {range:.4} (true {true_range:.4})"
            );
            assert!(err < 0.5, "{name} at {phase}°: {err}");
            assert!(
                (range - true_range).abs() < 0.01 * true_range,
                "{name}: range {range}"
            );
        }
    }
}

#[test]
fn eight_bit_sphere() {
    let (cu, cv, r) = (300.4, 211.7, 120.0);
    let img = quantise(&sphere_image(512, 512, cu, cv, r, 45.0, 200.0, 4), 230.0);
    let ctx = lit(45.0, 200.0);
    for name in ["cls", "cls-bin", "ef"] {
        let e = method(name).estimate(&img, &ctx).unwrap();
        let err = (e.u - cu).hypot(e.v - cv);
        println!(
            "{name:8} 8-bit α=45°: {err:.3} px, radius {:?}",
            e.radius_px
        );
        assert!(err < 1.0, "{name}: {err}");
    }
}

#[test]
fn blank_saturated_and_border_touching_images_are_refused() {
    let ctx = lit(30.0, 0.0);
    let blank = Image::zeros(128, 128);
    let white = Image::from_fn(128, 128, |_, _| 255.0);
    let edge = ellipse_image(128, 128, 10.0, 64.0, 30.0, 30.0, 0.0, 200.0);
    let mut nan = blank.clone();
    nan.data[77] = f32::NAN;
    for entry in REGISTRY {
        let (name, m) = (entry.name, method(entry.name));
        assert_eq!(m.estimate(&blank, &ctx), Err(Refusal::Blank), "{name}");
        assert_eq!(m.estimate(&white, &ctx), Err(Refusal::Saturated), "{name}");
        assert_eq!(
            m.estimate(&edge, &ctx),
            Err(Refusal::TouchesBorder),
            "{name}"
        );
        assert_eq!(m.estimate(&nan, &ctx), Err(Refusal::InvalidImage), "{name}");
    }
    let disc = ellipse_image(128, 128, 64.0, 64.0, 30.0, 30.0, 0.0, 200.0);
    assert_eq!(
        method("cls").estimate(&disc, &Context::default()),
        Err(Refusal::MissingLighting)
    );
}

/// Deterministic Gaussian noise (Box–Muller on a 64-bit LCG).
fn add_noise(img: &Image, sigma: f32, offset: f32, seed: u64) -> Image {
    let mut g = gaussian(seed);
    img.map(|x| (x + offset + sigma * g() as f32).round().clamp(0.0, 255.0))
}

#[test]
fn noisy_8_bit_sphere_with_a_background() {
    let (cu, cv, r, phase, az) = (250.6, 262.2, 150.0, 60.0, 75.0);
    let clean = quantise(&sphere_image(512, 512, cu, cv, r, phase, az, 4), 220.0);
    let img = add_noise(&clean, 3.0, 12.0, 99);
    let ctx = lit(phase, az);
    for (name, tol) in [("cls", 1.0), ("cls-bin", 1.5), ("ef", 1.0)] {
        let e = method(name).estimate(&img, &ctx).unwrap();
        let err = (e.u - cu).hypot(e.v - cv);
        println!(
            "{name:8} noisy α=60°: {err:.3} px, radius {:?}",
            e.radius_px
        );
        assert!(err < tol, "{name}: {err}");
    }
    // A threshold above the noise (background + 5σ) takes the noise's pull toward the frame
    // centre away: CoB on the noisy image then agrees with CoB on the noiseless one.
    let cob = by_name(
        "cob",
        &Options {
            background: Some(12.0 + 15.0),
        },
    )
    .unwrap();
    let noisy = cob.estimate(&img, &ctx).unwrap();
    let offset = Image {
        data: clean.data.iter().map(|&x| x + 12.0).collect(),
        ..clean.clone()
    };
    let quiet = cob.estimate(&offset, &ctx).unwrap();
    let miss = (noisy.u - quiet.u).hypot(noisy.v - quiet.v);
    println!("cob noisy vs noiseless, background subtracted: {miss:.3} px");
    assert!(miss < 0.2, "{miss}");
    let plain = method("cob-raw").estimate(&img, &ctx).unwrap();
    assert!(
        (plain.u - quiet.u).hypot(plain.v - quiet.v) > 1.0,
        "the unthresholded noise pulls"
    );
}

#[test]
fn cob_and_iwc_remove_the_measured_background_by_default() {
    // A small phase-90° sphere in a large frame with a dark-current offset and read noise
    // clipped at zero: the raw forms are pulled toward the frame centre, the default ones
    // (measured background, body pixels only) are not.
    let (cu, cv, r, phase, az) = (190.3, 320.8, 46.0, 90.0, 30.0);
    let clean = quantise(&sphere_image(512, 512, cu, cv, r, phase, az, 4), 200.0);
    let noisy = add_noise(&clean, 4.0, 3.0, 7);
    let ctx = lit(phase, az);
    for (name, raw) in [("cob", "cob-raw"), ("iwc", "iwc-raw")] {
        let truth = method(raw).estimate(&clean, &ctx).unwrap();
        // Noiseless with a black background: the default is the raw form exactly.
        let same = method(name).estimate(&clean, &ctx).unwrap();
        assert_eq!((same.u, same.v), (truth.u, truth.v), "{name}");
        assert_eq!(same.background, Some(0.0));
        let fixed = method(name).estimate(&noisy, &ctx).unwrap();
        let pulled = method(raw).estimate(&noisy, &ctx).unwrap();
        let (miss, pull) = (
            (fixed.u - truth.u).hypot(fixed.v - truth.v),
            (pulled.u - truth.u).hypot(pulled.v - truth.v),
        );
        println!(
            "{name}: noiseless offset {:.2} px; noisy: default misses by {miss:.3} px \
             (background {:?}), raw by {pull:.2} px",
            truth.cee([cu, cv]),
            fixed.background
        );
        assert!(pull > 3.0, "{raw} should be pulled: {pull}");
        assert!(miss < 0.3, "{name}: {miss}");
        assert!(pulled.background.is_none());
    }
}

#[test]
fn a_body_too_small_for_an_outline_is_refused() {
    // One lit pixel, as a distant body (or a star) gives.
    let img = Image::from_fn(64, 64, |i, j| if (i, j) == (32, 31) { 200.0 } else { 0.0 });
    let ctx = lit(30.0, 0.0);
    assert!(method("cob").estimate(&img, &ctx).is_ok());
    for name in ["cls", "ef"] {
        let e = method(name).estimate(&img, &ctx);
        assert!(
            matches!(e, Err(Refusal::NoLimb | Refusal::TooSmall)),
            "{name}: {e:?}"
        );
    }
}

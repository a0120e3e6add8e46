//! The sensor model (docs/conventions.md §4): optical blur → exposure → noise → ADC.
//!
//! Radiance (W/(m²·sr)) is blurred by a normalised PSF (dark outside the image), converted to
//! electrons (`electrons = exposure · radiance`), given Poisson shot noise, Poisson dark
//! current and Gaussian read noise, then digitised: `DN = round(e / gain)` clipped to
//! `[0, 2^bits − 1]`, with `gain = full_well_e / (2^bits − 1)`; a non-linear response
//! ([`spec::Response`]) encodes the fraction of full well first: `DN = round(V(e / full_well_e) ·
//! (2^bits − 1))`. Noise is seeded per pixel from
//! the scene seed, so it too is independent of the thread count.

pub mod spec;

use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, Normal, Poisson};
use rayon::prelude::*;

use crate::sampling::hash;
use spec::{BlurSpec, Exposure, Response, SensorSpec};

/// A point-spread function sampled on the pixel grid, normalised to sum 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    /// Half-width: the kernel is `(2r+1)²`.
    pub radius: usize,
    /// Row-major weights.
    pub weights: Vec<f32>,
}

impl Kernel {
    /// The PSF of a blur specification. Each weight is the PSF integrated over its pixel
    /// (supersampled), so narrow kernels keep their width and every kernel sums to 1.
    pub fn new(blur: &BlurSpec) -> Kernel {
        const SUB: usize = 8;
        let (radius, density): (usize, Box<dyn Fn(f64, f64) -> f64>) = match *blur {
            BlurSpec::Gaussian { sigma_px } => {
                let r = (4.0 * sigma_px).ceil().max(1.0) as usize;
                let s2 = 2.0 * sigma_px * sigma_px;
                (r, Box::new(move |x, y| (-(x * x + y * y) / s2).exp()))
            }
            BlurSpec::Defocus { radius_px } => {
                let r = radius_px.ceil() as usize;
                let r2 = radius_px * radius_px;
                let tiny = radius_px < 0.5 / SUB as f64;
                (
                    r,
                    Box::new(move |x, y| {
                        if x * x + y * y <= r2 || (tiny && x.abs() < 0.5 && y.abs() < 0.5) {
                            1.0
                        } else {
                            0.0
                        }
                    }),
                )
            }
            BlurSpec::Motion {
                length_px,
                angle_deg,
            } => {
                return Kernel::motion(length_px, angle_deg);
            }
        };
        let n = 2 * radius + 1;
        let mut weights = vec![0.0f64; n * n];
        for j in 0..n {
            for i in 0..n {
                let mut acc = 0.0;
                for sj in 0..SUB {
                    for si in 0..SUB {
                        let x = i as f64 - radius as f64 - 0.5 + (si as f64 + 0.5) / SUB as f64;
                        let y = j as f64 - radius as f64 - 0.5 + (sj as f64 + 0.5) / SUB as f64;
                        acc += density(x, y);
                    }
                }
                weights[j * n + i] = acc;
            }
        }
        Self::normalised(radius, weights)
    }

    /// A linear smear of `length` pixels at `angle_deg` (from +u toward image up), sampled
    /// densely along the segment and splatted bilinearly.
    fn motion(length: f64, angle_deg: f64) -> Kernel {
        let (dx, dy) = (angle_deg.to_radians().cos(), -angle_deg.to_radians().sin());
        let radius = (length / 2.0).ceil() as usize + 1;
        let n = 2 * radius + 1;
        let mut weights = vec![0.0f64; n * n];
        let steps = ((length * 64.0).ceil() as usize).max(1);
        for k in 0..steps {
            let t = ((k as f64 + 0.5) / steps as f64 - 0.5) * length;
            let (x, y) = (t * dx + radius as f64, t * dy + radius as f64);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            for (oi, oj, w) in [
                (0, 0, (1.0 - fx) * (1.0 - fy)),
                (1, 0, fx * (1.0 - fy)),
                (0, 1, (1.0 - fx) * fy),
                (1, 1, fx * fy),
            ] {
                let (i, j) = (x0 as usize + oi, y0 as usize + oj);
                if i < n && j < n {
                    weights[j * n + i] += w;
                }
            }
        }
        Self::normalised(radius, weights)
    }

    fn normalised(radius: usize, weights: Vec<f64>) -> Kernel {
        let total: f64 = weights.iter().sum();
        Kernel {
            radius,
            weights: weights.iter().map(|w| (w / total) as f32).collect(),
        }
    }

    /// Convolves a `w × h` image with the kernel; outside the image is dark.
    pub fn apply(&self, image: &[f32], w: usize, h: usize) -> Vec<f32> {
        let r = self.radius as isize;
        let n = 2 * self.radius + 1;
        let mut out = vec![0.0f32; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let mut acc = 0.0f64;
                for kj in 0..n {
                    let sy = y as isize + kj as isize - r;
                    if sy < 0 || sy >= h as isize {
                        continue;
                    }
                    let src = &image[sy as usize * w..(sy as usize + 1) * w];
                    let krow = &self.weights[kj * n..(kj + 1) * n];
                    for (ki, &k) in krow.iter().enumerate() {
                        let sx = x as isize + ki as isize - r;
                        if sx >= 0 && sx < w as isize && k != 0.0 {
                            // The PSF spreads light from (sx, sy) to (x, y): flip the kernel.
                            acc += k as f64 * src[sx as usize] as f64;
                        }
                    }
                }
                *px = acc as f32;
            }
        });
        out
    }
}

/// The sensor's output: digital numbers and the calibration that produced them.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Digital numbers, row-major.
    pub dn: Vec<u16>,
    /// ADC bits.
    pub bits: u32,
    /// Electrons per unit radiance used (from auto exposure or as given).
    pub electrons_per_radiance: f64,
    /// Electrons per DN.
    pub gain_e_per_dn: f64,
    /// Pixels clipped at full scale.
    pub saturated_pixels: usize,
    /// True when the radiance image had no signal at all.
    pub blank: bool,
}

/// Stream tag for the noise generators (distinct from the integrator's dimensions).
const NOISE_STREAM: u64 = 0x6e6f_6973_6500_0000;

/// Runs the sensor model on a radiance image. `sun_facing_radiance` is the radiance of a flat
/// facet facing the Sun as the camera sees it (`World::sun_facing_radiance`), the reference of
/// `exposure = "sun_facing"`.
pub fn expose(
    radiance: &[f32],
    w: usize,
    h: usize,
    spec: &SensorSpec,
    sun_facing_radiance: f64,
    seed: u64,
) -> SensorImage {
    let blurred;
    let signal: &[f32] = match &spec.blur {
        Some(b) => {
            blurred = Kernel::new(b).apply(radiance, w, h);
            &blurred
        }
        None => radiance,
    };
    let full_scale = ((1u32 << spec.bits) - 1) as f64;
    let gain = spec.full_well_e / full_scale;
    let peak = signal.iter().fold(0.0f32, |m, &x| m.max(x)) as f64;
    let electrons_per_radiance = match spec.exposure {
        Exposure::Auto if peak > 0.0 => spec.auto_level * spec.full_well_e / peak,
        Exposure::Auto => 0.0,
        Exposure::ElectronsPerRadiance(k) => k,
        Exposure::SunFacing if sun_facing_radiance > 0.0 => {
            spec.auto_level * spec.full_well_e / sun_facing_radiance
        }
        Exposure::SunFacing => 0.0,
    };
    let noise = spec.noise;
    let read = (noise.read_sigma_e > 0.0)
        .then(|| Normal::new(0.0, noise.read_sigma_e).expect("validated sigma"));
    let dark = (noise.dark_current_e > 0.0)
        .then(|| Poisson::new(noise.dark_current_e).expect("validated rate"));
    let dn: Vec<u16> = signal
        .par_iter()
        .enumerate()
        .map(|(k, &l)| {
            let mut e = l.max(0.0) as f64 * electrons_per_radiance;
            if noise.shot || read.is_some() || dark.is_some() {
                let mut rng = SmallRng::seed_from_u64(hash(seed, &[NOISE_STREAM, k as u64]));
                if noise.shot && e > 0.0 {
                    e = Poisson::new(e).map_or(e, |p| p.sample(&mut rng));
                }
                if let Some(d) = &dark {
                    e += d.sample(&mut rng);
                }
                if let Some(r) = &read {
                    e += r.sample(&mut rng);
                }
            }
            match spec.response {
                Response::Linear => (e / gain).round().clamp(0.0, full_scale) as u16,
                response => (response.encode(e / spec.full_well_e) * full_scale)
                    .round()
                    .clamp(0.0, full_scale) as u16,
            }
        })
        .collect();
    let saturated_pixels = dn.iter().filter(|&&d| d as f64 >= full_scale).count();
    SensorImage {
        width: w,
        height: h,
        dn,
        bits: spec.bits,
        electrons_per_radiance,
        gain_e_per_dn: gain,
        saturated_pixels,
        blank: peak <= 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::spec::NoiseSpec;
    use super::*;

    fn stats(v: impl Iterator<Item = f64>) -> (f64, f64) {
        let v: Vec<f64> = v.collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var)
    }

    #[test]
    fn srgb_and_gamma_responses_follow_their_formulas() {
        // 20,000 e⁻ per unit radiance into a 20,000 e⁻ well: the fraction of full well is the
        // radiance. Known sRGB codes: 18 % grey is 118, half is 188 (0.7354·255 = 187.5).
        let radiance = [0.0f32, 0.002, 0.01, 0.18, 0.5, 0.9, 1.0, 1.5];
        let sensor = |response| SensorSpec {
            exposure: Exposure::ElectronsPerRadiance(20_000.0),
            full_well_e: 20_000.0,
            response,
            ..SensorSpec::default()
        };
        let dn = |response| expose(&radiance, 8, 1, &sensor(response), 0.0, 0).dn;
        // sRGB: 12.92·s below 0.0031308, 1.055·s^(1/2.4) − 0.055 above (IEC 61966-2-1).
        assert_eq!(dn(Response::Srgb), vec![0, 7, 25, 118, 188, 243, 255, 255]);
        // s^(1/2.2): 0.002 → 0.0593 → 15.1, 0.01 → 0.1233 → 31.4, 0.5 → 0.7297 → 186.1.
        assert_eq!(
            dn(Response::Gamma(2.2)),
            vec![0, 15, 31, 117, 186, 243, 255, 255]
        );
        // Both encode; the linear response does not.
        assert_eq!(dn(Response::Linear)[3], 46);
        // At 12 bits the same curve, finer: V(0.18)·4095 = 1889.25.
        let twelve = SensorSpec {
            bits: 12,
            ..sensor(Response::Srgb)
        };
        assert_eq!(expose(&[0.18], 1, 1, &twelve, 0.0, 0).dn, vec![1889]);
        // The curve meets itself at the knee (within a code) and is monotone.
        let below = Response::Srgb.encode(0.003_130_8 - 1e-12);
        let above = Response::Srgb.encode(0.003_130_8 + 1e-12);
        assert!((above - below).abs() < 1e-6, "{below} {above}");
        let mut last = -1.0;
        for k in 0..=1000 {
            let v = Response::Srgb.encode(k as f64 / 1000.0);
            assert!(v > last);
            last = v;
        }
    }

    fn spec() -> SensorSpec {
        SensorSpec {
            bits: 16,
            full_well_e: 65535.0,
            ..SensorSpec::default()
        }
    }

    /// The mean and variance of the DN of a `side`² image of uniform `radiance` through
    /// [`spec`] with `electrons_per_radiance` and `noise`, from `seed`.
    fn noise_stats(
        side: usize,
        radiance: f32,
        electrons_per_radiance: f64,
        noise: NoiseSpec,
        seed: u64,
    ) -> (f64, f64) {
        let s = SensorSpec {
            exposure: Exposure::ElectronsPerRadiance(electrons_per_radiance),
            noise,
            ..spec()
        };
        let img = expose(&vec![radiance; side * side], side, side, &s, 1.0, seed);
        stats(img.dn.iter().map(|&d| d as f64))
    }

    #[test]
    fn shot_noise_has_poisson_mean_and_variance() {
        let shot = NoiseSpec {
            shot: true,
            ..NoiseSpec::default()
        };
        let (mean, var) = noise_stats(256, 1.0, 400.0, shot, 3);
        // 65536 samples: the mean is within 0.1 e⁻ (≈ 5σ) and the variance within 3 %.
        assert!((mean - 400.0).abs() < 0.4, "mean {mean}");
        assert!((var / 400.0 - 1.0).abs() < 0.03, "variance {var}");
    }

    #[test]
    fn read_noise_has_the_given_variance() {
        let read = NoiseSpec {
            read_sigma_e: 20.0,
            ..NoiseSpec::default()
        };
        let (mean, var) = noise_stats(256, 1.0, 1000.0, read, 3);
        assert!((mean - 1000.0).abs() < 0.5, "mean {mean}");
        // Rounding adds 1/12 DN² of variance.
        assert!(
            ((var - 1.0 / 12.0) / 400.0 - 1.0).abs() < 0.03,
            "variance {var}"
        );
    }

    #[test]
    fn dark_current_adds_its_mean() {
        let dark = NoiseSpec {
            dark_current_e: 50.0,
            ..NoiseSpec::default()
        };
        let (mean, var) = noise_stats(128, 0.0, 1.0, dark, 1);
        assert!(
            (mean - 50.0).abs() < 0.3 && (var / 50.0 - 1.0).abs() < 0.06,
            "{mean} {var}"
        );
    }

    #[test]
    fn noise_is_reproducible_and_seeded() {
        let radiance = vec![0.5f32; 64 * 64];
        let s = SensorSpec {
            noise: NoiseSpec {
                shot: true,
                read_sigma_e: 3.0,
                dark_current_e: 1.0,
            },
            ..SensorSpec::default()
        };
        let a = expose(&radiance, 64, 64, &s, 1.0, 9);
        assert_eq!(a, expose(&radiance, 64, 64, &s, 1.0, 9));
        assert_ne!(a.dn, expose(&radiance, 64, 64, &s, 1.0, 10).dn);
    }

    #[test]
    fn every_blur_preserves_total_signal() {
        let (w, h) = (64, 64);
        let mut img = vec![0.0f32; w * h];
        for j in 20..40 {
            for i in 25..38 {
                img[j * w + i] = (i + j) as f32;
            }
        }
        let total: f64 = img.iter().map(|&x| x as f64).sum();
        for blur in [
            BlurSpec::Gaussian { sigma_px: 0.3 },
            BlurSpec::Gaussian { sigma_px: 2.5 },
            BlurSpec::Defocus { radius_px: 3.2 },
            BlurSpec::Motion {
                length_px: 7.0,
                angle_deg: 30.0,
            },
        ] {
            let k = Kernel::new(&blur);
            let ksum: f64 = k.weights.iter().map(|&x| x as f64).sum();
            assert!((ksum - 1.0).abs() < 1e-6);
            let out = k.apply(&img, w, h);
            let t: f64 = out.iter().map(|&x| x as f64).sum();
            assert!((t / total - 1.0).abs() < 1e-5, "{blur:?}: {t} vs {total}");
        }
    }

    #[test]
    fn gaussian_kernel_has_the_requested_width() {
        let k = Kernel::new(&BlurSpec::Gaussian { sigma_px: 2.0 });
        let n = 2 * k.radius + 1;
        let var: f64 = (0..n * n)
            .map(|idx| {
                let x = (idx % n) as f64 - k.radius as f64;
                k.weights[idx] as f64 * x * x
            })
            .sum();
        // Pixel integration adds 1/12 px² to the variance of a sampled Gaussian.
        assert!((var - (4.0 + 1.0 / 12.0)).abs() < 0.02, "{var}");
    }

    #[test]
    fn motion_blur_smears_along_its_direction() {
        let (w, h) = (31, 31);
        let mut img = vec![0.0f32; w * h];
        img[15 * w + 15] = 1.0;
        let out = Kernel::new(&BlurSpec::Motion {
            length_px: 10.0,
            angle_deg: 0.0,
        })
        .apply(&img, w, h);
        let row: f32 = out[15 * w..16 * w].iter().sum();
        assert!((row - 1.0).abs() < 1e-5);
        assert!(out[15 * w + 19] > 0.05 && out[15 * w + 11] > 0.05 && out[15 * w + 22] == 0.0);
    }

    #[test]
    fn auto_exposure_maps_peak_to_level_and_clips_and_rounds() {
        let radiance = [0.0f32, 0.2, 0.5, 1.0];
        let s = SensorSpec {
            auto_level: 0.8,
            ..SensorSpec::default()
        };
        let img = expose(&radiance, 4, 1, &s, 1.0, 0);
        assert_eq!(img.dn, vec![0, 41, 102, 204]); // round(0.8·255·x): 40.8 → 41
        let s = SensorSpec {
            exposure: Exposure::ElectronsPerRadiance(40_000.0),
            ..s
        };
        let img = expose(&radiance, 4, 1, &s, 1.0, 0);
        assert_eq!(img.dn, vec![0, 102, 255, 255]); // 8000 e⁻ / (20000/255) = 102
        assert_eq!(img.saturated_pixels, 2);
        let blank = expose(&[0.0; 4], 2, 2, &SensorSpec::default(), 1.0, 0);
        assert!(blank.blank && blank.dn.iter().all(|&d| d == 0));
    }

    #[test]
    fn sun_facing_exposure_maps_the_facets_radiance_to_level_whatever_the_image() {
        let s = SensorSpec {
            exposure: Exposure::SunFacing,
            auto_level: 0.8,
            ..SensorSpec::default()
        };
        // The facet's radiance 0.5 maps to 0.8 of 255 = 204 DN, in a dim image and a bright one.
        let dim = expose(&[0.0f32, 0.25, 0.5], 3, 1, &s, 0.5, 0);
        assert_eq!(dim.dn, vec![0, 102, 204]);
        let bright = expose(&[0.25f32, 0.5, 0.55], 3, 1, &s, 0.5, 0);
        assert_eq!(bright.dn, vec![102, 204, 224]);
        assert_eq!(dim.electrons_per_radiance, bright.electrons_per_radiance);
        assert_eq!(dim.electrons_per_radiance, 0.8 * 20_000.0 / 0.5);
        // No light on a Sun-facing facet (a black surface): nothing is collected.
        let black = expose(&[0.0f32; 3], 3, 1, &s, 0.0, 0);
        assert!(black.blank && black.electrons_per_radiance == 0.0);
    }
}

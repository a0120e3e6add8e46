//! The sensor of a scene (`[sensor]`, docs/conventions.md §4): exposure, ADC, noise, blur and the
//! encoding of the sensor image.

use serde::{Deserialize, Serialize};

use crate::check::{Invalid, bad, finite, in_range, int_in, non_negative, positive};

/// Exposure control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Exposure {
    /// The brightest radiance pixel maps to `auto_level` of full scale.
    Auto,
    /// Electrons collected per unit radiance (W/(m²·sr)).
    ElectronsPerRadiance(f64),
    /// A fixed exposure set by the scene's light and reflectance, not by the image: the
    /// radiance of a flat facet facing the Sun, seen from the camera at the scene's phase
    /// angle, maps to `auto_level` of full scale (`exposure = "sun_facing"`). Every image of
    /// a study then has the same DN per unit radiance, as a camera with a fixed exposure time
    /// gives, whatever its brightest pixel.
    SunFacing,
}

/// The sensor's response: how the exposed signal, a fraction `s ∈ [0, 1]` of full well, becomes
/// the fraction `V` of full-scale DN it is quantised to (`DN = round(V · (2^bits − 1))`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Response {
    /// `V = s`: DN proportional to radiance (`"linear"`, the default).
    #[default]
    Linear,
    /// The sRGB transfer curve (IEC 61966-2-1), as an 8-bit PNG saved through a display
    /// transform such as Blender's "Standard" view: `V = 12.92 s` for `s ≤ 0.0031308`, else
    /// `1.055 s^(1/2.4) − 0.055` (`"srgb"`).
    Srgb,
    /// A power-law encoding `V = s^(1/g)` (`{ gamma = g }`; 2.2 is the usual display gamma).
    Gamma(f64),
}

impl Response {
    /// `V`, the encoded fraction of full scale, of the linear fraction `s` of full well
    /// (clipped to `[0, 1]` first).
    pub fn encode(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match *self {
            Response::Linear => s,
            Response::Srgb => {
                if s <= 0.003_130_8 {
                    12.92 * s
                } else {
                    1.055 * s.powf(1.0 / 2.4) - 0.055
                }
            }
            Response::Gamma(g) => s.powf(1.0 / g),
        }
    }

    /// The name the sidecar and the scene file use: `linear`, `srgb`, `gamma`.
    pub fn name(&self) -> &'static str {
        match self {
            Response::Linear => "linear",
            Response::Srgb => "srgb",
            Response::Gamma(_) => "gamma",
        }
    }
}

/// Optical blur applied to radiance before exposure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BlurSpec {
    /// Gaussian PSF of standard deviation `sigma_px`.
    Gaussian {
        /// Standard deviation in pixels.
        sigma_px: f64,
    },
    /// Uniform disc (defocus) of radius `radius_px`.
    Defocus {
        /// Radius in pixels.
        radius_px: f64,
    },
    /// Linear motion of `length_px` at `angle_deg` (from image +u toward image up).
    Motion {
        /// Smear length in pixels.
        length_px: f64,
        /// Direction of motion.
        angle_deg: f64,
    },
}

impl BlurSpec {
    /// Checks the kernel size; on failure returns the key as written in `[sensor.blur]` TOML
    /// (relative to `[sensor]`) and the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        match *self {
            BlurSpec::Gaussian { sigma_px } => {
                in_range("blur.gaussian_sigma_px", sigma_px, 1e-3, 100.0)
            }
            BlurSpec::Defocus { radius_px } => {
                in_range("blur.defocus_radius_px", radius_px, 1e-3, 100.0)
            }
            BlurSpec::Motion {
                length_px,
                angle_deg,
            } => {
                in_range("blur.motion_length_px", length_px, 1e-3, 200.0)?;
                finite("blur.motion_angle_deg", angle_deg)
            }
        }
    }
}

/// Sensor noise sources (electrons).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct NoiseSpec {
    /// Poisson shot noise on the signal.
    pub shot: bool,
    /// Gaussian read noise standard deviation.
    pub read_sigma_e: f64,
    /// Mean dark-current electrons per pixel per exposure (Poisson).
    pub dark_current_e: f64,
}

impl NoiseSpec {
    /// Checks both levels; on failure returns the key (relative to `[sensor]`) and the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        non_negative("noise.read_sigma_e", self.read_sigma_e)?;
        non_negative("noise.dark_current_e", self.dark_current_e)
    }
}

/// Encoded image format of the sensor image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ImageFormat {
    /// Lossless PNG, 8 or 16 bit.
    Png,
    /// JPEG (8-bit) at the given quality (1–100), as compressing cameras deliver.
    Jpeg {
        /// Quality 1–100.
        quality: u8,
    },
}

/// The sensor model (docs/conventions.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SensorSpec {
    /// ADC bits (1–16).
    pub bits: u32,
    /// Exposure.
    pub exposure: Exposure,
    /// Fraction of full scale the exposure's reference radiance reaches: the brightest pixel
    /// with auto exposure, a Sun-facing facet with `"sun_facing"`.
    pub auto_level: f64,
    /// Electrons at full scale; the gain is `full_well_e / (2^bits − 1)` e⁻/DN.
    pub full_well_e: f64,
    /// Noise sources.
    pub noise: NoiseSpec,
    /// Optical blur, if any.
    pub blur: Option<BlurSpec>,
    /// Sensor image encoding.
    pub format: ImageFormat,
    /// The response applied after exposure and noise, before quantisation.
    pub response: Response,
}

impl Default for SensorSpec {
    /// An ideal 8-bit PNG sensor: auto exposure to 0.9 of full scale, 20,000 e⁻ full well, no
    /// noise, no blur.
    fn default() -> Self {
        SensorSpec {
            bits: 8,
            exposure: Exposure::Auto,
            auto_level: 0.9,
            full_well_e: 20_000.0,
            noise: NoiseSpec::default(),
            blur: None,
            format: ImageFormat::Png,
            response: Response::Linear,
        }
    }
}

impl SensorSpec {
    /// Checks every value, noise, blur and format included; on failure returns the offending
    /// key (relative to `[sensor]`) and the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        int_in("bits", self.bits, 1, 16)?;
        if let Exposure::ElectronsPerRadiance(e) = self.exposure {
            positive("exposure", e)?;
        }
        in_range("auto_level", self.auto_level, 1e-6, 1.0)?;
        positive("full_well_e", self.full_well_e)?;
        self.noise.validate()?;
        if let Response::Gamma(g) = self.response {
            in_range("response.gamma", g, 0.1, 10.0)?;
        }
        if let Some(b) = &self.blur {
            b.validate()?;
        }
        if let ImageFormat::Jpeg { quality } = self.format {
            if self.bits != 8 {
                return bad("format", "JPEG output needs `bits = 8`");
            }
            int_in("jpeg_quality", quality as u32, 1, 100)?;
        }
        Ok(())
    }
}

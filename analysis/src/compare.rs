//! Image-versus-reference comparison: how closely a rendered radiance image matches a reference
//! rendering of the same scene (for the Mitsuba 3 validation of `validation/`).
//!
//! Both images are single-channel, row-major, `width × height` radiance images (docs/conventions.md §4).
//! Two thresholds, each relative to the reference's peak over the compared region and applied
//! alike to both images: a pixel is *lit* above `lit_threshold × peak` and inside the
//! *silhouette* above `silhouette_threshold × peak` (both 2 % by default). Below a few percent
//! of the peak a pixel's value is mostly the fraction of its area that is lit, a count of
//! samples: at 1024 samples per pixel one sample on a surface at the peak radiance is 0.1 % of
//! it, so a lower threshold measures sampling noise (relative errors near 100 %, silhouettes
//! that flicker by single samples) rather than the renderers. The metrics:
//!
//! - `flux_ratio = Σ test / Σ reference` over the region;
//! - `mean_rel_err`, `p99_rel_err`: mean and 99th percentile (nearest rank) of
//!   `|test − ref| / ref` over pixels lit in both;
//! - `rel_rmse = sqrt(mean((test − ref)²)) / mean(ref)`, both means over pixels lit in either;
//! - `cob_test`, `cob_ref`: centre of brightness `(Σ I·(i + 0.5), Σ I·(j + 0.5)) / Σ I` in the
//!   continuous image coordinates of docs/conventions.md §1, over the region, no threshold;
//!   `cob_diff_px` is the distance between them;
//! - `iou`: intersection over union of the two silhouettes.
//!
//! [`Tolerances::check`] holds the metrics against limits and says which ones are missed.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

use crate::error::{AnalysisError, Result};
use crate::image_io::{Image, centre_of_brightness};
use crate::stats::percentile;

/// Options of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// A pixel is lit (enters the relative errors) above `lit_threshold × max(reference)`.
    pub lit_threshold: f64,
    /// A pixel is inside the silhouette (enters the IoU) above
    /// `silhouette_threshold × max(reference)`.
    pub silhouette_threshold: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            lit_threshold: 0.02,
            silhouette_threshold: 0.02,
        }
    }
}

/// The metrics of one comparison (see the module documentation for definitions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Pixels in the compared region.
    pub region_pixels: usize,
    /// Absolute lit threshold used (radiance units).
    pub lit_threshold_abs: f64,
    /// Absolute silhouette threshold used (radiance units).
    pub silhouette_threshold_abs: f64,
    /// Σ test / Σ reference.
    pub flux_ratio: f64,
    /// Mean of |test − ref| / ref over pixels lit in both (0 when none are).
    pub mean_rel_err: f64,
    /// 99th percentile (nearest rank) of the same.
    pub p99_rel_err: f64,
    /// RMS difference over pixels lit in either, relative to the mean reference there.
    pub rel_rmse: f64,
    /// Test image's centre of brightness `[u, v]`; `None` for a blank test image.
    pub cob_test: Option<[f64; 2]>,
    /// Reference centre of brightness `[u, v]`.
    pub cob_ref: [f64; 2],
    /// Distance between the two centres of brightness in pixels; `None` when the test is blank.
    pub cob_diff_px: Option<f64>,
    /// Intersection over union of the two silhouettes.
    pub iou: f64,
    /// Pixels in the test image's silhouette.
    pub silhouette_test: usize,
    /// Pixels in the reference's silhouette.
    pub silhouette_ref: usize,
    /// Pixels in both silhouettes.
    pub silhouette_both: usize,
    /// Pixels lit in the test image.
    pub lit_test: usize,
    /// Pixels lit in the reference.
    pub lit_ref: usize,
    /// Pixels lit in both.
    pub lit_both: usize,
}

fn check_pixels(what: &str, v: &Image) -> Result<()> {
    if v.data.len() != v.width * v.height {
        return Err(AnalysisError::Invalid(format!(
            "{what}: {} pixels for a {}×{} image",
            v.data.len(),
            v.width,
            v.height
        )));
    }
    if let Some(k) = v.data.iter().position(|x| !x.is_finite() || *x < 0.0) {
        return Err(AnalysisError::Invalid(format!(
            "{what}: pixel (col {}, row {}) has invalid radiance {}",
            k % v.width,
            k / v.width,
            v.data[k]
        )));
    }
    Ok(())
}

fn blank_reference() -> AnalysisError {
    AnalysisError::Invalid("the reference image has no light in the compared region".into())
}

/// Centre of brightness `[u, v]` (pixel centres at `i + 0.5`) over pixels where `keep` holds
/// ([`centre_of_brightness`]).
fn cob(v: &Image, keep: &dyn Fn(usize) -> bool) -> Option<[f64; 2]> {
    let weights = v
        .data
        .iter()
        .enumerate()
        .map(|(k, &x)| if keep(k) { f64::from(x) } else { 0.0 });
    let c = centre_of_brightness(v.width, weights);
    (c.total > 0.0).then_some(c.centre)
}

/// Compare `test` against `reference`, over the pixels where `mask` is true (all if `None`).
///
/// Errors (`AnalysisError::Invalid`): sizes that differ, NaN, infinite or negative pixels, a
/// mask of the wrong length, a lit threshold outside (0, 1), or a reference with no light in
/// the region.
pub fn compare(
    test: &Image,
    reference: &Image,
    mask: Option<&[bool]>,
    opts: &Options,
) -> Result<Metrics> {
    check_pixels("the test image", test)?;
    check_pixels("the reference image", reference)?;
    if test.width != reference.width || test.height != reference.height {
        return Err(AnalysisError::Invalid(format!(
            "image sizes differ: the test image is {}×{}, the reference {}×{}",
            test.width, test.height, reference.width, reference.height
        )));
    }
    for (name, v) in [
        ("lit", opts.lit_threshold),
        ("silhouette", opts.silhouette_threshold),
    ] {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(AnalysisError::Invalid(format!(
                "{name} threshold must be in (0, 1), got {v}"
            )));
        }
    }
    let n = reference.data.len();
    if let Some(m) = mask
        && m.len() != n
    {
        return Err(AnalysisError::Invalid(format!(
            "the mask has {} pixels, the images {}",
            m.len(),
            n
        )));
    }
    let inside = |k: usize| mask.is_none_or(|m| m[k]);
    let peak = (0..n)
        .filter(|&k| inside(k))
        .map(|k| f64::from(reference.data[k]))
        .fold(0.0f64, f64::max);
    if peak <= 0.0 {
        return Err(blank_reference());
    }
    let t = opts.lit_threshold * peak;
    let ts = opts.silhouette_threshold * peak;
    let (mut sil_t, mut sil_r, mut sil_both) = (0usize, 0usize, 0usize);

    let (mut sum_t, mut sum_r) = (0.0f64, 0.0f64);
    let (mut lit_t, mut lit_r, mut lit_both, mut lit_either) = (0usize, 0usize, 0usize, 0usize);
    let (mut sq, mut sum_r_either) = (0.0f64, 0.0f64);
    let mut rel = Vec::new();
    let mut region = 0usize;
    for k in (0..n).filter(|&k| inside(k)) {
        region += 1;
        let (a, b) = (f64::from(test.data[k]), f64::from(reference.data[k]));
        sum_t += a;
        sum_r += b;
        let (sa, sb) = (a > ts, b > ts);
        sil_t += usize::from(sa);
        sil_r += usize::from(sb);
        sil_both += usize::from(sa && sb);
        let (la, lb) = (a > t, b > t);
        lit_t += usize::from(la);
        lit_r += usize::from(lb);
        if la && lb {
            lit_both += 1;
            rel.push((a - b).abs() / b);
        }
        if la || lb {
            lit_either += 1;
            sq += (a - b) * (a - b);
            sum_r_either += b;
        }
    }
    let mean_rel_err = if rel.is_empty() {
        0.0
    } else {
        rel.iter().sum::<f64>() / rel.len() as f64
    };
    let p99_rel_err = percentile(&mut rel, 99.0);
    let rel_rmse = if lit_either == 0 || sum_r_either <= 0.0 {
        f64::INFINITY
    } else {
        (sq / lit_either as f64).sqrt() / (sum_r_either / lit_either as f64)
    };
    let cob_ref = cob(reference, &inside).ok_or_else(blank_reference)?;
    let cob_test = cob(test, &inside);
    let cob_diff_px = cob_test.map(|c| (c[0] - cob_ref[0]).hypot(c[1] - cob_ref[1]));
    let union = sil_t + sil_r - sil_both;
    let iou = if union == 0 {
        0.0
    } else {
        sil_both as f64 / union as f64
    };
    Ok(Metrics {
        width: reference.width,
        height: reference.height,
        region_pixels: region,
        lit_threshold_abs: t,
        silhouette_threshold_abs: ts,
        flux_ratio: sum_t / sum_r,
        mean_rel_err,
        p99_rel_err,
        rel_rmse,
        cob_test,
        cob_ref,
        cob_diff_px,
        iou,
        silhouette_test: sil_t,
        silhouette_ref: sil_r,
        silhouette_both: sil_both,
        lit_test: lit_t,
        lit_ref: lit_r,
        lit_both,
    })
}

/// Limits on the metrics; an absent limit is not checked.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// Largest allowed `|flux_ratio − 1|`.
    pub flux: Option<f64>,
    /// Largest allowed mean relative error over pixels lit in both.
    pub mean_rel: Option<f64>,
    /// Largest allowed 99th-percentile relative error.
    pub p99_rel: Option<f64>,
    /// Largest allowed relative RMSE.
    pub rel_rmse: Option<f64>,
    /// Largest allowed centre-of-brightness difference in pixels.
    pub cob_px: Option<f64>,
    /// Smallest allowed silhouette IoU.
    pub iou: Option<f64>,
    /// Lit threshold relative to the reference peak (an option, not a limit).
    pub lit_threshold: Option<f64>,
    /// Silhouette threshold relative to the reference peak (an option, not a limit).
    pub silhouette_threshold: Option<f64>,
    /// Why these limits (free text, kept with the numbers).
    pub why: Option<String>,
}

/// One metric held against its limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Metric name (`flux`, `mean_rel`, `p99_rel`, `rel_rmse`, `cob_px`, `iou`).
    pub metric: String,
    /// The value checked (for `flux`: `|flux_ratio − 1|`); `None` when undefined.
    pub value: Option<f64>,
    /// The limit.
    pub limit: f64,
    /// `"<="` (at most) or `">="` (at least).
    pub op: String,
    /// Whether the limit is met.
    pub pass: bool,
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self
            .value
            .map_or_else(|| "undefined".to_string(), |v| format!("{v:.6}"));
        write!(
            f,
            "{:<9} {:>12} {} {:<10} {}",
            self.metric,
            v,
            self.op,
            self.limit,
            if self.pass { "ok" } else { "MISS" }
        )
    }
}

impl Tolerances {
    /// Check every limit that is set; undefined values (a blank test image) fail.
    pub fn check(&self, m: &Metrics) -> Vec<Check> {
        let mut out = Vec::new();
        let mut at_most = |name: &str, value: Option<f64>, limit: Option<f64>| {
            if let Some(limit) = limit {
                out.push(Check {
                    metric: name.to_string(),
                    value,
                    limit,
                    op: "<=".into(),
                    pass: value.is_some_and(|v| v <= limit),
                });
            }
        };
        at_most("flux", Some((m.flux_ratio - 1.0).abs()), self.flux);
        at_most("mean_rel", Some(m.mean_rel_err), self.mean_rel);
        at_most("p99_rel", Some(m.p99_rel_err), self.p99_rel);
        at_most("rel_rmse", Some(m.rel_rmse), self.rel_rmse);
        at_most("cob_px", m.cob_diff_px, self.cob_px);
        if let Some(limit) = self.iou {
            out.push(Check {
                metric: "iou".into(),
                value: Some(m.iou),
                limit,
                op: ">=".into(),
                pass: m.iou >= limit,
            });
        }
        out
    }

    /// Overlay: every limit set in `other` replaces this one's.
    pub fn overridden_by(&self, other: &Tolerances) -> Tolerances {
        Tolerances {
            flux: other.flux.or(self.flux),
            mean_rel: other.mean_rel.or(self.mean_rel),
            p99_rel: other.p99_rel.or(self.p99_rel),
            rel_rmse: other.rel_rmse.or(self.rel_rmse),
            cob_px: other.cob_px.or(self.cob_px),
            iou: other.iou.or(self.iou),
            lit_threshold: other.lit_threshold.or(self.lit_threshold),
            silhouette_threshold: other.silhouette_threshold.or(self.silhouette_threshold),
            why: other.why.clone().or_else(|| self.why.clone()),
        }
    }
}

/// A tolerances file: named kinds of scene, each with its limits.
///
/// ```toml
/// [kinds.direct]
/// flux = 0.005
/// mean_rel = 0.01
/// cob_px = 0.05
/// iou = 0.999
/// why = "..."
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TolerancesFile {
    /// Limits by kind name.
    pub kinds: BTreeMap<String, Tolerances>,
    /// Which kind each scene belongs to, by scene name (for the drivers; optional).
    #[serde(default)]
    pub scenes: BTreeMap<String, String>,
}

impl TolerancesFile {
    /// Parse the TOML text of a tolerances file, checking that limits are sane.
    pub fn parse(text: &str) -> Result<Self> {
        let f: TolerancesFile =
            toml::from_str(text).map_err(|e| AnalysisError::Invalid(e.to_string()))?;
        for (name, t) in &f.kinds {
            for (key, v) in [
                ("flux", t.flux),
                ("mean_rel", t.mean_rel),
                ("p99_rel", t.p99_rel),
                ("rel_rmse", t.rel_rmse),
                ("cob_px", t.cob_px),
                ("iou", t.iou),
                ("lit_threshold", t.lit_threshold),
                ("silhouette_threshold", t.silhouette_threshold),
            ] {
                if let Some(v) = v
                    && !(v.is_finite() && v >= 0.0)
                {
                    return Err(AnalysisError::Invalid(format!(
                        "kinds.{name}.{key} must be a non-negative number, got {v}"
                    )));
                }
            }
        }
        for (scene, kind) in &f.scenes {
            if !f.kinds.contains_key(kind) {
                return Err(AnalysisError::Invalid(format!(
                    "scenes.{scene} names kind {kind:?}, which is not defined"
                )));
            }
        }
        Ok(f)
    }

    /// The limits of one kind.
    pub fn kind(&self, name: &str) -> Result<&Tolerances> {
        self.kinds.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.kinds.keys().map(String::as_str).collect();
            AnalysisError::Invalid(format!(
                "no kind {name:?} in the tolerances (known: {})",
                known.join(", ")
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of radiance `level` with radius `r` centred at `(cu, cv)`, box-filtered by
    /// `ss × ss` supersampling.
    fn disc(w: usize, h: usize, cu: f64, cv: f64, r: f64, level: f32) -> Vec<f32> {
        let ss = 8;
        let mut out = vec![0.0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let mut hits = 0;
                for a in 0..ss {
                    for b in 0..ss {
                        let u = i as f64 + (a as f64 + 0.5) / ss as f64;
                        let v = j as f64 + (b as f64 + 0.5) / ss as f64;
                        if (u - cu).hypot(v - cv) < r {
                            hits += 1;
                        }
                    }
                }
                out[j * w + i] = level * hits as f32 / (ss * ss) as f32;
            }
        }
        out
    }

    fn img(w: usize, h: usize, data: &[f32]) -> Image {
        Image::new(w, h, data.to_vec()).unwrap()
    }

    fn run(a: &[f32], b: &[f32], w: usize, h: usize) -> Metrics {
        compare(&img(w, h, a), &img(w, h, b), None, &Options::default()).unwrap()
    }

    #[test]
    fn identical_images_agree_exactly() {
        let img = disc(64, 48, 30.3, 20.7, 12.0, 0.7);
        let m = run(&img, &img, 64, 48);
        assert_eq!(m.flux_ratio, 1.0);
        assert_eq!(m.mean_rel_err, 0.0);
        assert_eq!(m.p99_rel_err, 0.0);
        assert_eq!(m.rel_rmse, 0.0);
        assert_eq!(m.cob_diff_px, Some(0.0));
        assert_eq!(m.iou, 1.0);
        // The CoB of a symmetric disc is its centre (to the supersampling accuracy).
        assert!((m.cob_ref[0] - 30.3).abs() < 0.01 && (m.cob_ref[1] - 20.7).abs() < 0.01);
    }

    #[test]
    fn scaled_image_gives_its_scale() {
        let b = disc(64, 64, 32.0, 32.0, 15.0, 0.5);
        let a: Vec<f32> = b.iter().map(|x| x * 1.02).collect();
        let m = run(&a, &b, 64, 64);
        assert!((m.flux_ratio - 1.02).abs() < 1e-6, "{}", m.flux_ratio);
        assert!((m.mean_rel_err - 0.02).abs() < 1e-6);
        assert!((m.p99_rel_err - 0.02).abs() < 1e-6);
        assert!(m.cob_diff_px.unwrap() < 1e-9);
        let tol = Tolerances {
            flux: Some(0.005),
            mean_rel: Some(0.01),
            ..Default::default()
        };
        let checks = tol.check(&m);
        assert_eq!(checks.len(), 2);
        assert!(checks.iter().all(|c| !c.pass), "{checks:?}");
        let m2 = run(&b, &b, 64, 64);
        assert!(tol.check(&m2).iter().all(|c| c.pass));
    }

    #[test]
    fn shifted_disc_moves_the_centre_of_brightness() {
        let b = disc(80, 80, 40.0, 40.0, 10.0, 1.0);
        let a = disc(80, 80, 40.3, 39.6, 10.0, 1.0);
        let m = run(&a, &b, 80, 80);
        let d = m.cob_diff_px.unwrap();
        assert!((d - 0.5).abs() < 0.01, "CoB shift {d}");
        let c = m.cob_test.unwrap();
        assert!((c[0] - m.cob_ref[0] - 0.3).abs() < 0.01);
        assert!((c[1] - m.cob_ref[1] + 0.4).abs() < 0.01);
    }

    #[test]
    fn iou_of_known_masks() {
        // Reference lit on columns 0..6 of a 10×1 strip, test on columns 3..9: 3 common of 9.
        let mut a = vec![0.0f32; 10];
        let mut b = vec![0.0f32; 10];
        b[..6].fill(1.0);
        a[3..9].fill(1.0);
        let m = run(&a, &b, 10, 1);
        assert_eq!((m.lit_test, m.lit_ref, m.lit_both), (6, 6, 3));
        assert_eq!(
            (m.silhouette_test, m.silhouette_ref, m.silhouette_both),
            (6, 6, 3)
        );
        assert!((m.iou - 3.0 / 9.0).abs() < 1e-12);
        assert_eq!(m.mean_rel_err, 0.0);
        // Pixels lit in either: 9; squared differences: 6 of 1.0; mean reference 6/9.
        assert!((m.rel_rmse - (6.0f64 / 9.0).sqrt() / (6.0 / 9.0)).abs() < 1e-12);
    }

    #[test]
    fn thresholds_select_lit_pixels_and_silhouettes() {
        // Peak 1.0; a pixel at 0.005 is in the silhouette (> 0.001) but not lit (< 0.01).
        let b = vec![1.0f32, 0.005, 0.0, 0.0];
        let a = vec![1.0f32, 0.0, 0.005, 0.0];
        let opts = Options {
            lit_threshold: 0.01,
            silhouette_threshold: 0.001,
        };
        let m = compare(&img(4, 1, &a), &img(4, 1, &b), None, &opts).unwrap();
        assert_eq!((m.lit_test, m.lit_ref, m.lit_both), (1, 1, 1));
        assert_eq!(m.mean_rel_err, 0.0);
        assert_eq!(
            (m.silhouette_test, m.silhouette_ref, m.silhouette_both),
            (2, 2, 1)
        );
        assert!((m.iou - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn mask_restricts_the_region() {
        let mut b = vec![1.0f32; 4];
        let a = vec![1.0f32, 1.0, 2.0, 2.0];
        b[3] = 1.0;
        let mask = [true, true, false, false];
        let m = compare(
            &img(2, 2, &a),
            &img(2, 2, &b),
            Some(&mask),
            &Options::default(),
        )
        .unwrap();
        assert_eq!(m.region_pixels, 2);
        assert_eq!(m.flux_ratio, 1.0);
        assert_eq!(m.cob_ref, [1.0, 0.5]);
    }

    #[test]
    fn percentile_is_nearest_rank() {
        let mut xs: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(percentile(&mut xs, 99.0), 198.0);
        let mut one = vec![3.0];
        assert_eq!(percentile(&mut one, 99.0), 3.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let opts = Options::default();
        let zeros = img(2, 2, &[0.0; 4]);
        let wide = img(3, 2, &[1.0; 6]);
        let err = |r: Result<Metrics>| r.unwrap_err().to_string();
        assert!(err(compare(&zeros, &wide, None, &opts)).contains("sizes differ"));
        assert!(err(compare(&zeros, &zeros, None, &opts)).contains("no light"));
        let nan = img(2, 2, &[1.0, f32::NAN, 1.0, 1.0]);
        let ones = img(2, 2, &[1.0; 4]);
        assert!(err(compare(&nan, &ones, None, &opts)).contains("col 1, row 0"));
        assert!(err(compare(&ones, &ones, Some(&[true; 3]), &opts)).contains("mask"));
        let bad = Options {
            lit_threshold: 1.5,
            ..Options::default()
        };
        assert!(err(compare(&ones, &ones, None, &bad)).contains("threshold"));
        let broken = Image {
            width: 3,
            height: 3,
            data: vec![1.0; 4],
        };
        assert!(err(compare(&broken, &ones, None, &opts)).contains("pixels"));
    }

    #[test]
    fn blank_test_image_fails_every_check() {
        let b = disc(32, 32, 16.0, 16.0, 8.0, 1.0);
        let a = vec![0.0f32; 32 * 32];
        let m = run(&a, &b, 32, 32);
        assert_eq!(m.flux_ratio, 0.0);
        assert_eq!(m.cob_diff_px, None);
        assert_eq!(m.iou, 0.0);
        let tol = Tolerances {
            flux: Some(0.005),
            cob_px: Some(0.05),
            iou: Some(0.999),
            ..Default::default()
        };
        assert!(tol.check(&m).iter().all(|c| !c.pass));
    }

    #[test]
    fn tolerances_file_parses_and_rejects_nonsense() {
        let f = TolerancesFile::parse(
            "[kinds.direct]\nflux = 0.005\niou = 0.999\nwhy = \"x\"\n[scenes]\ns1 = \"direct\"\n",
        )
        .unwrap();
        assert_eq!(f.kind("direct").unwrap().flux, Some(0.005));
        assert!(f.kind("other").is_err());
        assert!(TolerancesFile::parse("[kinds.direct]\nflx = 0.1\n").is_err());
        assert!(TolerancesFile::parse("[kinds.direct]\nflux = -1.0\n").is_err());
        assert!(TolerancesFile::parse("[kinds.a]\n[scenes]\ns = \"b\"\n").is_err());
        let base = f.kind("direct").unwrap();
        let over = base.overridden_by(&Tolerances {
            flux: Some(0.1),
            ..Default::default()
        });
        assert_eq!((over.flux, over.iou), (Some(0.1), Some(0.999)));
    }
}

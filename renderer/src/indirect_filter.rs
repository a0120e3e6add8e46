//! The filtered interreflection estimate (`render.indirect_filter_px`): each pixel's
//! interreflection is averaged over the pixels around it that see the same surface.
//!
//! Interreflection on a small body is smooth on the surface (it gathers light from the whole
//! crater wall or neck it faces) and small beside the direct sunlight, yet its Monte Carlo
//! noise, spiky where a rare bounce ray finds a lit wall, is what sets the samples an image
//! needs: the intensity-weighted centroid squares every pixel, so per-pixel variance becomes a
//! shift toward the noisy regions. Averaging it over a `(2R + 1)²` window divides its variance
//! by up to `(2R + 1)²` at the cost of a bias of the size of the field's curvature over `R`
//! pixels. The direct sunlight, whose edges (limbs, shadows, facets) carry the geometry, is not
//! filtered.
//!
//! Pixel `p` takes the mean of the interreflection estimates `I_q` of the pixels `q` of its
//! window whose pixel-centre rays hit the body on the same surface as its own:
//!
//! ```text
//! n_p · n_q ≥ COS_MAX_NORMAL_ANGLE,   |(x_q − x_p) · n_p| ≤ f_p · (1 + d_pq),
//! Î_p = (1/|Q_p|) Σ_{q ∈ Q_p} I_q,
//! ```
//!
//! where `x` and `n` are the centre ray's hit point and geometric normal, `f_p` the pixel's
//! footprint at `x_p` (its distance over the focal length in pixels) and `d_pq` the
//! Chebyshev distance between the pixels. The plane test keeps a window from reaching across a
//! depth step (a limb in front of the far side, the rim of a crater); the normal test across a
//! crease. A pixel whose centre ray misses the body keeps its own estimate. Being a biased
//! estimator (consistent as `R → 0`), it is a named option, off by default.
//!
//! What it buys is per-pixel noise, and with it the intensity-weighted centroid's shift and the
//! spikes an 8-bit image would clip; not the centre of brightness's noise: an average over
//! neighbours moves a path's light about its pixel but leaves the image's first moment nearly
//! where it was, so the CoB's error stays that of the unfiltered estimate (the sampling report
//! keeps the unfiltered variances for that reason).

use glam::Vec3A;
use rayon::prelude::*;

/// The largest angle between two pixels' surface normals that still counts as the same
/// surface: 45°.
pub const COS_MAX_NORMAL_ANGLE: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// Where a pixel's centre ray meets the body: the guide of the filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The hit point.
    pub position: Vec3A,
    /// The geometric normal there.
    pub normal: Vec3A,
    /// The pixel's footprint at the hit point (distance / focal length in pixels).
    pub footprint: f32,
}

/// Filters a `width`-wide image's interreflection estimates `mean` with the guide `surface`
/// (per pixel, the centre ray's hit, if any) over windows of radius `radius` pixels.
pub fn filter(
    mean: &[f64],
    surface: &[Option<SurfacePoint>],
    width: usize,
    radius: usize,
) -> Vec<f64> {
    let n = mean.len();
    assert!(
        surface.len() == n && width > 0 && n.is_multiple_of(width),
        "one estimate and guide per pixel of whole rows"
    );
    let height = n / width;
    let mut out = vec![0.0; n];
    out.par_chunks_mut(width)
        .enumerate()
        .for_each(|(row, row_out)| {
            for (col, out) in row_out.iter_mut().enumerate() {
                let k = row * width + col;
                let Some(p) = surface[k] else {
                    *out = mean[k];
                    continue;
                };
                let (mut sum, mut count) = (0.0, 0u32);
                for r in row.saturating_sub(radius)..=(row + radius).min(height - 1) {
                    for c in col.saturating_sub(radius)..=(col + radius).min(width - 1) {
                        let j = r * width + c;
                        let Some(q) = surface[j] else { continue };
                        let steps = r.abs_diff(row).max(c.abs_diff(col)) as f32;
                        if same_surface(&p, &q, steps) {
                            sum += mean[j];
                            count += 1;
                        }
                    }
                }
                // The pixel itself always passes, so `count ≥ 1`.
                *out = sum / count as f64;
            }
        });
    out
}

/// Whether `q`, `steps` pixels from `p`, sees the same surface as `p` (module docs).
#[inline]
fn same_surface(p: &SurfacePoint, q: &SurfacePoint, steps: f32) -> bool {
    p.normal.dot(q.normal) >= COS_MAX_NORMAL_ANGLE
        && (q.position - p.position).dot(p.normal).abs() <= p.footprint * (1.0 + steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(width: usize, height: usize) -> Vec<Option<SurfacePoint>> {
        (0..width * height)
            .map(|k| {
                Some(SurfacePoint {
                    position: Vec3A::new((k % width) as f32, (k / width) as f32, 0.0),
                    normal: Vec3A::Z,
                    footprint: 1.0,
                })
            })
            .collect()
    }

    #[test]
    fn a_flat_surface_is_box_filtered() {
        let (w, h) = (9, 7);
        let mean: Vec<f64> = (0..w * h).map(|k| (k % 5) as f64).collect();
        let m = filter(&mean, &flat(w, h), w, 1);
        // An interior pixel: the mean of its 3×3 window.
        let k = 3 * w + 4;
        let window: f64 = [-1i64, 0, 1]
            .iter()
            .flat_map(|dr| [-1i64, 0, 1].map(move |dc| (dr, dc)))
            .map(|(dr, dc)| mean[(k as i64 + dr * w as i64 + dc) as usize])
            .sum();
        assert!((m[k] - window / 9.0).abs() < 1e-12);
        // A corner pixel: its 2×2 window.
        let corner = (mean[0] + mean[1] + mean[w] + mean[w + 1]) / 4.0;
        assert!((m[0] - corner).abs() < 1e-12);
        // Filtering a constant field leaves it unchanged.
        let c = filter(&vec![2.5; w * h], &flat(w, h), w, 3);
        assert!(c.iter().all(|&x| (x - 2.5).abs() < 1e-12));
    }

    #[test]
    fn the_window_stops_at_depth_steps_creases_and_the_sky() {
        let (w, h) = (8, 1);
        let mut surface = flat(w, h);
        // Pixels 5.. lie 10 footprints behind: another surface (a limb in front of the far side).
        for p in surface.iter_mut().skip(5).flatten() {
            p.position.z = -10.0;
        }
        // Pixel 2 is a crease: its normal is 60° away.
        surface[2].as_mut().unwrap().normal = Vec3A::new(0.866, 0.0, 0.5);
        // Pixel 7 sees the sky.
        surface[7] = None;
        let mean = vec![1.0, 1.0, 100.0, 1.0, 3.0, 50.0, 70.0, 9.0];
        let m = filter(&mean, &surface, w, 2);
        // Pixel 3: its window 1..=5 keeps 1, 3, 4 (not the crease 2 nor the far side 5).
        assert!((m[3] - 5.0 / 3.0).abs() < 1e-12, "{}", m[3]);
        // Pixel 6 on the far side: 5 and 6 (7 is sky).
        assert!((m[6] - 60.0).abs() < 1e-12);
        // The sky pixel keeps its own estimate.
        assert_eq!(m[7], 9.0);
    }
}

//! The order statistics the comparisons and the study's tables use, in one place: the
//! nearest-rank percentile (image comparisons), the median (error cubes) and the linearly
//! interpolated quantile (sweep summaries). Each keeps its own definition: the tables and
//! reports written with them must not change.

/// Nearest-rank percentile `p` (0–100) of `xs` (sorted in place); 0 for an empty slice.
pub fn percentile(xs: &mut [f64], p: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * xs.len() as f64).ceil() as usize;
    xs[rank.clamp(1, xs.len()) - 1]
}

/// The median of `values` (sorted in place); `None` when empty.
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

/// The `q` quantile (linear between order statistics) of ascending `sorted`.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let x = q * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    let hi = sorted[(i + 1).min(sorted.len() - 1)];
    Some(if f == 0.0 {
        sorted[i]
    } else {
        sorted[i] + f * (hi - sorted[i])
    })
}

//! 2-D FFTs built from rustfft's 1-D transforms (rows, transpose, rows), with plans cached for
//! the whole process.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// A planned 2-D transform of an `height × width` grid.
///
/// [`Fft2::forward`] leaves the spectrum *transposed* (`width × height`, row-major), which is
/// what [`Fft2::inverse`] takes back: spectra are only multiplied together, so the layout never
/// needs undoing.
pub struct Fft2 {
    pub height: usize,
    pub width: usize,
    row_fwd: Arc<dyn Fft<f64>>,
    col_fwd: Arc<dyn Fft<f64>>,
    row_inv: Arc<dyn Fft<f64>>,
    col_inv: Arc<dyn Fft<f64>>,
}

/// Rows handed to one rayon task: enough work to amortise the task.
const ROWS_PER_TASK: usize = 16;

impl Fft2 {
    fn new(planner: &mut FftPlanner<f64>, height: usize, width: usize) -> Self {
        Self {
            height,
            width,
            row_fwd: planner.plan_fft_forward(width),
            col_fwd: planner.plan_fft_forward(height),
            row_inv: planner.plan_fft_inverse(width),
            col_inv: planner.plan_fft_inverse(height),
        }
    }

    /// In-place forward transform of `data` (`height × width`, row-major); the result is the
    /// transposed spectrum. `scratch` must have the same length.
    pub fn forward(&self, data: &mut [Complex64], scratch: &mut [Complex64]) {
        rows(&*self.row_fwd, data, self.width);
        transpose(data, scratch, self.height, self.width);
        rows(&*self.col_fwd, scratch, self.height);
        data.copy_from_slice(scratch);
    }

    /// In-place inverse of [`Fft2::forward`], unnormalised (multiply by `1 / (height·width)`).
    pub fn inverse(&self, data: &mut [Complex64], scratch: &mut [Complex64]) {
        rows(&*self.col_inv, data, self.height);
        transpose(data, scratch, self.width, self.height);
        rows(&*self.row_inv, scratch, self.width);
        data.copy_from_slice(scratch);
    }
}

fn rows(fft: &dyn Fft<f64>, data: &mut [Complex64], len: usize) {
    data.par_chunks_mut(len * ROWS_PER_TASK)
        .for_each(|chunk| fft.process(chunk));
}

/// `dst` (cols × rows) = transpose of `src` (rows × cols), in cache-friendly blocks.
fn transpose(src: &[Complex64], dst: &mut [Complex64], rows: usize, cols: usize) {
    const B: usize = 32;
    for r0 in (0..rows).step_by(B) {
        for c0 in (0..cols).step_by(B) {
            for r in r0..(r0 + B).min(rows) {
                for c in c0..(c0 + B).min(cols) {
                    dst[c * rows + r] = src[r * cols + c];
                }
            }
        }
    }
}

/// The process-wide plan for a `height × width` transform.
pub fn plan(height: usize, width: usize) -> Arc<Fft2> {
    type Plans = (FftPlanner<f64>, HashMap<(usize, usize), Arc<Fft2>>);
    static CACHE: OnceLock<Mutex<Plans>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new((FftPlanner::new(), HashMap::new())));
    let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
    let (planner, plans) = &mut *guard;
    plans
        .entry((height, width))
        .or_insert_with(|| Arc::new(Fft2::new(planner, height, width)))
        .clone()
}

/// The smallest length `≥ n` whose prime factors are 2, 3 and 5 (fast for rustfft).
pub fn fast_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut k = m;
        for p in [2, 3, 5] {
            while k.is_multiple_of(p) {
                k /= p;
            }
        }
        if k == 1 {
            return m;
        }
        m += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_dc() {
        let (h, w) = (6, 10);
        let plan = plan(h, w);
        let orig: Vec<Complex64> = (0..h * w)
            .map(|k| Complex64::new((k as f64).sin(), 0.0))
            .collect();
        let mut data = orig.clone();
        let mut scratch = vec![Complex64::default(); h * w];
        plan.forward(&mut data, &mut scratch);
        let sum: f64 = orig.iter().map(|c| c.re).sum();
        assert!((data[0].re - sum).abs() < 1e-9);
        plan.inverse(&mut data, &mut scratch);
        for (a, b) in data.iter().zip(&orig) {
            assert!((a.re / (h * w) as f64 - b.re).abs() < 1e-12);
        }
    }

    #[test]
    fn fast_lengths() {
        assert_eq!(fast_len(7), 8);
        assert_eq!(fast_len(31), 32);
        assert_eq!(fast_len(61), 64);
        assert_eq!(fast_len(97), 100);
    }
}

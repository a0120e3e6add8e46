//! Whether the methods' hottest loops (CLS's template render and direct scores) run compiled
//! for AVX2.
//!
//! Those loops keep their sums in four `f64` accumulators and never fuse a multiply with an
//! add, so the AVX2 build (four lanes) does the baseline build's operations in the same order
//! and gives the same bits in about half the instructions. They use it when the CPU has AVX2
//! and [`set_avx2_allowed`] has not turned it off: off, a benchmark measures the gain in one
//! process and a test checks that the estimates do not change.

use std::sync::atomic::{AtomicBool, Ordering};

static AVX2_ALLOWED: AtomicBool = AtomicBool::new(true);

/// Allows (the default) or forbids the AVX2 kernels; returns the previous setting.
pub fn set_avx2_allowed(allowed: bool) -> bool {
    AVX2_ALLOWED.swap(allowed, Ordering::Relaxed)
}

/// Whether the AVX2 kernels run: the CPU has AVX2 and they are allowed.
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        AVX2_ALLOWED.load(Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Lighting;
    use crate::methods::{Context, Options, by_name};
    use crate::synthetic::{asteroid_lobes, quantise, render_lobes};

    /// The paper study's six methods give the same estimates, bit for bit, with the AVX2
    /// kernels and without them (grey and binary CLS, in orthographic and perspective).
    #[test]
    fn estimates_do_not_depend_on_the_kernels() {
        let lighting = Lighting::new(40.0, 30.0);
        let img = render_lobes(256, 256, &asteroid_lobes(121.3, 130.6, 45.0), &lighting, 2);
        let img = quantise(&img, 230.0);
        for f_px in [None, Some(1500.0)] {
            let ctx = Context {
                lighting: Some(lighting),
                f_px,
                ..Context::default()
            };
            let run = |allowed: bool| {
                let before = set_avx2_allowed(allowed);
                let out: Vec<_> = ["cob", "iwc", "cls-bin", "ef", "cls", "ef-trim"]
                    .iter()
                    .map(|n| {
                        let m = by_name(n, &Options::default()).unwrap();
                        m.estimate(&img, &ctx)
                            .map(|e| [e.u, e.v, e.radius_px.unwrap_or(-1.0)].map(f64::to_bits))
                    })
                    .collect();
                set_avx2_allowed(before);
                out
            };
            let with = run(true);
            // CLS (grey and binary), which the kernels serve, gives an answer here.
            assert!(with[2].is_ok() && with[4].is_ok(), "{with:?}");
            assert_eq!(with, run(false), "f_px {f_px:?}");
        }
    }
}

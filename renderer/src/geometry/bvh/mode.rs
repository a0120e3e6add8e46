//! Which traversal and which SIMD lanes the mesh queries use: the process's [`TraceMode`]
//! (single rays through the binary tree, or packets and the wide tree with a [`SimdLevel`]),
//! chosen once from `SHAPECUBE_SIMD` or set by [`set_trace_mode`].

use std::sync::atomic::{AtomicU8, Ordering};

/// Which SIMD instructions the packet kernels use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdLevel {
    /// Portable scalar code over arrays (every target; the reference for the others).
    Portable,
    /// Two 4-lane SSE4.1 registers per value.
    Sse41,
    /// One 8-lane AVX register per value, compiled for AVX2 CPUs (no FMA: the arithmetic
    /// must stay that of the single-ray path).
    Avx2,
}

impl SimdLevel {
    /// All levels, from the most portable.
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Portable, SimdLevel::Sse41, SimdLevel::Avx2];

    /// Whether this CPU can run the level.
    pub fn is_supported(self) -> bool {
        match self {
            SimdLevel::Portable => true,
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdLevel::Sse41 => std::arch::is_x86_feature_detected!("sse4.1"),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdLevel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
            _ => false,
        }
    }

    /// The levels this CPU supports.
    pub fn supported() -> Vec<SimdLevel> {
        Self::ALL.into_iter().filter(|l| l.is_supported()).collect()
    }

    /// The widest level this CPU supports.
    pub fn best() -> SimdLevel {
        Self::ALL
            .into_iter()
            .rev()
            .find(|l| l.is_supported())
            .unwrap_or(SimdLevel::Portable)
    }

    /// This level if supported, else the widest supported one below it.
    pub fn usable(self) -> SimdLevel {
        Self::ALL
            .into_iter()
            .rev()
            .filter(|l| *l as u8 <= self as u8)
            .find(|l| l.is_supported())
            .unwrap_or(SimdLevel::Portable)
    }

    /// The level packet queries use by default: that of [`trace_mode`], or [`SimdLevel::best`]
    /// when it traces single rays.
    pub fn selected() -> SimdLevel {
        match trace_mode() {
            TraceMode::Packets(level) => level,
            TraceMode::SingleRay => SimdLevel::best(),
        }
    }

    /// A short name (`scalar`, `sse4.1`, `avx2`), as [`TraceMode::parse`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Portable => "scalar",
            SimdLevel::Sse41 => "sse4.1",
            SimdLevel::Avx2 => "avx2",
        }
    }
}

/// How rays are traced through meshes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceMode {
    /// One ray at a time through the binary tree: the reference the other modes are tested
    /// and measured against.
    SingleRay,
    /// Camera rays and their Sun shadow rays in packets of [`LANES`](super::lanes::LANES) through the binary tree,
    /// every other ray one at a time through the wide tree, with the given
    /// kernels.
    Packets(SimdLevel),
}

/// The environment variable that selects the [`TraceMode`].
pub const SIMD_ENV: &str = "SHAPECUBE_SIMD";

impl TraceMode {
    /// Reads a mode: `auto` (or empty: the best kernels this CPU runs), `avx2`, `sse4.1`,
    /// `scalar` (portable kernels), or `single` (no packets, no wide tree). A level the CPU lacks is
    /// replaced by the best one below it.
    pub fn parse(s: &str) -> Result<TraceMode, String> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "" | "auto" => TraceMode::Packets(SimdLevel::best()),
            "avx" | "avx2" => TraceMode::Packets(SimdLevel::Avx2.usable()),
            "sse4.1" | "sse41" | "sse" => TraceMode::Packets(SimdLevel::Sse41.usable()),
            "scalar" | "portable" => TraceMode::Packets(SimdLevel::Portable),
            "single" | "off" => TraceMode::SingleRay,
            other => {
                return Err(format!(
                    "{SIMD_ENV}={other:?} is not one of auto, avx2, sse4.1, scalar, single"
                ));
            }
        })
    }

    /// The mode `SHAPECUBE_SIMD` asks for (a warning on stderr and `auto` when it is not
    /// understood).
    pub fn from_env() -> TraceMode {
        let value = std::env::var(SIMD_ENV).unwrap_or_default();
        TraceMode::parse(&value).unwrap_or_else(|e| {
            eprintln!("warning: {e}; using auto");
            TraceMode::Packets(SimdLevel::best())
        })
    }

    fn code(self) -> u8 {
        match self {
            TraceMode::SingleRay => 1,
            TraceMode::Packets(l) => 2 + l as u8,
        }
    }

    fn from_code(c: u8) -> TraceMode {
        match c {
            1 => TraceMode::SingleRay,
            2 => TraceMode::Packets(SimdLevel::Portable),
            3 => TraceMode::Packets(SimdLevel::Sse41),
            _ => TraceMode::Packets(SimdLevel::Avx2),
        }
    }
}

static MODE: AtomicU8 = AtomicU8::new(0);

/// The process's trace mode: set by [`set_trace_mode`], else read once from `SHAPECUBE_SIMD`.
pub fn trace_mode() -> TraceMode {
    match MODE.load(Ordering::Relaxed) {
        0 => {
            let mode = TraceMode::from_env();
            // Another thread may have raced us with a `set_trace_mode`; keep theirs.
            let _ = MODE.compare_exchange(0, mode.code(), Ordering::Relaxed, Ordering::Relaxed);
            TraceMode::from_code(MODE.load(Ordering::Relaxed))
        }
        c => TraceMode::from_code(c),
    }
}

/// Sets the process's trace mode (for benchmarks and A/B runs; the images are the same in
/// every mode). An unsupported level is replaced by the best one below it.
pub fn set_trace_mode(mode: TraceMode) {
    let mode = match mode {
        TraceMode::Packets(l) => TraceMode::Packets(l.usable()),
        m => m,
    };
    MODE.store(mode.code(), Ordering::Relaxed);
}

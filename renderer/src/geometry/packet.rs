//! Packets of [`LANES`] rays traced together through a mesh BVH (obvhs' BVH2 node array).
//!
//! Camera rays of a pixel or a tile row, and shadow rays toward a delta (or small-disc) Sun,
//! are nearly parallel and start close together: they visit nearly the same nodes. A packet
//! keeps its rays in SoA form (`x[8]`, `y[8]`, …) and walks the tree once for all of them:
//!
//! - at each inner node both children's boxes are slab-tested for all lanes at once
//!   (`t = (b − o) · d⁻¹` per axis, entry `max(min(t₁, t₂))`, exit `min(max(t₁, t₂))`), and a
//!   child is entered with the mask of lanes that pass, `exit ≥ entry`, `exit ≥ 0` and
//!   `entry ≤ t_max · CULL_MARGIN` (each lane with its own current `t_max`);
//! - the child most lanes reach first is visited first; the other is pushed with its mask;
//! - in a leaf every triangle is tested (Möller–Trumbore) for all lanes of the leaf's mask at
//!   once; a lane's best hit is replaced by a nearer one, or an equally near one in a lower
//!   leaf slot;
//! - occlusion queries retire lanes as they find a blocker and stop when none is left.
//!
//! Each lane evaluates exactly the expressions of the single-ray path in
//! [`super::bvh`] (the same operations in the same order, no fused multiply–add on either),
//! and both paths apply the same culling and tie rules, under which the closest hit is the
//! least `(t, slot)` whatever the visiting order: a packet answers, bit for bit, what its lanes
//! would answer one by one.
//!
//! The SIMD width is chosen at run time: AVX2 (one 8-lane register), SSE4.1 (two 4-lane
//! registers) or portable scalar code, the best the CPU has unless the environment variable
//! `SHAPECUBE_SIMD` says otherwise (read once; see [`TraceMode::parse`]), or
//! [`set_trace_mode`] is called. Non-x86 targets use the portable code.

use std::sync::atomic::{AtomicU8, Ordering};

use glam::Vec3A;
use obvhs::bvh2::node::Bvh2Node;

use super::bvh::{CULL_MARGIN, NO_SLOT, PreparedTriangle, Stack};

/// Rays per packet.
pub const LANES: usize = 8;

/// A packet of up to [`LANES`] rays in SoA form; lanes not set are inactive.
#[derive(Clone, Copy, Debug)]
pub struct RayPacket {
    origin: [[f32; LANES]; 3],
    dir: [[f32; LANES]; 3],
    tmin: [f32; LANES],
    tmax: [f32; LANES],
    active: u32,
}

impl Default for RayPacket {
    fn default() -> Self {
        RayPacket {
            origin: [[0.0; LANES]; 3],
            // Inactive lanes get a harmless direction (finite inverse) and an empty interval.
            dir: [[0.0; LANES], [0.0; LANES], [1.0; LANES]],
            tmin: [0.0; LANES],
            tmax: [0.0; LANES],
            active: 0,
        }
    }
}

impl RayPacket {
    /// A packet with every lane inactive.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets lane `lane` to the ray `origin + t·dir`, `tmin < t < tmax`, and activates it.
    #[inline]
    pub fn set(&mut self, lane: usize, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) {
        for k in 0..3 {
            self.origin[k][lane] = origin[k];
            self.dir[k][lane] = dir[k];
        }
        self.tmin[lane] = tmin;
        self.tmax[lane] = tmax;
        self.active |= 1 << lane;
    }

    /// Bit `l` set when lane `l` holds a ray.
    pub fn active(&self) -> u32 {
        self.active
    }

    /// Lane `lane`'s ray: origin, direction, `tmin`, `tmax` (meaningless when inactive).
    pub fn ray(&self, lane: usize) -> (Vec3A, Vec3A, f32, f32) {
        (
            Vec3A::new(
                self.origin[0][lane],
                self.origin[1][lane],
                self.origin[2][lane],
            ),
            Vec3A::new(self.dir[0][lane], self.dir[1][lane], self.dir[2][lane]),
            self.tmin[lane],
            self.tmax[lane],
        )
    }
}

/// Per-lane closest hits in leaf-slot terms (`slot` is [`NO_SLOT`] for no hit).
pub(crate) struct PacketHits {
    pub(crate) t: [f32; LANES],
    pub(crate) b1: [f32; LANES],
    pub(crate) b2: [f32; LANES],
    pub(crate) slot: [u32; LANES],
}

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
    /// Camera rays and their Sun shadow rays in packets of [`LANES`] through the binary tree,
    /// every other ray one at a time through the wide tree ([`super::wide`]), with the given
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

/// Closest hits of a packet's active lanes.
pub(crate) fn closest(
    level: SimdLevel,
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> PacketHits {
    match level.usable() {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has AVX2.
        SimdLevel::Avx2 => unsafe { x86::closest_avx(nodes, tris, p) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has SSE4.1.
        SimdLevel::Sse41 => unsafe { x86::closest_sse41(nodes, tris, p) },
        _ => closest_kernel::<Portable>(nodes, tris, p),
    }
}

/// Bit `l` set when lane `l` is active and unoccluded.
pub(crate) fn unoccluded(
    level: SimdLevel,
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> u32 {
    match level.usable() {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has AVX2.
        SimdLevel::Avx2 => unsafe { x86::unoccluded_avx(nodes, tris, p) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `usable` checked that the CPU has SSE4.1.
        SimdLevel::Sse41 => unsafe { x86::unoccluded_sse41(nodes, tris, p) },
        _ => unoccluded_kernel::<Portable>(nodes, tris, p),
    }
}

/// Eight `f32` lanes; comparisons give all-ones / all-zeros lanes, as SSE and AVX do. The x86
/// implementations' methods may only run inside the `target_feature` kernels of their level
/// (they are `inline(always)` into them), which are reached only after `SimdLevel::usable`.
pub(in crate::geometry) trait Lanes: Copy {
    fn splat(x: f32) -> Self;
    fn load(a: &[f32; LANES]) -> Self;
    fn store(self, a: &mut [f32; LANES]);
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn lt(self, o: Self) -> Self;
    fn le(self, o: Self) -> Self;
    fn gt(self, o: Self) -> Self;
    fn ge(self, o: Self) -> Self;
    fn eq(self, o: Self) -> Self;
    /// Unordered not-equal (true when either is NaN), as Rust's `!=`.
    fn ne(self, o: Self) -> Self;
    fn and(self, o: Self) -> Self;
    fn or(self, o: Self) -> Self;
    /// Bit `l` set when lane `l`'s sign bit is (a comparison was true).
    fn bits(self) -> u32;
    /// The mask with lane `l` all ones when bit `l` of `bits` is set.
    fn from_bits(bits: u32) -> Self;
    /// `m ? a : b` per lane.
    fn select(m: Self, a: Self, b: Self) -> Self;

    /// [`super::bvh::safe_inverse`] per lane, bit for bit: `±2²³` (`signum(x) / ε`) where `|x| ≤ ε`, else
    /// `1 / x`.
    #[inline(always)]
    fn safe_inverse(self) -> Self {
        let sign = self.and(Self::splat(-0.0));
        let big = sign.or(Self::splat(1.0 / f32::EPSILON));
        let abs = self.and(Self::splat(f32::from_bits(0x7fff_ffff)));
        Self::select(
            abs.le(Self::splat(f32::EPSILON)),
            big,
            Self::splat(1.0).div(self),
        )
    }
}

/// Portable lanes: plain arrays (the compiler may vectorise them for the baseline target).
#[derive(Clone, Copy)]
pub(in crate::geometry) struct Portable([f32; LANES]);

const TRUE: f32 = f32::from_bits(u32::MAX);

impl Portable {
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        Portable(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f32, f32) -> bool) -> Self {
        self.zip(o, |a, b| if f(a, b) { TRUE } else { 0.0 })
    }
}

impl Lanes for Portable {
    #[inline(always)]
    fn splat(x: f32) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn load(a: &[f32; LANES]) -> Self {
        Portable(*a)
    }
    #[inline(always)]
    fn store(self, a: &mut [f32; LANES]) {
        *a = self.0;
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self {
        self.test(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self {
        self.test(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self {
        self.test(o, |a, b| a == b)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Self {
        self.test(o, |a, b| a != b)
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self.zip(o, |a, b| f32::from_bits(a.to_bits() & b.to_bits()))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self.zip(o, |a, b| f32::from_bits(a.to_bits() | b.to_bits()))
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        (0..LANES).fold(0, |m, l| m | ((self.0[l].to_bits() >> 31) << l))
    }
    #[inline(always)]
    fn from_bits(bits: u32) -> Self {
        Portable(std::array::from_fn(|l| {
            if (bits >> l) & 1 == 1 { TRUE } else { 0.0 }
        }))
    }
    #[inline(always)]
    fn select(m: Self, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| {
            if m.0[l].to_bits() >> 31 == 1 {
                a.0[l]
            } else {
                b.0[l]
            }
        }))
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
pub(in crate::geometry) mod x86 {
    //! The SSE4.1 and AVX lanes and the kernels compiled for them. The lane methods are
    //! `inline(always)` into the `target_feature` entry points, where the intrinsics inline.

    #[cfg(target_arch = "x86")]
    use std::arch::x86::*;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    use super::{
        Bvh2Node, LANES, Lanes, PacketHits, PreparedTriangle, RayPacket, closest_kernel,
        unoccluded_kernel,
    };

    /// Lane masks for every 8-bit pattern (what [`Lanes::from_bits`] loads).
    static MASK_TABLE: [[u32; LANES]; 256] = {
        let mut table = [[0u32; LANES]; 256];
        let mut i = 0;
        while i < 256 {
            let mut l = 0;
            while l < LANES {
                if (i >> l) & 1 == 1 {
                    table[i][l] = u32::MAX;
                }
                l += 1;
            }
            i += 1;
        }
        table
    };

    /// One AVX register.
    #[derive(Clone, Copy)]
    pub(in crate::geometry) struct Avx(__m256);

    // SAFETY (every `unsafe` block below): these methods are only reached from the
    // `#[target_feature(enable = "avx2")]` entry points, which run only on CPUs with AVX2.
    impl Lanes for Avx {
        #[inline(always)]
        fn splat(x: f32) -> Self {
            unsafe { Avx(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn load(a: &[f32; LANES]) -> Self {
            unsafe { Avx(_mm256_loadu_ps(a.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, a: &mut [f32; LANES]) {
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Avx(_mm256_add_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx(_mm256_sub_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx(_mm256_mul_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Avx(_mm256_div_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Avx(_mm256_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Avx(_mm256_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_GE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn ne(self, o: Self) -> Self {
            unsafe { Avx(_mm256_cmp_ps::<_CMP_NEQ_UQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            unsafe { Avx(_mm256_and_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            unsafe { Avx(_mm256_or_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { _mm256_movemask_ps(self.0) as u32 }
        }
        #[inline(always)]
        fn from_bits(bits: u32) -> Self {
            let row = &MASK_TABLE[(bits & 0xff) as usize];
            unsafe { Avx(_mm256_loadu_ps(row.as_ptr().cast())) }
        }
        #[inline(always)]
        fn select(m: Self, a: Self, b: Self) -> Self {
            unsafe { Avx(_mm256_blendv_ps(b.0, a.0, m.0)) }
        }
    }

    /// Two SSE registers (lanes 0–3, 4–7).
    #[derive(Clone, Copy)]
    pub(in crate::geometry) struct Sse41(__m128, __m128);

    // SAFETY (every `unsafe` block below): only reached from the
    // `#[target_feature(enable = "sse4.1")]` entry points, run only on CPUs with SSE4.1.
    impl Lanes for Sse41 {
        #[inline(always)]
        fn splat(x: f32) -> Self {
            unsafe { Sse41(_mm_set1_ps(x), _mm_set1_ps(x)) }
        }
        #[inline(always)]
        fn load(a: &[f32; LANES]) -> Self {
            unsafe { Sse41(_mm_loadu_ps(a.as_ptr()), _mm_loadu_ps(a.as_ptr().add(4))) }
        }
        #[inline(always)]
        fn store(self, a: &mut [f32; LANES]) {
            unsafe {
                _mm_storeu_ps(a.as_mut_ptr(), self.0);
                _mm_storeu_ps(a.as_mut_ptr().add(4), self.1);
            }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Sse41(_mm_add_ps(self.0, o.0), _mm_add_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Sse41(_mm_sub_ps(self.0, o.0), _mm_sub_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Sse41(_mm_mul_ps(self.0, o.0), _mm_mul_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Sse41(_mm_div_ps(self.0, o.0), _mm_div_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Sse41(_mm_min_ps(self.0, o.0), _mm_min_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Sse41(_mm_max_ps(self.0, o.0), _mm_max_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Self {
            unsafe { Sse41(_mm_cmplt_ps(self.0, o.0), _mm_cmplt_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn le(self, o: Self) -> Self {
            unsafe { Sse41(_mm_cmple_ps(self.0, o.0), _mm_cmple_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Self {
            unsafe { Sse41(_mm_cmpgt_ps(self.0, o.0), _mm_cmpgt_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Self {
            unsafe { Sse41(_mm_cmpge_ps(self.0, o.0), _mm_cmpge_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn eq(self, o: Self) -> Self {
            unsafe { Sse41(_mm_cmpeq_ps(self.0, o.0), _mm_cmpeq_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn ne(self, o: Self) -> Self {
            // `cmpneq` is unordered: true when either operand is NaN, like Rust's `!=`.
            unsafe { Sse41(_mm_cmpneq_ps(self.0, o.0), _mm_cmpneq_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            unsafe { Sse41(_mm_and_ps(self.0, o.0), _mm_and_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            unsafe { Sse41(_mm_or_ps(self.0, o.0), _mm_or_ps(self.1, o.1)) }
        }
        #[inline(always)]
        fn bits(self) -> u32 {
            unsafe { (_mm_movemask_ps(self.0) | (_mm_movemask_ps(self.1) << 4)) as u32 }
        }
        #[inline(always)]
        fn from_bits(bits: u32) -> Self {
            let row = &MASK_TABLE[(bits & 0xff) as usize];
            unsafe {
                Sse41(
                    _mm_loadu_ps(row.as_ptr().cast()),
                    _mm_loadu_ps(row.as_ptr().add(4).cast()),
                )
            }
        }
        #[inline(always)]
        fn select(m: Self, a: Self, b: Self) -> Self {
            unsafe { Sse41(_mm_blendv_ps(b.0, a.0, m.0), _mm_blendv_ps(b.1, a.1, m.1)) }
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn closest_avx(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> PacketHits {
        closest_kernel::<Avx>(nodes, tris, p)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn unoccluded_avx(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> u32 {
        unoccluded_kernel::<Avx>(nodes, tris, p)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn closest_sse41(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> PacketHits {
        closest_kernel::<Sse41>(nodes, tris, p)
    }

    #[target_feature(enable = "sse4.1")]
    pub(super) fn unoccluded_sse41(
        nodes: &[Bvh2Node],
        tris: &[PreparedTriangle],
        p: &RayPacket,
    ) -> u32 {
        unoccluded_kernel::<Sse41>(nodes, tris, p)
    }
}

/// A packet's rays as lane vectors.
struct Rays<V> {
    o: [V; 3],
    d: [V; 3],
    inv: [V; 3],
    tmin: V,
    /// Per axis, the index (into a box read as `[min.x, min.y, min.z, _, max.x, …]`) of the
    /// plane every active lane meets first: `min` for a positive direction, `max` for a
    /// negative one. Used only when all active lanes agree on the signs ([`ordered`]).
    near: [usize; 3],
    /// The first active lane's origin; all lanes' when [`shared_origin`] says so.
    o0: [f32; 3],
}

/// True when every active lane starts at the same point (camera packets): the slab test then
/// subtracts the origin from each plane once, in scalar, the same value every lane would get
/// (up to the sign of a zero, which no comparison sees).
#[inline(always)]
fn shared_origin<V: Lanes>(r: &Rays<V>, active: u32) -> bool {
    let same = r.o[0]
        .eq(V::splat(r.o0[0]))
        .and(r.o[1].eq(V::splat(r.o0[1])))
        .and(r.o[2].eq(V::splat(r.o0[2])));
    same.bits() & active == active
}

/// True when, on every axis, the active lanes' directions (their inverses) have one sign.
/// The slab test can then take each lane's entry and exit planes from that sign instead of
/// `min`/`max` of the two: the values are identical (rounding is monotonic, so
/// `(min − o)·d⁻¹ ≤ (max − o)·d⁻¹` for `d⁻¹ > 0`), with a third fewer operations.
#[inline(always)]
fn ordered<V: Lanes>(r: &Rays<V>, active: u32) -> bool {
    let zero = V::splat(0.0);
    let (nx, ny, nz) = (
        r.inv[0].lt(zero).bits() & active,
        r.inv[1].lt(zero).bits() & active,
        r.inv[2].lt(zero).bits() & active,
    );
    (nx == 0 || nx == active) && (ny == 0 || ny == active) && (nz == 0 || nz == active)
}

#[inline(always)]
fn rays<V: Lanes>(p: &RayPacket) -> Rays<V> {
    let first = p.active.trailing_zeros().min(LANES as u32 - 1) as usize;
    let d = [V::load(&p.dir[0]), V::load(&p.dir[1]), V::load(&p.dir[2])];
    Rays {
        o: [
            V::load(&p.origin[0]),
            V::load(&p.origin[1]),
            V::load(&p.origin[2]),
        ],
        d,
        inv: [
            d[0].safe_inverse(),
            d[1].safe_inverse(),
            d[2].safe_inverse(),
        ],
        tmin: V::load(&p.tmin),
        near: std::array::from_fn(|k| {
            if p.dir[k][first].is_sign_negative() {
                4 + k
            } else {
                k
            }
        }),
        o0: std::array::from_fn(|k| p.origin[k][first]),
    }
}

/// The slab test of [`super::bvh`]'s single-ray path, per lane: the entry distances and the
/// bits of the lanes that enter the box at or before their `limit`. `ORDERED`: see
/// [`ordered`].
#[inline(always)]
fn box_test<V: Lanes, const ORDERED: bool, const SHARED: bool>(
    node: &Bvh2Node,
    r: &Rays<V>,
    limit: V,
) -> (V, u32) {
    let b = node.aabb();
    if ORDERED {
        // SAFETY: `Aabb` is `repr(C)` of two 16-byte `Vec3A` (x, y, z, then padding), so
        // indices 0–2 are `min.x..z` and 4–6 `max.x..z`; `near` holds only those.
        // (No closures here: they would be compiled without the kernel's target features.)
        let f = (b as *const obvhs::aabb::Aabb).cast::<f32>();
        let [nx, ny, nz] = r.near;
        let (pnx, pny, pnz, pfx, pfy, pfz) = unsafe {
            (
                *f.add(nx),
                *f.add(ny),
                *f.add(nz),
                *f.add(nx ^ 4),
                *f.add(ny ^ 4),
                *f.add(nz ^ 4),
            )
        };
        let (tn, tf) = if SHARED {
            let [ox, oy, oz] = r.o0;
            (
                [
                    V::splat(pnx - ox).mul(r.inv[0]),
                    V::splat(pny - oy).mul(r.inv[1]),
                    V::splat(pnz - oz).mul(r.inv[2]),
                ],
                [
                    V::splat(pfx - ox).mul(r.inv[0]),
                    V::splat(pfy - oy).mul(r.inv[1]),
                    V::splat(pfz - oz).mul(r.inv[2]),
                ],
            )
        } else {
            (
                [
                    V::splat(pnx).sub(r.o[0]).mul(r.inv[0]),
                    V::splat(pny).sub(r.o[1]).mul(r.inv[1]),
                    V::splat(pnz).sub(r.o[2]).mul(r.inv[2]),
                ],
                [
                    V::splat(pfx).sub(r.o[0]).mul(r.inv[0]),
                    V::splat(pfy).sub(r.o[1]).mul(r.inv[1]),
                    V::splat(pfz).sub(r.o[2]).mul(r.inv[2]),
                ],
            )
        };
        let tnear = tn[0].max(tn[1]).max(tn[2]);
        let tfar = tf[0].min(tf[1]).min(tf[2]);
        let hit = tfar
            .ge(tnear)
            .and(tfar.ge(V::splat(0.0)))
            .and(tnear.le(limit));
        return (tnear, hit.bits());
    }
    let t1x = V::splat(b.min.x).sub(r.o[0]).mul(r.inv[0]);
    let t1y = V::splat(b.min.y).sub(r.o[1]).mul(r.inv[1]);
    let t1z = V::splat(b.min.z).sub(r.o[2]).mul(r.inv[2]);
    let t2x = V::splat(b.max.x).sub(r.o[0]).mul(r.inv[0]);
    let t2y = V::splat(b.max.y).sub(r.o[1]).mul(r.inv[1]);
    let t2z = V::splat(b.max.z).sub(r.o[2]).mul(r.inv[2]);
    let tnear = t1x.min(t2x).max(t1y.min(t2y)).max(t1z.min(t2z));
    let tfar = t1x.max(t2x).min(t1y.max(t2y)).min(t1z.max(t2z));
    let hit = tfar
        .ge(tnear)
        .and(tfar.ge(V::splat(0.0)))
        .and(tnear.le(limit));
    (tnear, hit.bits())
}

#[inline(always)]
fn cross<V: Lanes>(a: [V; 3], b: [V; 3]) -> [V; 3] {
    [
        a[1].mul(b[2]).sub(a[2].mul(b[1])),
        a[2].mul(b[0]).sub(a[0].mul(b[2])),
        a[0].mul(b[1]).sub(a[1].mul(b[0])),
    ]
}

#[inline(always)]
fn dot<V: Lanes>(a: [V; 3], b: [V; 3]) -> V {
    a[0].mul(b[0]).add(a[1].mul(b[1])).add(a[2].mul(b[2]))
}

#[inline(always)]
fn splat3<V: Lanes>(v: Vec3A) -> [V; 3] {
    [V::splat(v.x), V::splat(v.y), V::splat(v.z)]
}

/// Möller–Trumbore of [`super::bvh`] per lane: `(t, b1, b2, valid)`, `valid` meaning a hit
/// with `t > tmin` (the caller compares with its `t_max`).
#[inline(always)]
fn intersect<V: Lanes>(tri: &PreparedTriangle, r: &Rays<V>) -> (V, V, V, V) {
    let (v0, e1, e2) = (
        splat3::<V>(tri.v0),
        splat3::<V>(tri.e1),
        splat3::<V>(tri.e2),
    );
    moller_trumbore(v0, e1, e2, &r.o, &r.d, r.tmin)
}

/// The expressions and predicates of [`super::bvh`]'s Möller–Trumbore, lane by lane, for
/// triangles (`v0`, `e1 = v1 − v0`, `e2 = v2 − v0`) and rays (`o`, `d`) of which either side
/// may be splatted: packets test one triangle against their rays, the wide tree one ray
/// against a leaf's triangles. `(t, b1, b2, valid)`, `valid` meaning a hit with `t > tmin`.
#[inline(always)]
pub(in crate::geometry) fn moller_trumbore<V: Lanes>(
    v0: [V; 3],
    e1: [V; 3],
    e2: [V; 3],
    o: &[V; 3],
    d: &[V; 3],
    tmin: V,
) -> (V, V, V, V) {
    let p = cross(*d, e2);
    let det = dot(e1, p);
    let inv_det = V::splat(1.0).div(det);
    let s = [o[0].sub(v0[0]), o[1].sub(v0[1]), o[2].sub(v0[2])];
    let b1 = dot(s, p).mul(inv_det);
    let q = cross(s, e1);
    let b2 = dot(*d, q).mul(inv_det);
    let t = dot(e2, q).mul(inv_det);
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let valid = det
        .ne(zero)
        .and(b1.ge(zero))
        .and(b1.le(one))
        .and(b2.ge(zero))
        .and(b1.add(b2).le(one))
        .and(t.gt(tmin));
    (t, b1, b2, valid)
}

/// What a traversal asks of its query.
trait Query<V> {
    /// Per-lane culling distance.
    fn limit(&self) -> V;
    /// Lanes that still want nodes.
    fn live(&self) -> u32;
    /// Tests a leaf's triangles for the lanes in `mask`; false stops the traversal.
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool;
}

/// Iterates over the set bits of `m`, lowest first.
#[inline(always)]
pub(crate) fn lanes_of(mut m: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (m != 0).then(|| {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            l
        })
    })
}

/// Depth-first masked traversal, the child most lanes enter first visited first.
#[inline(always)]
fn traverse<V: Lanes, Q: Query<V>, const ORDERED: bool, const SHARED: bool>(
    nodes: &[Bvh2Node],
    r: &Rays<V>,
    q: &mut Q,
) {
    let Some(root) = nodes.first() else {
        return;
    };
    let mask = box_test::<V, ORDERED, SHARED>(root, r, q.limit()).1 & q.live();
    if mask == 0 {
        return;
    }
    if root.is_leaf() {
        q.leaf(root, mask);
        return;
    }
    let mut stack: Stack<(u32, u32)> = Stack::new();
    let (mut current, mut mask) = (root.first_index as usize, mask);
    loop {
        let limit = q.limit();
        let (a, b) = (&nodes[current], &nodes[current + 1]);
        let (ta, ma) = box_test::<V, ORDERED, SHARED>(a, r, limit);
        let (tb, mb) = box_test::<V, ORDERED, SHARED>(b, r, limit);
        let (ma, mb) = (ma & mask, mb & mask);
        let both = ma & mb;
        // The child most lanes enter first, first (b when a is entered by none).
        let closer = tb.lt(ta).bits() & both;
        let b_first = (2 * closer.count_ones() > both.count_ones()) | (ma == 0);
        let ((near, m_near), (far, m_far, t_far)) = if b_first {
            ((b, mb), (a, ma, ta))
        } else {
            ((a, ma), (b, mb, tb))
        };
        let mut next = None;
        let mut m_far = m_far;
        if m_near != 0 {
            if near.is_leaf() {
                if !q.leaf(near, m_near) {
                    return;
                }
                // The leaf may have lowered some lanes' limits (or retired lanes).
                m_far &= t_far.le(q.limit()).bits() & q.live();
            } else {
                next = Some((near.first_index, m_near));
            }
        }
        if m_far != 0 {
            if far.is_leaf() {
                if !q.leaf(far, m_far) {
                    return;
                }
            } else if next.is_none() {
                next = Some((far.first_index, m_far));
            } else {
                stack.push((far.first_index, m_far));
            }
        }
        let (n, m) = match next {
            Some(x) => x,
            None => loop {
                let Some((n, m)) = stack.pop() else {
                    return;
                };
                let m = m & q.live();
                if m != 0 {
                    break (n, m);
                }
            },
        };
        current = n as usize;
        mask = m;
    }
}

/// Traverses with the slab test specialised for the packet (see [`ordered`],
/// [`shared_origin`]).
#[inline(always)]
fn dispatch<V: Lanes, Q: Query<V>>(nodes: &[Bvh2Node], r: &Rays<V>, q: &mut Q) {
    let active = q.live();
    match (ordered(r, active), shared_origin(r, active)) {
        (true, true) => traverse::<V, Q, true, true>(nodes, r, q),
        (true, false) => traverse::<V, Q, true, false>(nodes, r, q),
        _ => traverse::<V, Q, false, false>(nodes, r, q),
    }
}

/// Closest-hit query state.
struct Closest<'a, V> {
    tris: &'a [PreparedTriangle],
    rays: &'a Rays<V>,
    active: u32,
    best_t: V,
    b1: V,
    b2: V,
    limit: V,
    slot: [u32; LANES],
}

impl<V: Lanes> Query<V> for Closest<'_, V> {
    #[inline(always)]
    fn limit(&self) -> V {
        self.limit
    }

    #[inline(always)]
    fn live(&self) -> u32 {
        self.active
    }

    #[inline(always)]
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool {
        for slot in node.first_index..node.first_index + node.prim_count {
            let (t, b1, b2, valid) = intersect(&self.tris[slot as usize], self.rays);
            let mut take = valid.and(t.lt(self.best_t)).bits() & mask;
            let ties = valid.and(t.eq(self.best_t)).bits() & mask;
            for l in lanes_of(ties) {
                // `bvh::replaces`: an equally near hit in a lower slot than an existing one.
                if self.slot[l] != NO_SLOT && slot < self.slot[l] {
                    take |= 1 << l;
                }
            }
            if take != 0 {
                let m = V::from_bits(take);
                self.best_t = V::select(m, t, self.best_t);
                self.b1 = V::select(m, b1, self.b1);
                self.b2 = V::select(m, b2, self.b2);
                self.limit = self.best_t.mul(V::splat(CULL_MARGIN));
                for l in lanes_of(take) {
                    self.slot[l] = slot;
                }
            }
        }
        true
    }
}

#[inline(always)]
fn closest_kernel<V: Lanes>(
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> PacketHits {
    let rays = rays::<V>(p);
    let best_t = V::load(&p.tmax);
    let mut q = Closest {
        tris,
        rays: &rays,
        active: p.active & ((1 << LANES) - 1),
        best_t,
        b1: V::splat(0.0),
        b2: V::splat(0.0),
        limit: best_t.mul(V::splat(CULL_MARGIN)),
        slot: [NO_SLOT; LANES],
    };
    if q.active != 0 {
        dispatch(nodes, &rays, &mut q);
    }
    let mut out = PacketHits {
        t: [0.0; LANES],
        b1: [0.0; LANES],
        b2: [0.0; LANES],
        slot: q.slot,
    };
    q.best_t.store(&mut out.t);
    q.b1.store(&mut out.b1);
    q.b2.store(&mut out.b2);
    out
}

/// Occlusion query state.
struct Occlusion<'a, V> {
    tris: &'a [PreparedTriangle],
    rays: &'a Rays<V>,
    active: u32,
    blocked: u32,
    tmax: V,
    limit: V,
}

impl<V: Lanes> Query<V> for Occlusion<'_, V> {
    #[inline(always)]
    fn limit(&self) -> V {
        self.limit
    }

    #[inline(always)]
    fn live(&self) -> u32 {
        self.active & !self.blocked
    }

    #[inline(always)]
    fn leaf(&mut self, node: &Bvh2Node, mask: u32) -> bool {
        let mut mask = mask & !self.blocked;
        for slot in node.first_index..node.first_index + node.prim_count {
            let (t, _, _, valid) = intersect(&self.tris[slot as usize], self.rays);
            let hit = valid.and(t.lt(self.tmax)).bits() & mask;
            if hit != 0 {
                self.blocked |= hit;
                mask &= !hit;
                if mask == 0 {
                    break;
                }
            }
        }
        self.live() != 0
    }
}

#[inline(always)]
fn unoccluded_kernel<V: Lanes>(
    nodes: &[Bvh2Node],
    tris: &[PreparedTriangle],
    p: &RayPacket,
) -> u32 {
    let rays = rays::<V>(p);
    let tmax = V::load(&p.tmax);
    let mut q = Occlusion {
        tris,
        rays: &rays,
        active: p.active & ((1 << LANES) - 1),
        blocked: 0,
        tmax,
        limit: tmax.mul(V::splat(CULL_MARGIN)),
    };
    if q.active != 0 {
        dispatch(nodes, &rays, &mut q);
    }
    q.active & !q.blocked
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use glam::DVec3;

    use super::*;
    use crate::geometry::bvh::{MeshBvh, TriangleHit, to_f32};
    use crate::geometry::mesh::TriMesh;

    /// A small seeded generator (splitmix64), uniform in [0, 1).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        }

        fn range(&mut self, a: f32, b: f32) -> f32 {
            a + (b - a) * self.next()
        }

        fn unit(&mut self) -> Vec3A {
            loop {
                let v = Vec3A::new(
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                );
                let l = v.length_squared();
                if l > 1e-4 && l <= 1.0 {
                    return v / l.sqrt();
                }
            }
        }
    }

    type Ray = (Vec3A, Vec3A, f32, f32);

    /// Every bit of a hit, so that "equal" means identical.
    fn key(h: &Option<TriangleHit>) -> Option<(u32, u32, u32, u32, [u32; 3])> {
        h.map(|h| {
            (
                h.t.to_bits(),
                h.face,
                h.b1.to_bits(),
                h.b2.to_bits(),
                h.position.to_array().map(f32::to_bits),
            )
        })
    }

    /// Lane patterns the rays are packed with: full packets, holes, a single lane.
    const PATTERNS: [u32; 6] = [0xff, 0x55, 0x81, 0x10, 0xfe, 0x3c];

    /// Traces `rays` singly and in packets at every supported SIMD level, asserts identical
    /// answers lane by lane (and nothing in inactive lanes, which hold rays too); returns the
    /// numbers of hits and of blocked rays.
    fn compare(bvh: &MeshBvh, rays: &[Ray]) -> (usize, usize) {
        let single: Vec<_> = rays
            .iter()
            .map(|&(o, d, t0, t1)| (bvh.closest_hit(o, d, t0, t1), bvh.unoccluded(o, d, t0, t1)))
            .collect();
        for level in SimdLevel::supported() {
            let mut next = 0;
            let mut k = 0;
            while next < rays.len() {
                let pattern = PATTERNS[k % PATTERNS.len()];
                k += 1;
                let mut packet = RayPacket::new();
                let mut lane_ray = [usize::MAX; LANES];
                for l in 0..LANES {
                    // Inactive lanes get a real ray as well (the one after), then are masked.
                    let i = (next + l).min(rays.len() - 1);
                    let (o, d, t0, t1) = rays[i];
                    packet.set(l, o, d, t0, t1);
                }
                let mut used = 0;
                for (l, slot) in lane_ray.iter_mut().enumerate() {
                    if pattern >> l & 1 == 1 && next + used < rays.len() {
                        let (o, d, t0, t1) = rays[next + used];
                        packet.set(l, o, d, t0, t1);
                        *slot = next + used;
                        used += 1;
                    }
                }
                packet.active = lane_ray
                    .iter()
                    .enumerate()
                    .filter(|(_, i)| **i != usize::MAX)
                    .fold(0, |m, (l, _)| m | 1 << l);
                next += used;
                let hits = bvh.closest_hit_packet_with(level, &packet);
                let open = bvh.unoccluded_packet_with(level, &packet);
                for l in 0..LANES {
                    match lane_ray[l] {
                        usize::MAX => {
                            assert!(hits[l].is_none(), "{level:?}: inactive lane {l} hit");
                            assert_eq!(open >> l & 1, 0, "{level:?}: inactive lane {l}");
                        }
                        i => {
                            assert_eq!(
                                key(&hits[l]),
                                key(&single[i].0),
                                "{level:?}: ray {i} {:?} in lane {l}",
                                rays[i]
                            );
                            assert_eq!(
                                open >> l & 1 == 1,
                                single[i].1,
                                "{level:?}: occlusion of ray {i} {:?}",
                                rays[i]
                            );
                        }
                    }
                }
            }
        }
        (
            single.iter().filter(|s| s.0.is_some()).count(),
            single.iter().filter(|s| !s.1).count(),
        )
    }

    /// Random, coherent (camera and shadow), inside, vertex-aimed and missing rays around a
    /// mesh of radius about `r` centred at `c`.
    fn ray_sets(mesh: &TriMesh, bvh: &MeshBvh, c: Vec3A, r: f32, rng: &mut Rng) -> Vec<Vec<Ray>> {
        let inf = f32::INFINITY;
        // Random origins in a box around the body, random directions, some finite segments.
        let random: Vec<Ray> = (0..4000)
            .map(|i| {
                let o = c + 2.0
                    * r
                    * Vec3A::new(
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                    );
                let tmax = if i % 3 == 0 {
                    rng.range(0.0, 3.0 * r)
                } else {
                    inf
                };
                (o, rng.unit(), 0.0, tmax)
            })
            .collect();
        // A camera at 5 radii, rays in a raster over the body, 8 per "pixel".
        let eye = c + Vec3A::new(0.3 * r, -5.0 * r, 0.7 * r);
        let fwd = (c - eye).normalize();
        let right = fwd.cross(Vec3A::Z).normalize();
        let up = right.cross(fwd);
        let mut camera = Vec::new();
        for py in 0..24 {
            for px in 0..24 {
                for _ in 0..8 {
                    let u = (px as f32 + rng.next()) / 24.0 * 2.0 - 1.0;
                    let v = (py as f32 + rng.next()) / 24.0 * 2.0 - 1.0;
                    let d = (fwd + 0.25 * (u * right + v * up)).normalize();
                    camera.push((eye, d, 0.0, inf));
                }
            }
        }
        // Shadow rays from the camera hits (offset along the face normal) toward one Sun.
        let sun = Vec3A::new(0.6, -0.3, 0.74).normalize();
        let shadow: Vec<Ray> = camera
            .iter()
            .filter_map(|&(o, d, _, _)| {
                let h = bvh.closest_hit(o, d, 0.0, inf)?;
                let n = to_f32(mesh.face_normal(h.face as usize));
                (n.dot(sun) > 0.0).then(|| (h.position + 1e-4 * r * n, sun, 0.0, inf))
            })
            .collect();
        // From inside the body (near its centre), every direction.
        let inside: Vec<Ray> = (0..800)
            .map(|_| (c + 0.05 * r * rng.unit(), rng.unit(), 0.0, inf))
            .collect();
        // Aimed exactly at vertices and edge midpoints, where faces tie.
        let aimed: Vec<Ray> = mesh
            .faces
            .iter()
            .take(600)
            .enumerate()
            .map(|(i, f)| {
                let a = to_f32(mesh.vertices[f[0] as usize]);
                let b = to_f32(mesh.vertices[f[1] as usize]);
                let target = if i % 2 == 0 { a } else { 0.5 * (a + b) };
                let o = c + 4.0 * r * rng.unit();
                (o, (target - o).normalize(), 0.0, inf)
            })
            .collect();
        // Pointing away from the body.
        let away: Vec<Ray> = (0..400)
            .map(|_| {
                let d = rng.unit();
                (c + 3.0 * r * d, d, 0.0, inf)
            })
            .collect();
        vec![random, camera, shadow, inside, aimed, away]
    }

    /// Checks every ray set on `mesh`; `convex` says whether shadow rays can be blocked.
    fn check_mesh(mesh: &TriMesh, convex: bool, seed: u64) {
        let bvh = MeshBvh::build(mesh);
        let c = to_f32(mesh.mass_properties().centroid);
        let r = mesh.max_distance_from(mesh.mass_properties().centroid) as f32;
        let mut rng = Rng(seed);
        let sets = ray_sets(mesh, &bvh, c, r, &mut rng);
        let names = ["random", "camera", "shadow", "inside", "aimed", "away"];
        for (name, rays) in names.iter().zip(&sets) {
            let (hits, blocked) = compare(&bvh, rays);
            let n = rays.len();
            match *name {
                "inside" => assert_eq!((hits, blocked), (n, n), "{name}"),
                "away" => assert_eq!((hits, blocked), (0, 0), "{name}"),
                "camera" | "aimed" => assert!(hits > n / 10 && hits < n, "{name}: {hits}/{n}"),
                "shadow" if convex => assert_eq!(blocked, 0, "{name}"),
                _ => assert!(blocked > 0 && blocked < n, "{name}: {blocked}/{n} blocked"),
            }
        }
        assert!(sets[2].len() > 500, "too few shadow rays");
    }

    #[test]
    fn packets_answer_as_single_rays_on_an_icosphere() {
        check_mesh(
            &TriMesh::icosphere(1.3, DVec3::new(0.2, -0.1, 0.4), 3),
            true,
            7,
        );
    }

    #[test]
    fn packets_answer_as_single_rays_on_a_real_shape() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/mithra.obj");
        let (mesh, _) = TriMesh::load_obj(&path).expect("scenes/shapes/mithra.obj loads");
        assert!(mesh.faces.len() > 5000);
        check_mesh(&mesh, false, 11);
    }

    #[test]
    fn a_packet_with_no_active_lane_finds_nothing() {
        let bvh = MeshBvh::build(&TriMesh::icosphere(1.0, DVec3::ZERO, 2));
        for level in SimdLevel::supported() {
            let hits = bvh.closest_hit_packet_with(level, &RayPacket::new());
            assert!(hits.iter().all(Option::is_none));
            assert_eq!(bvh.unoccluded_packet_with(level, &RayPacket::new()), 0);
        }
    }

    #[test]
    fn the_portable_level_is_always_there_and_modes_parse() {
        assert!(SimdLevel::supported().contains(&SimdLevel::Portable));
        assert!(SimdLevel::best().is_supported());
        assert_eq!(
            TraceMode::parse("scalar"),
            Ok(TraceMode::Packets(SimdLevel::Portable))
        );
        assert_eq!(TraceMode::parse(" Single "), Ok(TraceMode::SingleRay));
        assert_eq!(
            TraceMode::parse("auto"),
            Ok(TraceMode::Packets(SimdLevel::best()))
        );
        assert!(TraceMode::parse("avx").unwrap() != TraceMode::SingleRay);
        let err = TraceMode::parse("fast").unwrap_err();
        assert!(
            err.contains("SHAPECUBE_SIMD") && err.contains("fast"),
            "{err}"
        );
    }
}

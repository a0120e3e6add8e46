//! SIMD lanes: eight `f32` values in one AVX register, two SSE4.1 registers or a plain array,
//! behind one trait (`Lanes`), and the lane-wise Möller–Trumbore test that the packet
//! kernels (one triangle, eight rays) and the wide tree (one ray, eight triangles) share.

use glam::Vec3A;

/// Rays per packet.
pub const LANES: usize = 8;

/// Eight `f32` lanes; comparisons give all-ones / all-zeros lanes, as SSE and AVX do. The x86
/// implementations' methods may only run inside the `target_feature` kernels of their level
/// (they are `inline(always)` into them), which are reached only after `SimdLevel::usable`.
pub(crate) trait Lanes: Copy {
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

    /// [`super::rules::safe_inverse`] per lane, bit for bit: `±2²³` (`signum(x) / ε`) where `|x| ≤ ε`, else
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
pub(crate) struct Portable([f32; LANES]);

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
pub(crate) mod x86 {
    //! The SSE4.1 and AVX lanes. Their methods are `inline(always)` into the kernels'
    //! `target_feature` entry points, where the intrinsics inline.

    #[cfg(target_arch = "x86")]
    use std::arch::x86::*;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    use crate::geometry::bvh::lanes::{LANES, Lanes};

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

    /// The two-operand [`Lanes`] methods, each one intrinsic (`name => intrinsic`) applied to
    /// the register or, with `two halves`, to each half; `inline(always)` like the rest.
    macro_rules! binary {
        ($lanes:ident: $($name:ident => $op:path),* $(,)?) => {$(
            #[inline(always)]
            fn $name(self, o: Self) -> Self {
                unsafe { $lanes($op(self.0, o.0)) }
            }
        )*};
        ($lanes:ident, two halves: $($name:ident => $op:path),* $(,)?) => {$(
            #[inline(always)]
            fn $name(self, o: Self) -> Self {
                unsafe { $lanes($op(self.0, o.0), $op(self.1, o.1)) }
            }
        )*};
    }

    /// One AVX register.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx(__m256);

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
        binary! { Avx:
            add => _mm256_add_ps,
            sub => _mm256_sub_ps,
            mul => _mm256_mul_ps,
            div => _mm256_div_ps,
            min => _mm256_min_ps,
            max => _mm256_max_ps,
            lt => _mm256_cmp_ps::<_CMP_LT_OQ>,
            le => _mm256_cmp_ps::<_CMP_LE_OQ>,
            gt => _mm256_cmp_ps::<_CMP_GT_OQ>,
            ge => _mm256_cmp_ps::<_CMP_GE_OQ>,
            eq => _mm256_cmp_ps::<_CMP_EQ_OQ>,
            ne => _mm256_cmp_ps::<_CMP_NEQ_UQ>,
            and => _mm256_and_ps,
            or => _mm256_or_ps,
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
    pub(crate) struct Sse41(__m128, __m128);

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
        binary! { Sse41, two halves:
            add => _mm_add_ps,
            sub => _mm_sub_ps,
            mul => _mm_mul_ps,
            div => _mm_div_ps,
            min => _mm_min_ps,
            max => _mm_max_ps,
            lt => _mm_cmplt_ps,
            le => _mm_cmple_ps,
            gt => _mm_cmpgt_ps,
            ge => _mm_cmpge_ps,
            eq => _mm_cmpeq_ps,
            // `cmpneq` is unordered: true when either operand is NaN, like Rust's `!=`.
            ne => _mm_cmpneq_ps,
            and => _mm_and_ps,
            or => _mm_or_ps,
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
}

#[inline(always)]
pub(crate) fn cross<V: Lanes>(a: [V; 3], b: [V; 3]) -> [V; 3] {
    [
        a[1].mul(b[2]).sub(a[2].mul(b[1])),
        a[2].mul(b[0]).sub(a[0].mul(b[2])),
        a[0].mul(b[1]).sub(a[1].mul(b[0])),
    ]
}

#[inline(always)]
pub(crate) fn dot<V: Lanes>(a: [V; 3], b: [V; 3]) -> V {
    a[0].mul(b[0]).add(a[1].mul(b[1])).add(a[2].mul(b[2]))
}

#[inline(always)]
pub(crate) fn splat3<V: Lanes>(v: Vec3A) -> [V; 3] {
    [V::splat(v.x), V::splat(v.y), V::splat(v.z)]
}

/// The expressions and predicates of [`super::rules::intersect`], lane by lane, for
/// triangles (`v0`, `e1 = v1 − v0`, `e2 = v2 − v0`) and rays (`o`, `d`) of which either side
/// may be splatted: packets test one triangle against their rays, the wide tree one ray
/// against a leaf's triangles. `(t, b1, b2, valid)`, `valid` meaning a hit with `t > tmin`.
#[inline(always)]
pub(crate) fn moller_trumbore<V: Lanes>(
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

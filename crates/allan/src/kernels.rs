//! The inner loop of the overlapping estimators, compiled twice: for baseline x86-64 (SSE2, runs on
//! any x86-64 CPU) and for AVX2 + FMA, picked at run time when the CPU has them.
//!
//! Runtime feature dispatch needs `#[target_feature]` functions, which can only be entered through
//! `unsafe`; the `pulp` crate wraps that behind a safe API (`V3::try_new` checks the CPU, its
//! `vectorize` runs our code inside the AVX2/FMA context), so this crate keeps `unsafe_code = deny`.
//!
//! Must not know: τ grids, term counts, phase conversion — callers hand it equal-length slices.

/// Which instruction set the kernels may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Simd {
    /// The fastest the running CPU supports (AVX2 + FMA where present, else baseline).
    #[default]
    Auto,
    /// Baseline codegen only (SSE2 on x86-64): the reference path, and what every CPU runs.
    Baseline,
}

impl Simd {
    /// Name of the instruction set the kernels actually use on this CPU for `self`.
    pub fn resolved_name(self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        if self == Self::Auto && pulp::x86::V3::try_new().is_some() {
            return "avx2+fma";
        }
        "baseline"
    }
}

/// The inner sums, one implementation per instruction set.
pub(crate) trait Kernels: Copy {
    /// Σᵢ (c[i] − 2 b[i] + a[i])² over three slices of equal length.
    fn second_diff_sq_sum(self, a: &[f64], b: &[f64], c: &[f64]) -> f64;
}

/// Work that runs with whichever [`Kernels`] the dispatcher picks. Implementations of `run` must
/// be `#[inline(always)]` so that their loops are compiled inside the AVX2 context.
pub(crate) trait WithKernels {
    type Output;
    fn run<K: Kernels>(self, kernels: K) -> Self::Output;
}

/// Runs `op` with the kernels allowed by `simd` and supported by the CPU.
pub(crate) fn dispatch<Op: WithKernels>(simd: Simd, op: Op) -> Op::Output {
    #[cfg(target_arch = "x86_64")]
    if simd == Simd::Auto
        && let Some(v3) = pulp::x86::V3::try_new()
    {
        return <pulp::x86::V3 as pulp::Simd>::vectorize(v3, InSimd(op));
    }
    let _ = simd;
    op.run(Baseline)
}

/// Adapter: pulp calls `with_simd` inside the target-feature context.
struct InSimd<Op>(Op);

impl<Op: WithKernels> pulp::WithSimd for InSimd<Op> {
    type Output = Op::Output;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        self.0.run(Wide(simd))
    }
}

/// Plain Rust that LLVM vectorises with the baseline instruction set.
#[derive(Clone, Copy)]
pub(crate) struct Baseline;

/// Accumulators of the baseline kernel: 4 SSE2 registers of 2 lanes. Fewer leave the adder
/// latency exposed, more spill.
const LANES: usize = 8;

impl Kernels for Baseline {
    #[inline(always)]
    fn second_diff_sq_sum(self, a: &[f64], b: &[f64], c: &[f64]) -> f64 {
        let n = a.len();
        let (b, c) = (&b[..n], &c[..n]);
        // −2·b as a multiply: LLVM would rewrite 2.0·b into b + b, which puts four of the five
        // operations per term on the adder ports (two on Zen 4); the opaque constant keeps the
        // doubling on the multiplier ports (≈ 10 % faster on L1-resident data; bit-identical,
        // since doubling is exact either way).
        let minus_two = std::hint::black_box(-2.0f64);
        let (a8, a_tail) = a.as_chunks::<LANES>();
        let (b8, b_tail) = b.as_chunks::<LANES>();
        let (c8, c_tail) = c.as_chunks::<LANES>();
        let mut acc = [0.0f64; LANES];
        for ((a8, b8), c8) in a8.iter().zip(b8).zip(c8) {
            for k in 0..LANES {
                let d = (c8[k] + a8[k]) + b8[k] * minus_two;
                acc[k] += d * d;
            }
        }
        let mut tail = 0.0;
        for ((&a1, &b1), &c1) in a_tail.iter().zip(b_tail).zip(c_tail) {
            let d = (c1 + a1) + b1 * minus_two;
            tail += d * d;
        }
        // Lane-wise combination in register order (k, k+2, …) keeps the reduction in vectors.
        ((acc[0] + acc[2]) + (acc[4] + acc[6])) + ((acc[1] + acc[3]) + (acc[5] + acc[7])) + tail
    }
}

/// Explicit SIMD through pulp (4 × f64 with fused multiply-add on AVX2).
#[derive(Clone, Copy)]
struct Wide<S>(S);

/// Independent vector accumulators of the wide kernel (hides the FMA latency).
const WIDE_ACC: usize = 4;

impl<S: pulp::Simd> Kernels for Wide<S> {
    #[inline(always)]
    fn second_diff_sq_sum(self, a: &[f64], b: &[f64], c: &[f64]) -> f64 {
        let simd = self.0;
        let n = a.len();
        let (b, c) = (&b[..n], &c[..n]);
        let (av, a_tail) = S::as_simd_f64s(a);
        let (bv, b_tail) = S::as_simd_f64s(b);
        let (cv, c_tail) = S::as_simd_f64s(c);
        let minus_two = simd.splat_f64s(-2.0);
        let zero = simd.splat_f64s(0.0);
        let mut acc = [zero; WIDE_ACC];
        let (a4, a_rest) = av.as_chunks::<WIDE_ACC>();
        let (b4, b_rest) = bv.as_chunks::<WIDE_ACC>();
        let (c4, c_rest) = cv.as_chunks::<WIDE_ACC>();
        for ((a4, b4), c4) in a4.iter().zip(b4).zip(c4) {
            for k in 0..WIDE_ACC {
                let d = simd.mul_add_f64s(b4[k], minus_two, simd.add_f64s(c4[k], a4[k]));
                acc[k] = simd.mul_add_f64s(d, d, acc[k]);
            }
        }
        for ((&a1, &b1), &c1) in a_rest.iter().zip(b_rest).zip(c_rest) {
            let d = simd.mul_add_f64s(b1, minus_two, simd.add_f64s(c1, a1));
            acc[0] = simd.mul_add_f64s(d, d, acc[0]);
        }
        let v = simd.add_f64s(simd.add_f64s(acc[0], acc[1]), simd.add_f64s(acc[2], acc[3]));
        let mut tail = 0.0;
        for ((&a1, &b1), &c1) in a_tail.iter().zip(b_tail).zip(c_tail) {
            let d = (c1 + a1) - 2.0 * b1;
            tail += d * d;
        }
        simd.reduce_sum_f64s(v) + tail
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct SecondDiff<'a>(&'a [f64], usize);

    impl WithKernels for SecondDiff<'_> {
        type Output = f64;
        #[inline(always)]
        fn run<K: Kernels>(self, k: K) -> f64 {
            let (x, m) = (self.0, self.1);
            let n = x.len() - 2 * m;
            k.second_diff_sq_sum(&x[..n], &x[m..m + n], &x[2 * m..2 * m + n])
        }
    }

    /// The plain sum and a bound on the rounding difference any evaluation order may have:
    /// each d carries ≤ 4ε(|a| + 2|b| + |c|) of error (so d² about 2|d| times that), and summing
    /// n positive terms adds ≤ n ε of the total.
    fn naive(x: &[f64], m: usize) -> (f64, f64) {
        let n = x.len() - 2 * m;
        let mut sum = 0.0;
        let mut term_err = 0.0;
        for i in 0..n {
            let d = x[i + 2 * m] - 2.0 * x[i + m] + x[i];
            sum += d * d;
            let scale = x[i].abs() + 2.0 * x[i + m].abs() + x[i + 2 * m].abs();
            term_err += 2.0 * d.abs() * 4.0 * f64::EPSILON * scale;
        }
        (sum, term_err + 2.0 * n as f64 * f64::EPSILON * sum)
    }

    /// Both instruction sets give the plain sum to rounding level, for every length remainder.
    #[test]
    fn kernels_agree_with_the_definition() {
        // Deterministic random walk, so the terms are small differences of large values.
        let x = crate::testdata::random_walk(5000, 0x9e37_79b9_7f4a_7c15);
        for len in [3usize, 4, 17, 31, 32, 33, 100, 1001, 5000] {
            for m in [1usize, 2, 3, 7, 64] {
                if len <= 2 * m {
                    continue;
                }
                let x = &x[..len];
                let (want, tol) = naive(x, m);
                for simd in [Simd::Auto, Simd::Baseline] {
                    let got = dispatch(simd, SecondDiff(x, m));
                    assert!(
                        (got - want).abs() <= tol,
                        "{simd:?} len {len} m {m}: {got} vs {want}"
                    );
                }
            }
        }
    }
}

//! A branch-free `2^x` for the pixel loops.
//!
//! `f32::exp` calls libm, which LLVM cannot vectorise; this is plain arithmetic and bit
//! operations, so a row of 16 pixels becomes a handful of AVX-512 / AVX2 instructions.
//! The splats store their exponent in base 2 (see `project::Splat2d`), which makes the
//! range reduction exact and cheap: `x = n + r`, n = round(x), |r| ≤ 1/2, then a degree-5
//! polynomial for `2^r` (fitted for minimax relative error) and the exponent bits for
//! `2^n`. Relative error ≤ 3e-7 (see the test), about 2 ulp: far below the 1e-4 image
//! tolerance and the gradient-test tolerances. Inputs below −126 are clamped, so masked
//! lanes far from a Gaussian stay normal, finite numbers (≈ 1.2e-38).

/// `2^x` for `x ≤ 0` (the pixel loops' case: one clamp). Relative error ≤ 3e-7; results
/// for x > 0 are not meaningful. Uses fused multiply-adds: call it from code compiled with
/// FMA (the multiversioned kernels), where `mul_add` is one instruction.
#[inline(always)]
pub fn exp2(x: f32) -> f32 {
    exp2_core(x.max(-126.0), f32::mul_add)
}

/// `e^x` for any x (clamped to [−87, 88]); relative error ≤ 3e-7 + 6e-8·|x| (the second
/// term is the rounding of x·log₂e in f32). Plain multiplies and adds, for scalar code
/// built for baseline x86-64, where `mul_add` would be a slow library call.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    exp2_core(
        (x * std::f32::consts::LOG2_E).clamp(-126.0, 127.0),
        |a, b, c| a * b + c,
    )
}

/// `2^x` for x in [−126, 127], with `fma(a, b, c) = a·b + c`.
#[inline(always)]
fn exp2_core(x: f32, fma: impl Fn(f32, f32, f32) -> f32) -> f32 {
    // 1.5·2^23: adding it rounds to an integer held in the low mantissa bits.
    const MAGIC: f32 = 12_582_912.0;
    let t = x + MAGIC;
    let r = x - (t - MAGIC);
    let mut p = 1.327_647e-3_f32;
    p = fma(p, r, 9.675_541e-3);
    p = fma(p, r, 5.550_713_5e-2);
    p = fma(p, r, 0.240_221_2);
    p = fma(p, r, 0.693_146_94);
    p = fma(p, r, 1.000_000_1);
    // The low bits of `t` hold n, offset by the magic's own bits.
    let bits = t.to_bits().wrapping_sub(MAGIC.to_bits()).wrapping_add(127) << 23;
    p * f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    #[test]
    fn relative_error_is_tiny_over_the_used_range() {
        let mut worst = 0.0f64;
        let steps = 400_000;
        for i in 0..=steps {
            let x = -126.0 * i as f64 / steps as f64;
            let x = x as f32;
            let got = super::exp2(x) as f64;
            let want = (x as f64).exp2();
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
        assert_eq!(super::exp2(-1000.0), super::exp2(-126.0));
        assert!(super::exp2(-1000.0) > 0.0);
        assert!(
            (super::exp2(0.0) - 1.0).abs() <= 2.0 * f32::EPSILON,
            "2⁰ = 1"
        );
    }

    #[test]
    fn natural_exp_is_accurate_for_both_signs() {
        for i in -2000..=2000 {
            let x = i as f32 * 0.01;
            let (got, want) = (super::exp(x) as f64, (x as f64).exp());
            let bound = 3e-7 + 6e-8 * (x as f64).abs();
            assert!(((got - want) / want).abs() < bound, "x {x}");
        }
    }
}

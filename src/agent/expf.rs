//! `exp` of an f32, computed the same way on every CPU and libm.
//!
//! The algorithm is glibc's and musl's `expf` (Szabolcs Nagy's, from Arm's optimized-routines,
//! glibc ≥ 2.28): with `N = 32`, `x·N/ln 2 = k + r` for an integer `k` and `|r| ≤ ½`, and
//! `eˣ = 2^(k/N) · 2^(r/N)`, the first factor from a table of `2^(i/N)` with `k` added to its
//! exponent bits, the second a cubic in `r`; all in f64, then rounded once to f32 (within 0.502
//! ulp). The trainer used to call libm's `expf`, and glibc picks its variant by CPU: on CPUs with FMA
//! it runs the same polynomial with fused multiply-adds, which gives other bits for exactly two
//! of the 2³² inputs (`x = 32.564632` and `−63.09946`, one ulp each; measured over every input
//! against `__expf_fma` and, with `GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`, `__expf_sse2`,
//! which this function equals everywhere). Here every operation is a separate IEEE multiply or
//! add, so the result is the same on every CPU, and the native backend's AVX2 kernel
//! (`exp_all`) computes four at once with the same operations.

/// `2^(i/32)` rounded to f64, for `i = 0..32`, as its bits minus `i << 47`: adding `k << 47`
/// (the bits of `k` from the rounding shift) then gives `2^(k/32)` for every `k ≡ i mod 32`.
/// Computed with Python's `decimal` at 60 digits and rounded by `fractions.Fraction` (checked by
/// `table_holds_two_to_the_i_over_32`).
pub(crate) const TABLE: [u64; 32] = [
    0x3ff0000000000000,
    0x3fefd9b0d3158574,
    0x3fefb5586cf9890f,
    0x3fef9301d0125b51,
    0x3fef72b83c7d517b,
    0x3fef54873168b9aa,
    0x3fef387a6e756238,
    0x3fef1e9df51fdee1,
    0x3fef06fe0a31b715,
    0x3feef1a7373aa9cb,
    0x3feedea64c123422,
    0x3feece086061892d,
    0x3feebfdad5362a27,
    0x3feeb42b569d4f82,
    0x3feeab07dd485429,
    0x3feea47eb03a5585,
    0x3feea09e667f3bcd,
    0x3fee9f75e8ec5f74,
    0x3feea11473eb0187,
    0x3feea589994cce13,
    0x3feeace5422aa0db,
    0x3feeb737b0cdc5e5,
    0x3feec49182a3f090,
    0x3feed503b23e255d,
    0x3feee89f995ad3ad,
    0x3feeff76f2fb5e47,
    0x3fef199bdd85529c,
    0x3fef3720dcef9069,
    0x3fef5818dcfba487,
    0x3fef7c97337b9b5f,
    0x3fefa4afa2a490da,
    0x3fefd0765b6e4540,
];

/// `32 / ln 2` (`0x1.71547652b82fep+5`).
pub(crate) const INV_LN2_N: f64 = f64::from_bits(0x4047_1547_652b_82fe);
/// `1.5 · 2⁵²`: adding it rounds to an integer (ties to even), which its low bits then hold.
pub(crate) const SHIFT: f64 = f64::from_bits(0x4338_0000_0000_0000);
/// The cubic `2^(r/32) ≈ 1 + C2·r + C1·r² + C0·r³` (`0x1.c6af84b912394p-20`,
/// `0x1.ebfce50fac4f3p-13`, `0x1.62e42ff0c52d6p-6`).
pub(crate) const C0: f64 = f64::from_bits(0x3ebc_6af8_4b91_2394);
pub(crate) const C1: f64 = f64::from_bits(0x3f2e_bfce_50fa_c4f3);
pub(crate) const C2: f64 = f64::from_bits(0x3f96_2e42_ff0c_52d6);

/// The top 12 bits of `|x|` from which [`exp`] leaves the general path: `|x| ≥ 88`, infinities
/// and NaN.
pub(crate) const SPECIAL_TOP: u32 = 0x42b;

/// `eˣ` (see the module's doc).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    if (x.to_bits() >> 20) & 0x7ff >= SPECIAL_TOP {
        if x == f32::NEG_INFINITY {
            return 0.0;
        }
        if x.is_nan() || x == f32::INFINITY {
            return x + x;
        }
        // Beyond these the result overflows or rounds to zero; between them and ±88 the general
        // path holds (`0x1.62e42ep6`, `-0x1.9fe368p6`).
        if x > 88.722_83 {
            return f32::INFINITY;
        }
        if x < -103.972_08 {
            return 0.0;
        }
    }
    general(x)
}

/// [`exp`] for `x` in `[−103.97, 88.72]`.
#[inline(always)]
fn general(x: f32) -> f32 {
    let xd = f64::from(x);
    let z = INV_LN2_N * xd;
    let shifted = z + SHIFT;
    let ki = shifted.to_bits();
    let r = z - (shifted - SHIFT);
    let s = f64::from_bits(TABLE[(ki % 32) as usize].wrapping_add(ki << 47));
    let cubic = C0 * r + C1;
    let r2 = r * r;
    let linear = C2 * r + 1.0;
    ((cubic * r2 + linear) * s) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every 997th bit pattern (≈4.3 million inputs, both signs, every exponent) and the edges.
    fn inputs() -> impl Iterator<Item = f32> {
        let edges = [
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            1e-45,
            88.0,
            -88.0,
            88.722_83,
            88.722_84,
            -103.972_08,
            -103.972_07,
            -87.336_55,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            32.564_632,
            -63.099_46,
        ];
        (0..1u64 << 32)
            .step_by(997)
            .map(|b| f32::from_bits(b as u32))
            .chain(edges)
    }

    #[test]
    fn table_holds_two_to_the_i_over_32() {
        for (i, &t) in TABLE.iter().enumerate() {
            let v = f64::from_bits(t.wrapping_add((i as u64) << 47));
            assert_eq!(v, (i as f64 / 32.0).exp2(), "2^({i}/32)");
        }
        assert_eq!(INV_LN2_N, 32.0 / std::f64::consts::LN_2);
    }

    /// Within 0.502 ulp of `eˣ` in f64 (the algorithm's bound), special values as IEEE says.
    #[test]
    fn exp_is_within_half_an_ulp() {
        let mut worst = 0.0f64;
        for x in inputs() {
            let got = exp(x);
            let want = f64::from(x).exp();
            if x.is_nan() {
                assert!(got.is_nan());
                continue;
            }
            if want > f64::from(f32::MAX) * (1.0 + f64::EPSILON) {
                assert_eq!(got, f32::INFINITY, "exp({x:e})");
                continue;
            }
            // The spacing of f32 values around the result (subnormals included).
            let ulp = f64::from(f32::from_bits(got.to_bits() + 1) - got).max(1e-45);
            let err = (f64::from(got) - want).abs() / ulp;
            worst = worst.max(err);
            assert!(
                err <= 0.502,
                "exp({x:e}) = {got:e}, want {want:e}: {err} ulp"
            );
        }
        assert!(worst > 0.49, "the sweep reaches the bound ({worst})");
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(-104.0), 0.0);
    }

    /// The two inputs on which glibc's FMA variant gives one ulp more: here the separate
    /// multiply-adds' result (= glibc's SSE2 variant's).
    #[test]
    fn the_two_inputs_where_fused_multiply_adds_differ() {
        assert_eq!(exp(32.564_632).to_bits(), 0x56fc_9f1b);
        assert_eq!(exp(-63.099_46).to_bits(), 0x11fa_2992);
    }
}

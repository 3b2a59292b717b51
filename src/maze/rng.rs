//! MT19937 with NumPy's legacy semantics (`np.random.seed(s)`, `random_sample`, `uniform`).
//!
//! Each reference environment worker seeds NumPy's global generator with `seed + rank` and draws its
//! starts from it, so using the same generator per env makes our training starts the reference's
//! starts, and lets the evaluation start sets of Appendix B be regenerated exactly instead of trusted.
//! A reset costs three doubles, so MT19937's speed is irrelevant here.

const N: usize = 624;
const M: usize = 397;
const MATRIX_A: u32 = 0x9908_b0df;
const UPPER_MASK: u32 = 0x8000_0000;
const LOWER_MASK: u32 = 0x7fff_ffff;

/// Mersenne Twister, seeded like `numpy.random.seed(int)` (`init_genrand`).
#[derive(Clone)]
pub struct Mt19937 {
    state: Box<[u32; N]>,
    index: usize,
}

impl std::fmt::Debug for Mt19937 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mt19937")
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

impl Mt19937 {
    pub fn new(seed: u32) -> Self {
        let mut state = Box::new([0u32; N]);
        state[0] = seed;
        for i in 1..N {
            let prev = state[i - 1];
            state[i] = 1_812_433_253u32
                .wrapping_mul(prev ^ (prev >> 30))
                .wrapping_add(i as u32);
        }
        Mt19937 { state, index: N }
    }

    fn twist(&mut self) {
        let mt = &mut self.state;
        for i in 0..N {
            let y = (mt[i] & UPPER_MASK) | (mt[(i + 1) % N] & LOWER_MASK);
            let mut v = mt[(i + M) % N] ^ (y >> 1);
            if y & 1 != 0 {
                v ^= MATRIX_A;
            }
            mt[i] = v;
        }
        self.index = 0;
    }

    pub fn next_u32(&mut self) -> u32 {
        if self.index >= N {
            self.twist();
        }
        let mut y = self.state[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^= y >> 18;
        y
    }

    /// NumPy's `random_sample()`: a 53-bit double in `[0, 1)` from two 32-bit draws.
    pub fn random_sample(&mut self) -> f64 {
        let a = self.next_u32() >> 5;
        let b = self.next_u32() >> 6;
        (f64::from(a) * 67_108_864.0 + f64::from(b)) / 9_007_199_254_740_992.0
    }

    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        w.u32s(&self.state[..]);
        w.u64(self.index as u64);
    }

    pub fn load(r: &mut crate::snapshot::Reader) -> Result<Self, crate::snapshot::SnapshotError> {
        let words = r.u32s()?;
        let state: Box<[u32; N]> = words.into_boxed_slice().try_into().map_err(|_| {
            crate::snapshot::SnapshotError("MT19937 state has the wrong size".into())
        })?;
        let index = usize::try_from(r.u64()?).unwrap_or(usize::MAX).min(N);
        Ok(Mt19937 { state, index })
    }

    /// NumPy's legacy `uniform(low, high)` = `low + (high − low) · random_sample()`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.random_sample()
    }
}

/// xoshiro256++ seeded through SplitMix64: a small, fast, deterministic generator for everything that
/// need not replay NumPy (policy sampling, benchmarks, minibatch permutations).
#[derive(Debug, Clone)]
pub struct FastRng {
    s: [u64; 4],
}

impl FastRng {
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            x ^ (x >> 31)
        };
        FastRng {
            s: [next(), next(), next(), next()],
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        w.u64s(&self.s);
    }

    pub fn load(r: &mut crate::snapshot::Reader) -> Result<Self, crate::snapshot::SnapshotError> {
        let v = r.u64s()?;
        let s: [u64; 4] = v.try_into().map_err(|_| {
            crate::snapshot::SnapshotError("generator state has the wrong size".into())
        })?;
        Ok(FastRng { s })
    }

    /// Uniform in `[0, 1)` with 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in `[0, n)` (Lemire's multiply-shift; the bias is below 2⁻³² for small `n`).
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_reference_mt19937_output() {
        // First outputs of init_genrand(5489), the reference implementation's default seed.
        let mut r = Mt19937::new(5489);
        let first: Vec<u32> = (0..3).map(|_| r.next_u32()).collect();
        assert_eq!(first, vec![3_499_211_612, 581_869_302, 3_890_346_734]);
        let mut r = Mt19937::new(5489);
        let tenthousandth = (0..10_000).map(|_| r.next_u32()).last();
        assert_eq!(tenthousandth, Some(4_123_659_995));
    }

    #[test]
    fn fast_rng_is_deterministic_and_uniform() {
        let a: Vec<u64> = {
            let mut r = FastRng::new(7);
            (0..5).map(|_| r.next_u64()).collect()
        };
        let mut r = FastRng::new(7);
        assert_eq!(a, (0..5).map(|_| r.next_u64()).collect::<Vec<_>>());
        let mut counts = [0u32; 4];
        for _ in 0..40_000 {
            counts[r.below(4) as usize] += 1;
        }
        assert!(
            counts.iter().all(|&c| (9_500..10_500).contains(&c)),
            "{counts:?}"
        );
        let mean = (0..10_000).map(|_| r.next_f64()).sum::<f64>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.01);
    }

    #[test]
    fn numpy_seed_0_first_sample() {
        let mut r = Mt19937::new(0);
        assert!((r.random_sample() - 0.548_813_503_927_324_8).abs() < 1e-16);
    }

    #[test]
    fn numpy_seed_2_state_and_first_sample() {
        let r = Mt19937::new(2);
        assert_eq!(r.state[1], 3_624_866_507);
        let mut r = Mt19937::new(2);
        assert!((r.random_sample() - 0.435_994_902_142_003_8).abs() < 1e-16);
    }
}

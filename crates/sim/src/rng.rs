//! A small deterministic random number generator (`SplitMix64`).
//!
//! The generator is written out here rather than taken from `rand` so that a seed produces the
//! same house and the same episodes bit for bit whatever the dependency versions: `SplitMix64` (Steele, Lea and Flood,
//! "Fast splittable pseudorandom number generators", OOPSLA 2014) is ten lines of integer
//! arithmetic. Floats are drawn from the top 53 bits, and nothing here calls a transcendental
//! function, so the stream is identical on every IEEE-754 platform.

use rememnav_geometry::SPLITMIX64_GAMMA as GAMMA;
/// The golden-ratio increment of `SplitMix64`.
pub(crate) use rememnav_geometry::mix64;

#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Rng {
    state: u64,
}

impl Rng {
    /// A generator seeded with `seed`.
    pub(crate) const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// An independent stream for `(seed, stream)`, e.g. one per room, so that a change in one
    /// part of the generator does not shift the random numbers of the others.
    pub(crate) const fn stream(seed: u64, stream: u64) -> Self {
        Self::new(mix64(seed ^ mix64(stream.wrapping_add(GAMMA))))
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix64(self.state)
    }

    /// A uniform float in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// An approximately standard normal float: the sum of twelve uniforms minus six (the
    /// Irwin–Hall distribution of order 12).
    ///
    /// Its mean is exactly 0 and its variance exactly 1; its tails stop at ±6 and are slightly
    /// lighter than a Gaussian's, which is immaterial for sensor and actuation noise. It is used
    /// instead of Box–Muller because it needs only additions: `f64::ln` and `f64::cos` are not
    /// guaranteed to round the same on every platform, and this keeps the stream identical on
    /// every IEEE-754 platform, as the rest of this module is. It costs twelve draws.
    pub(crate) fn standard_normal(&mut self) -> f64 {
        (0..12).map(|_| self.unit()).sum::<f64>() - 6.0
    }

    /// A uniform float in `[lo, hi)` (`lo` when the range is empty).
    pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        if hi > lo { lo + (hi - lo) * self.unit() } else { lo }
    }

    /// A uniform integer in `0..n` (`0` when `n == 0`), without modulo bias (Lemire's method
    /// with rejection).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            return 0;
        }
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            if (m as u64) >= threshold {
                return (m >> 64) as u64;
            }
        }
    }

    /// A uniform integer in `lo..=hi` (`lo` when `hi < lo`).
    pub(crate) fn range_i32(&mut self, lo: i32, hi: i32) -> i32 {
        if hi <= lo {
            return lo;
        }
        let span = (i64::from(hi) - i64::from(lo) + 1) as u64;
        (i64::from(lo) + self.below(span) as i64) as i32
    }

    /// `true` with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// A uniformly chosen element (`None` for an empty slice).
    pub(crate) fn pick<'a, T>(&mut self, items: &'a [T]) -> Option<&'a T> {
        if items.is_empty() {
            return None;
        }
        items.get(self.below(items.len() as u64) as usize)
    }

    /// A uniformly chosen element of a non-empty constant table (its first element would be
    /// returned for an empty one, which the tables of this module never are).
    pub(crate) fn pick_copy<T: Copy>(&mut self, items: &[T], fallback: T) -> T {
        self.pick(items).copied().unwrap_or(fallback)
    }

    /// Shuffles in place (Fisher–Yates).
    pub(crate) fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i as u64 + 1) as usize;
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // The published `SplitMix64` sequence for seed 1234567 (Rosetta Code,
        // "Pseudo-random numbers/Splitmix64").
        let mut rng = Rng::new(1_234_567);
        assert_eq!(rng.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(rng.next_u64(), 3_203_168_211_198_807_973);
        assert_eq!(rng.next_u64(), 9_817_491_932_198_370_423);
    }

    #[test]
    fn ranges_stay_in_bounds_and_cover_them() {
        let mut rng = Rng::new(7);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            let v = rng.range_i32(-2, 2);
            assert!((-2..=2).contains(&v));
            seen[(v + 2) as usize] = true;
            let f = rng.uniform(1.5, 2.5);
            assert!((1.5..2.5).contains(&f));
            assert!(rng.below(3) < 3);
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(rng.range_i32(4, 4), 4);
        assert_eq!(rng.below(0), 0);
        assert!(rng.pick::<u8>(&[]).is_none());
    }

    #[test]
    fn standard_normal_has_mean_0_and_std_1() {
        let n = 100_000;
        let mut rng = Rng::new(11);
        let draws: Vec<f64> = (0..n).map(|_| rng.standard_normal()).collect();
        let mean = draws.iter().sum::<f64>() / f64::from(n);
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f64::from(n - 1);
        // Standard errors: 1/√n for the mean; √(2/n) for the variance is a Gaussian's, and the
        // Irwin–Hall variance's is slightly smaller, so 5 of them is a loose bound.
        let se = 1.0 / f64::from(n).sqrt();
        assert!(mean.abs() < 5.0 * se, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 2f64.sqrt() * se, "variance {var}");
        assert!(draws.iter().all(|x| x.abs() <= 6.0));
        // About 68.3 % of a standard normal lies within one σ.
        let within = draws.iter().filter(|x| x.abs() < 1.0).count() as f64 / f64::from(n);
        assert!((within - 0.6827).abs() < 0.01, "{within}");
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a = Rng::stream(42, 1).next_u64();
        assert_eq!(a, Rng::stream(42, 1).next_u64());
        assert_ne!(a, Rng::stream(42, 2).next_u64());
        assert_ne!(a, Rng::stream(43, 1).next_u64());
        let mut v: Vec<u32> = (0..10).collect();
        Rng::new(3).shuffle(&mut v);
        let mut sorted = v.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..10).collect::<Vec<_>>());
    }
}

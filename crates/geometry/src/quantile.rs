//! [`percentile`]: the one definition of a percentile in the workspace (the evaluation's latency
//! percentiles, every benchmark's median and p90/p95): the nearest rank, so that the value is
//! always one of the samples.

/// The `p`-th quantile (`p` in `[0, 1]`) of `sorted` (ascending) by nearest rank: the smallest
/// sample with at least a fraction `p` of the samples at or below it (`p = 0` gives the minimum,
/// `p = 1` the maximum); 0 for no samples. A `p` outside `[0, 1]` is clamped to it.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
    let rank = (p * sorted.len() as f64).ceil().max(1.0) as usize;
    sorted[rank.min(sorted.len()) - 1]
}

/// [`percentile_sorted`] of `samples`, which it sorts in place (total order: NaNs last).
pub fn percentile(samples: &mut [f64], p: f64) -> f64 {
    samples.sort_by(f64::total_cmp);
    percentile_sorted(samples, p)
}

#[cfg(test)]
mod tests {
    use super::{percentile, percentile_sorted};

    #[test]
    fn nearest_rank_by_hand() {
        let v = [15.0, 20.0, 35.0, 40.0, 50.0];
        // Ranks ⌈p·5⌉: 0.05 → 1, 0.3 → 2, 0.4 → 2, 0.5 → 3, 1.0 → 5.
        assert_eq!(percentile_sorted(&v, 0.05), 15.0);
        assert_eq!(percentile_sorted(&v, 0.3), 20.0);
        assert_eq!(percentile_sorted(&v, 0.4), 20.0);
        assert_eq!(percentile_sorted(&v, 0.5), 35.0);
        assert_eq!(percentile_sorted(&v, 1.0), 50.0);
        assert_eq!(percentile_sorted(&v, 0.0), 15.0);
        assert_eq!(percentile_sorted(&v, 7.0), 50.0);
        assert_eq!(percentile_sorted(&v, f64::NAN), 15.0);
        assert_eq!(percentile_sorted(&[], 0.5), 0.0);
        // Four samples: the median is the second (nearest rank never averages).
        assert_eq!(percentile(&mut [4.0, 1.0, 3.0, 2.0], 0.5), 2.0);
        assert_eq!(percentile(&mut [4.0, 1.0, 3.0, 2.0], 0.95), 4.0);
    }
}

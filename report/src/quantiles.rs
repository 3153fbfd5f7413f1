//! Distributions of a metric over a sweep's runs: median, 10th and 90th percentiles, maximum.

use serde::{Deserialize, Serialize};

/// Summary statistics of one metric over the runs that produced it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Number of values.
    pub n: usize,
    /// Smallest value (what matters for a clearance).
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 10th percentile.
    pub p10: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest value.
    pub max: f64,
}

impl Quantiles {
    /// The statistics of `values` (non-finite values dropped); `None` if none is left.
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self {
            n: v.len(),
            min: v[0],
            median: percentile(&v, 0.5),
            p10: percentile(&v, 0.1),
            p90: percentile(&v, 0.9),
            max: v[v.len() - 1],
        })
    }
}

/// The `p`-quantile of sorted, non-empty `v`, interpolated linearly between order statistics
/// (position `p (n - 1)`, Hyndman and Fan's type 7, the default of R and NumPy).
pub fn percentile(v: &[f64], p: f64) -> f64 {
    let h = p.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_hand_computed_values() {
        // 1..=11: type 7 gives p10 = 2, median = 6, p90 = 10.
        let v: Vec<f64> = (1..=11).rev().map(f64::from).collect();
        let q = Quantiles::of(&v).expect("values");
        assert_eq!((q.n, q.p10, q.median, q.p90, q.max), (11, 2.0, 6.0, 10.0, 11.0));
        assert_eq!(q.min, 1.0);
        // Four values: median halfway between the middle two, p90 at 2.7 of [0, 3].
        let q = Quantiles::of(&[4.0, 1.0, 3.0, 2.0, f64::NAN]).expect("values");
        assert_eq!(q.n, 4);
        assert_eq!(q.median, 2.5);
        assert!((q.p90 - 3.7).abs() < 1e-12);
        assert!(Quantiles::of(&[f64::NAN]).is_none());
    }
}

//! The statistics every stage shares: quantiles (linear interpolation
//! between order statistics, so the median of an even count is the mean of
//! the middle two), the middle element by selection (the measurement's
//! robust scales), and the Wilson score interval of a rate.

use std::cmp::Ordering;

/// The median of a slice (linear interpolation), or `None` if empty.
pub fn median(xs: &[f64]) -> Option<f64> {
    quantile(xs, 0.5)
}

/// The q-quantile (0–1, linear interpolation) of a slice, or `None` if empty.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    Some(if i + 1 < v.len() {
        v[i] * (1.0 - f) + v[i + 1] * f
    } else {
        v[i]
    })
}

/// Floats in IEEE total order (`f32::total_cmp`, `f64::total_cmp`).
pub trait TotalOrder: Copy {
    /// The total order of `self` and `other`.
    fn total(&self, other: &Self) -> Ordering;
}

impl TotalOrder for f32 {
    fn total(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

impl TotalOrder for f64 {
    fn total(&self, other: &Self) -> Ordering {
        self.total_cmp(other)
    }
}

/// The middle element of `x` (the upper of the middle two of an even
/// count), found by O(n) selection, which reorders `x`; `None` if empty.
/// The measurement's robust scales (median absolute deviations in its
/// inner loops) use it: a sort per call would cost more than the fit it
/// guards, and half a sample's step is far below such a scale's own noise.
/// Values written for users use [`median`].
pub fn middle<T: TotalOrder>(x: &mut [T]) -> Option<T> {
    if x.is_empty() {
        return None;
    }
    let mid = x.len() / 2;
    Some(*x.select_nth_unstable_by(mid, T::total).1)
}

/// The 97.5 % quantile of the standard normal: the two-sided 95 % `z`.
pub const Z_975: f64 = 1.959_963_984_540_054;

/// The 95 % Wilson score interval of `k` successes in `n` trials,
/// `(0, 1)` when `n = 0`.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p, z) = (n as f64, k as f64 / n as f64, Z_975);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::{median, middle, quantile};

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(quantile(&[0.0, 10.0], 0.9), Some(9.0));
        assert_eq!(middle(&mut [4.0f32, 1.0, 2.0, 3.0]), Some(3.0));
        assert_eq!(middle(&mut [3.0f64, 1.0, 2.0]), Some(2.0));
        assert_eq!(middle::<f64>(&mut []), None);
    }
}

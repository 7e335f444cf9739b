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

/// Values kept for their quantiles in bounded memory: each one exactly
/// up to [`Quantiles::EXACT`] of them (so the quantiles are [`quantile`]'s),
/// beyond that in a DDSketch (the `sketches-ddsketch` crate) of relative
/// accuracy [`Quantiles::ACCURACY`] and at most 8192 bins (64 kB; they span
/// values 3600 times apart, and only a quantile below the largest value
/// over 3600 loses that accuracy), so that a recording's per-window
/// summaries (the bead table's medians) stay flat in memory however many
/// windows it has. Non-finite values are not kept.
#[derive(Clone, Default)]
pub struct Quantiles {
    exact: Vec<f64>,
    sketch: Option<Box<sketches_ddsketch::DDSketch>>,
}

impl std::fmt::Debug for Quantiles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Quantiles")
            .field("len", &self.len())
            .field("sketched", &self.sketch.is_some())
            .finish()
    }
}

impl Quantiles {
    /// Values kept exactly, at most (8 bytes each: 32 kB, a sketch's size).
    pub const EXACT: usize = 4096;
    /// The sketch's relative accuracy past [`Quantiles::EXACT`] values: a
    /// median of |ω| off by at most 0.05 %, a tenth of a typical window's
    /// error on real frames (0.5 %, SpinDOE's against its turns).
    pub const ACCURACY: f64 = 5e-4;

    /// Adds `v` (a non-finite one is dropped).
    pub fn push(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        if let Some(s) = self.sketch.as_mut() {
            s.add(v);
            return;
        }
        self.exact.push(v);
        if self.exact.len() > Self::EXACT {
            let cfg = sketches_ddsketch::Config::new(Self::ACCURACY, 8192, 1e-9);
            let mut s = Box::new(sketches_ddsketch::DDSketch::new(cfg));
            for x in self.exact.drain(..) {
                s.add(x);
            }
            self.exact.shrink_to_fit();
            self.sketch = Some(s);
        }
    }

    /// Values added (finite ones).
    pub fn len(&self) -> usize {
        self.sketch.as_ref().map_or(self.exact.len(), |s| s.count())
    }

    /// Whether none was added.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The q-quantile (0–1): [`quantile`]'s up to [`Quantiles::EXACT`]
    /// values, the sketch's beyond; `None` if empty.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        match &self.sketch {
            Some(s) => s.quantile(q.clamp(0.0, 1.0)).ok().flatten(),
            None => quantile(&self.exact, q),
        }
    }

    /// The median (see [`Quantiles::quantile`]).
    pub fn median(&self) -> Option<f64> {
        self.quantile(0.5)
    }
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

/// The 99.5 % quantile of the standard normal: the two-sided 99 % `z`.
pub const Z_995: f64 = 2.575_829_303_548_901;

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
    use super::{Quantiles, median, middle, quantile};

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

    /// Exact up to `EXACT` values (the slice's quantiles, bit for bit),
    /// within the sketch's relative accuracy past them, on 100 000 values
    /// spread over a decade.
    #[test]
    fn quantiles_stay_exact_then_within_the_sketch_accuracy() {
        let value = |i: usize| 10f64.powf(((i * 7919) % 100_000) as f64 / 100_000.0) * 50.0;
        let mut q = Quantiles::default();
        let mut all = Vec::new();
        for i in 0..Quantiles::EXACT {
            q.push(value(i));
            all.push(value(i));
        }
        q.push(f64::NAN);
        assert_eq!(q.len(), Quantiles::EXACT);
        assert_eq!(q.median(), median(&all));
        assert_eq!(q.quantile(0.25), quantile(&all, 0.25));
        for i in Quantiles::EXACT..100_000 {
            q.push(value(i));
            all.push(value(i));
        }
        assert_eq!(q.len(), 100_000);
        for p in [0.25, 0.5, 0.75] {
            let (got, want) = (q.quantile(p).unwrap(), quantile(&all, p).unwrap());
            // Twice the accuracy: the sketch's bin, and the rank between
            // neighbours 0.0005 % apart here.
            assert!(
                (got / want - 1.0).abs() < 2.0 * Quantiles::ACCURACY,
                "{p}: {got} {want}"
            );
        }
        assert_eq!(Quantiles::default().median(), None);
    }
}

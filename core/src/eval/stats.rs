//! Summary statistics of per-trajectory values: the thesis' box plots (median line, box
//! from the first to the third quartile, whiskers at the furthest values within 1.5·IQR,
//! the rest outliers) and plain means.

/// The `p`-quantile (`0 ≤ p ≤ 1`) of `sorted` (ascending, finite), linear interpolation
/// between closest ranks — numpy's and matplotlib's default, so our boxes match the ones
/// plotted with those tools. `None` for an empty slice.
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = p.clamp(0.0, 1.0) * (n - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Median of `values` (any order; non-finite values are left out). `None` if none is left.
pub fn median(values: &[f64]) -> Option<f64> {
    quantile(&sorted_finite(values), 0.5)
}

/// Arithmetic mean of the finite values. `None` if there are none.
pub fn mean(values: &[f64]) -> Option<f64> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The finite values, ascending.
pub fn sorted_finite(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// One box of a box plot (thesis §4.2.1: "the whiskers … extend 1.5 times the
/// interquartile range to both sides or to the minimum or maximum value if the data points
/// do not extend that far; values outside are outliers, marked with an x").
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    /// Finite values summarised.
    pub n: usize,
    pub median: f64,
    /// First and third quartile (the box).
    pub q1: f64,
    pub q3: f64,
    /// Whisker ends: the smallest / largest value within `[q1 − 1.5 IQR, q3 + 1.5 IQR]`.
    pub whisker_low: f64,
    pub whisker_high: f64,
    /// Values outside the whiskers, ascending.
    pub outliers: Vec<f64>,
    pub min: f64,
    pub max: f64,
}

impl BoxStats {
    /// Box statistics of the finite values of `values`; `None` if there are none.
    pub fn of(values: &[f64]) -> Option<BoxStats> {
        let v = sorted_finite(values);
        let (q1, median, q3) = (quantile(&v, 0.25)?, quantile(&v, 0.5)?, quantile(&v, 0.75)?);
        let iqr = q3 - q1;
        let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
        let inside = || v.iter().copied().filter(|&x| x >= lo_fence && x <= hi_fence);
        // The box itself always lies inside the fences, so `inside` is never empty.
        let whisker_low = inside().next().unwrap_or(q1);
        let whisker_high = inside().next_back().unwrap_or(q3);
        let outliers = v.iter().copied().filter(|&x| x < lo_fence || x > hi_fence).collect();
        Some(BoxStats {
            n: v.len(),
            median,
            q1,
            q3,
            whisker_low,
            whisker_high,
            outliers,
            min: v[0],
            max: v[v.len() - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_linearly_like_numpy() {
        // numpy.quantile([1, 2, 3, 4], [0.25, 0.5, 0.75]) = [1.75, 2.5, 3.25]
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.25), Some(1.75));
        assert_eq!(quantile(&v, 0.5), Some(2.5));
        assert_eq!(quantile(&v, 0.75), Some(3.25));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(4.0));
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(median(&[3.0, f64::NAN, 1.0, 2.0]), Some(2.0));
        assert_eq!(mean(&[1.0, 2.0, f64::INFINITY, 6.0]), Some(3.0));
    }

    #[test]
    fn box_whiskers_stop_at_the_last_value_inside_the_fences() {
        // 1..=9 and 30: q1 = 3.25, q3 = 7.75, IQR = 4.5, fences −3.5 and 14.5.
        let mut v: Vec<f64> = (1..=9).map(f64::from).collect();
        v.push(30.0);
        let b = BoxStats::of(&v).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (3.25, 5.5, 7.75));
        assert_eq!((b.whisker_low, b.whisker_high), (1.0, 9.0));
        assert_eq!(b.outliers, vec![30.0]);
        assert_eq!((b.n, b.min, b.max), (10, 1.0, 30.0));
        // No spread: everything is the box, nothing is an outlier.
        let b = BoxStats::of(&[2.0; 5]).unwrap();
        assert_eq!((b.q1, b.q3, b.whisker_low, b.whisker_high), (2.0, 2.0, 2.0, 2.0));
        assert!(b.outliers.is_empty());
        assert!(BoxStats::of(&[f64::NAN]).is_none());
    }
}

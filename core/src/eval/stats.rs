//! Summary statistics of per-trajectory values: the thesis' box plots (median line, box
//! from the first to the third quartile, whiskers at the furthest values within 1.5·IQR,
//! the rest outliers), plain means, and the Wilson score interval of a rate.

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

/// The standard normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Wilson's score interval of a binomial proportion (Wilson 1927; "method 3" of Newcombe
/// 1998): `successes` of `n`, `z` the normal quantile (95 %: [`Z95`]). Unlike the
/// normal-approximation interval it stays inside [0, 1] and does not collapse to a point
/// at 0 or `n` successes, which the small test sets of a study often give. `[0, 1]` for
/// `n = 0` (nothing measured).
pub fn wilson_interval(successes: usize, n: usize, z: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (successes.min(n) as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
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

    #[test]
    fn wilson_intervals_match_the_published_ones() {
        // Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score), 95 %.
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let [l, h] = wilson_interval(k, n, Z95);
            assert!((l - lo).abs() < 5e-5 && (h - hi).abs() < 5e-5, "{k}/{n}: [{l}, {h}]");
        }
        // Closed forms at the ends: 0 of n gives [0, z²/(n+z²)], n of n its mirror; half
        // the trials succeeding gives an interval symmetric about 1/2.
        let z2 = Z95 * Z95;
        let [l, h] = wilson_interval(0, 10, Z95);
        assert!(l.abs() < 1e-12 && (h - z2 / (10.0 + z2)).abs() < 1e-12, "[{l}, {h}]");
        let [l, h] = wilson_interval(10, 10, Z95);
        assert!((l - 10.0 / (10.0 + z2)).abs() < 1e-12 && (h - 1.0).abs() < 1e-12, "[{l}, {h}]");
        let [l, h] = wilson_interval(5, 10, Z95);
        assert!((l + h - 1.0).abs() < 1e-12 && (l - 0.2366).abs() < 5e-5, "[{l}, {h}]");
        assert_eq!(wilson_interval(0, 0, Z95), [0.0, 1.0]);
    }
}

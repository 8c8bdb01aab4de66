//! Standardisation of network inputs and outputs: `z = (x − mean) / std` per column, with
//! statistics taken from the training split and stored with the weights.

/// Per-column mean and standard deviation of a row-major table.
#[derive(Clone, Debug, PartialEq)]
pub struct Standardizer {
    mean: Vec<f32>,
    std: Vec<f32>,
    inv_std: Vec<f32>,
}

/// Why a mean/std pair cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StandardizerError {
    #[error("mean has {mean} entries but std has {std}")]
    LengthMismatch { mean: usize, std: usize },
    #[error("mean[{index}] = {value} is not finite")]
    MeanNotFinite { index: usize, value: f32 },
    #[error("std[{index}] = {value} is not a positive finite number")]
    StdNotPositive { index: usize, value: f32 },
}

impl Standardizer {
    /// A column whose standard deviation is below this fraction of `max(|mean|, 1)` is
    /// taken as constant and gets std 1: it is then only shifted, never blown up by a
    /// division by (almost) zero. Constant columns are common, e.g. the wall height in a
    /// data set of one wall.
    pub const CONSTANT_COLUMN_TOLERANCE: f64 = 1e-6;

    /// Statistics of the rows `rows` of the row-major table `data` with `cols` columns
    /// (population std, accumulated in f64).
    pub fn fit(data: &[f32], cols: usize, rows: &[usize]) -> Self {
        let mut mean = vec![0.0f64; cols];
        let mut sq = vec![0.0f64; cols];
        for &r in rows {
            for (m, &x) in mean.iter_mut().zip(&data[r * cols..(r + 1) * cols]) {
                *m += f64::from(x);
            }
        }
        let n = rows.len().max(1) as f64;
        mean.iter_mut().for_each(|m| *m /= n);
        for &r in rows {
            for ((s, &m), &x) in sq.iter_mut().zip(&mean).zip(&data[r * cols..(r + 1) * cols]) {
                let d = f64::from(x) - m;
                *s += d * d;
            }
        }
        let std: Vec<f32> = sq
            .iter()
            .zip(&mean)
            .map(|(&s, &m)| {
                let sd = (s / n).sqrt();
                if sd < Self::CONSTANT_COLUMN_TOLERANCE * m.abs().max(1.0) { 1.0 } else { sd as f32 }
            })
            .collect();
        let mean: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
        Self::new(mean, std).expect("statistics of finite data are valid")
    }

    /// From stored statistics; every mean finite, every std positive and finite.
    pub fn new(mean: Vec<f32>, std: Vec<f32>) -> Result<Self, StandardizerError> {
        if mean.len() != std.len() {
            return Err(StandardizerError::LengthMismatch { mean: mean.len(), std: std.len() });
        }
        if let Some((index, &value)) = mean.iter().enumerate().find(|(_, m)| !m.is_finite()) {
            return Err(StandardizerError::MeanNotFinite { index, value });
        }
        if let Some((index, &value)) = std.iter().enumerate().find(|(_, s)| !(s.is_finite() && **s > 0.0)) {
            return Err(StandardizerError::StdNotPositive { index, value });
        }
        let inv_std = std.iter().map(|s| 1.0 / s).collect();
        Ok(Standardizer { mean, std, inv_std })
    }

    /// Number of columns.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// `out = (x − mean) / std` for one row.
    #[inline]
    pub fn standardize(&self, x: &[f32], out: &mut [f32]) {
        for (((o, &x), &m), &s) in out.iter_mut().zip(x).zip(&self.mean).zip(&self.inv_std) {
            *o = (x - m) * s;
        }
    }

    /// `out = z · std + mean` for one row.
    #[inline]
    pub fn unstandardize(&self, z: &[f32], out: &mut [f32]) {
        for (((o, &z), &m), &s) in out.iter_mut().zip(z).zip(&self.mean).zip(&self.std) {
            *o = z * s + m;
        }
    }

    /// Standardise every row of a row-major table in place.
    pub fn standardize_rows(&self, data: &mut [f32]) {
        for row in data.chunks_exact_mut(self.len()) {
            for ((x, &m), &s) in row.iter_mut().zip(&self.mean).zip(&self.inv_std) {
                *x = (*x - m) * s;
            }
        }
    }
}

//! The seeded train/validation split: by rows, or by whole groups of rows (trajectories,
//! tree layouts).

use super::{STREAM_SPLIT, TrainConfig, TrainError, rng};
use crate::learning::samples::{Samples, Split};
use rand::seq::SliceRandom;

/// The validation rows and the training rows of `data` under `config`'s split.
///
/// Rows: a seeded shuffle of the rows, the first `round(fraction · n)` for validation.
/// Groups: the same shuffle of the groups (numbered in order of first appearance), the
/// first `round(fraction · groups)` for validation, each group's rows in row order. With
/// one row per group the two give the same rows in the same order (a via-point data set:
/// one row per trajectory).
pub fn split_rows(data: Samples<'_>, config: &TrainConfig) -> Result<(Vec<usize>, Vec<usize>), TrainError> {
    let n = data.len();
    let frac = config.validation_fraction;
    // How many of `units` go to validation: at least one, and not all.
    let n_val_of = |units: usize, what: &str| {
        let n_val = (units as f64 * frac).round() as usize;
        if (0.0..1.0).contains(&frac) && n_val > 0 && n_val < units {
            Ok(n_val)
        } else {
            Err(TrainError::BadConfig(format!(
                "{units} {what} cannot be split {:.0}/{:.0} into non-empty training and validation sets",
                100.0 * (1.0 - frac),
                100.0 * frac
            )))
        }
    };
    let mut split_rng = rng(config.seed, STREAM_SPLIT);
    if config.split == Split::Rows {
        let n_val = n_val_of(n, "samples")?;
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut split_rng);
        let train = order.split_off(n_val);
        return Ok((order, train));
    }
    let groups = data.groups().ok_or_else(|| {
        TrainError::BadConfig(format!(
            "a split by {} needs the group of every sample (Samples::with_groups)",
            config.split.name()
        ))
    })?;
    let mut index = std::collections::HashMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (r, g) in groups.iter().enumerate() {
        let k = *index.entry(*g).or_insert_with(|| {
            members.push(Vec::new());
            members.len() - 1
        });
        members[k].push(r);
    }
    let n_groups = members.len();
    let n_val = n_val_of(n_groups, config.split.name())?;
    let mut order: Vec<usize> = (0..n_groups).collect();
    order.shuffle(&mut split_rng);
    let rows = |gs: &[usize]| gs.iter().flat_map(|&g| members[g].iter().copied()).collect::<Vec<_>>();
    Ok((rows(&order[..n_val]), rows(&order[n_val..])))
}

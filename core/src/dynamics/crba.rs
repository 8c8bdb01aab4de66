//! Composite Rigid Body Algorithm for the mass matrix (Featherstone Table 6.2, body frames).

use super::rnea::rnea_after_fk;
use super::{
    MassMatrix, check_data, first_non_actuated_body, lift_inertia, motion_subspace, multiplier,
    parent_placement,
};
use crate::kinematics::forward_kinematics;
use crate::model::{Data, JointVector, Model, NON_ACTUATED};
use crate::spatial::Real;
use nalgebra::Matrix2;

/// Mass matrix `D(q)` (7×7, natural order; kg m² for rotations, kg for q4, kg m mixed) by
/// the Composite Rigid Body Algorithm.
///
/// `q` in rad (m for q4). The mimic stage is folded in by accumulation, which is exactly
/// `D₇ = Gᵀ D₈ G`. Symmetric and positive definite. Runs forward kinematics into `data`;
/// allocates nothing.
pub fn crba<T: Real>(model: &Model, data: &mut Data<T>, q: &JointVector<T>) -> MassMatrix<T> {
    forward_kinematics(model, data, q);
    crba_after_fk(model, data)
}

/// `D(q)` and the bias `C(q, q̇) q̇ + g(q)` together, sharing one forward-kinematics pass
/// (units as in [`crba`] and [`bias`](super::bias)).
pub fn mass_matrix_and_bias<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &JointVector<T>,
    qd: &JointVector<T>,
) -> (MassMatrix<T>, JointVector<T>) {
    forward_kinematics(model, data, q);
    let d = crba_after_fk(model, data);
    let h = rnea_after_fk(model, data, Some(qd), None, true);
    (d, h)
}

/// CRBA on placements already in `data`. Uses `data.composite` and `data.force` as scratch.
pub fn crba_after_fk<T: Real>(model: &Model, data: &mut Data<T>) -> MassMatrix<T> {
    check_data(model, data);
    let n = model.bodies.len();
    for (i, body) in model.bodies.iter().enumerate() {
        data.composite[i] = lift_inertia(&body.inertia);
    }
    // Composite inertias, leaves first: bodies are in topological order, so every child
    // (higher index) is already complete when it is added to its parent.
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let moved = data.composite[i].transformed(parent_placement(data, i));
            data.composite[p] = data.composite[p].added(&moved);
        }
    }

    let mut d = MassMatrix::<T>::zeros();
    for (i, body) in model.bodies.iter().enumerate() {
        let mi = multiplier::<T>(body);
        // F = Ic_i S_i: the force that accelerating joint i at unit rate takes from the
        // whole subtree of i, carried up the chain to each ancestor joint j.
        let mut f = data.composite[i].mul_motion(&motion_subspace(body));
        d[(body.coord, body.coord)] += motion_subspace::<T>(body).dot(&f) * mi * mi;
        let mut j = i;
        while let Some(p) = model.bodies[j].parent {
            f = parent_placement(data, j).act_force(&f);
            j = p;
            let bj = &model.bodies[j];
            let dij = motion_subspace::<T>(bj).dot(&f) * mi * multiplier::<T>(bj);
            // Both (i, j) and (j, i) of D₈ land in D₇; for the two telescope stages that
            // is the same entry twice, as Gᵀ D₈ G demands.
            d[(body.coord, bj.coord)] += dij;
            d[(bj.coord, body.coord)] += dij;
        }
    }
    d
}

/// The block `D_na` (rows and columns q5, q6) of the mass matrix, on placements already in
/// `data`, without the rest of the CRBA: only the composite inertias of the bodies from the
/// first non-actuated one on are needed, because a body's descendants all come after it in
/// the topological order. Uses `data.composite` as scratch. kg m².
pub(crate) fn non_actuated_block_after_fk<T: Real>(model: &Model, data: &mut Data<T>) -> Matrix2<T> {
    check_data(model, data);
    let is_na = |coord: usize| NON_ACTUATED.contains(&coord);
    let n = model.bodies.len();
    let Some(first) = first_non_actuated_body(model) else {
        return Matrix2::zeros();
    };
    for i in first..n {
        data.composite[i] = lift_inertia(&model.bodies[i].inertia);
    }
    for i in (first + 1..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let moved = data.composite[i].transformed(parent_placement(data, i));
            data.composite[p] = data.composite[p].added(&moved);
        }
    }
    let slot = |coord: usize| if coord == NON_ACTUATED[0] { 0 } else { 1 };
    let mut d = Matrix2::<T>::zeros();
    for (i, body) in model.bodies.iter().enumerate().skip(first) {
        if !is_na(body.coord) {
            continue;
        }
        let mi = multiplier::<T>(body);
        let mut f = data.composite[i].mul_motion(&motion_subspace(body));
        d[(slot(body.coord), slot(body.coord))] += motion_subspace::<T>(body).dot(&f) * mi * mi;
        let mut j = i;
        while let Some(p) = model.bodies[j].parent.filter(|&p| p >= first) {
            f = parent_placement(data, j).act_force(&f);
            j = p;
            let bj = &model.bodies[j];
            if is_na(bj.coord) {
                let dij = motion_subspace::<T>(bj).dot(&f) * mi * multiplier::<T>(bj);
                d[(slot(body.coord), slot(bj.coord))] += dij;
                d[(slot(bj.coord), slot(body.coord))] += dij;
            }
        }
    }
    d
}

/// The rows q5, q6 of the mass matrix (`2 × 7`, columns in natural order), on placements
/// already in `data`, bit for bit those of [`crba_after_fk`]: only the composite inertias
/// of the grapple's subtree are formed, and only the pairs (body, ancestor) that touch a
/// non-actuated coordinate are carried up the chain, in the order of the full algorithm (no
/// body before the first non-actuated one, nor any of its ancestors, has a non-actuated
/// coordinate). Uses `data.composite` as scratch.
pub fn non_actuated_rows_after_fk(model: &Model, data: &mut Data) -> nalgebra::SMatrix<f64, 2, 7> {
    check_data(model, data);
    let mut d = nalgebra::SMatrix::<f64, 2, 7>::zeros();
    let n = model.bodies.len();
    let Some(first) = first_non_actuated_body(model) else {
        return d;
    };
    let slot = |coord: usize| NON_ACTUATED.iter().position(|&c| c == coord);
    for i in first..n {
        data.composite[i] = lift_inertia(&model.bodies[i].inertia);
    }
    for i in (first + 1..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let moved = data.composite[i].transformed(parent_placement(data, i));
            data.composite[p] = data.composite[p].added(&moved);
        }
    }
    for (i, body) in model.bodies.iter().enumerate().skip(first) {
        let mi = multiplier::<f64>(body);
        let si = slot(body.coord);
        let mut f = data.composite[i].mul_motion(&motion_subspace(body));
        if let Some(r) = si {
            d[(r, body.coord)] += motion_subspace::<f64>(body).dot(&f) * mi * mi;
        }
        let mut j = i;
        while let Some(p) = model.bodies[j].parent {
            f = parent_placement(data, j).act_force(&f);
            j = p;
            let bj = &model.bodies[j];
            let sj = slot(bj.coord);
            if si.is_none() && sj.is_none() {
                continue;
            }
            let dij = motion_subspace::<f64>(bj).dot(&f) * mi * multiplier::<f64>(bj);
            if let Some(r) = si {
                d[(r, bj.coord)] += dij;
            }
            if let Some(r) = sj {
                d[(r, body.coord)] += dij;
            }
        }
    }
    d
}

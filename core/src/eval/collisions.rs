//! Collision severity of a trajectory, checked densely: whether it collides, how deep the
//! deepest penetration is (thesis Figs. 4.19 and 4.24: the gripper in the wall) and how
//! large the largest overlap volume of a crane body with an obstacle is (Fig. 4.37: a
//! grapple inside a tree).

use crate::collision::{CollisionChecker, DEFAULT_OVERLAP_DEPTH, PairDistance};
use crate::model::{Data, Model};
use crate::planners::Trajectory;
use crate::planners::validation::MIN_VALIDATION_POINTS;
use crate::scene::ObstacleKind;

/// Octree depth of the first, coarse overlap estimate at every colliding point; the
/// largest is then recomputed at [`DEFAULT_OVERLAP_DEPTH`].
const COARSE_OVERLAP_DEPTH: u32 = 3;

/// Collision severity of one trajectory (world frame, metres).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollisionSummary {
    /// Points checked (evenly in time, at least [`MIN_VALIDATION_POINTS`] and every sample).
    pub points: usize,
    /// Some crane body touches or penetrates an obstacle at some checked point.
    pub collided: bool,
    /// Time of the first colliding point, s.
    pub first_collision_s: Option<f64>,
    /// Deepest penetration over all pairs and points, m (0 when free or only touching).
    pub depth: f64,
    /// Name of the obstacle of the deepest penetration.
    pub depth_obstacle: Option<String>,
    /// Deepest penetration into the wall (any crane body), m; 0 when it is not hit.
    pub wall_depth: f64,
    /// Largest overlap volume of one crane body with one obstacle over the points, m³
    /// (midpoint estimate at [`DEFAULT_OVERLAP_DEPTH`]).
    pub overlap_volume: f64,
    /// Rigorous bound of `|overlap_volume − true volume|`, m³.
    pub overlap_error_bound: f64,
    /// Name of the obstacle of the largest overlap.
    pub overlap_obstacle: Option<String>,
}

/// [`CollisionSummary`] of `traj` against the scene of `checker`, at
/// `max(MIN_VALIDATION_POINTS, samples)` points evenly in time (the points of
/// [`crate::planners::validation::validate`]; a test holds the two to the same verdict).
/// Free points cost one boolean query; distances and overlap volumes are computed only
/// where something collides.
pub fn collision_summary(
    model: &Model,
    checker: &mut CollisionChecker,
    traj: &Trajectory,
) -> CollisionSummary {
    let mut data = Data::new(model);
    let n = MIN_VALIDATION_POINTS.max(traj.len());
    let duration = traj.duration();
    let mut s = CollisionSummary {
        points: n,
        collided: false,
        first_collision_s: None,
        depth: 0.0,
        depth_obstacle: None,
        wall_depth: 0.0,
        overlap_volume: 0.0,
        overlap_error_bound: 0.0,
        overlap_obstacle: None,
    };
    if traj.is_empty() {
        s.points = 0;
        return s;
    }
    let mut pairs: Vec<PairDistance> = Vec::new();
    // (coarse estimate, time, body, obstacle) of the largest overlap seen.
    let mut best: Option<(f64, f64, usize, usize)> = None;
    for i in 0..n {
        let t = if n > 1 { duration * i as f64 / (n - 1) as f64 } else { 0.0 };
        let (q, _) = traj.sample(t);
        if checker.collision_free(model, &mut data, &q) {
            continue;
        }
        s.collided = true;
        s.first_collision_s.get_or_insert(t);
        checker.signed_distances_into(model, &mut data, &q, &mut pairs);
        for p in pairs.iter().filter(|p| p.distance < 0.0) {
            let depth = -p.distance;
            let obstacle = &checker.obstacles()[p.obstacle];
            if depth > s.depth {
                s.depth = depth;
                s.depth_obstacle = Some(obstacle.name.clone());
            }
            if obstacle.kind == ObstacleKind::Wall {
                s.wall_depth = s.wall_depth.max(depth);
            }
            let v = checker.overlap_volume(p.body, p.obstacle, COARSE_OVERLAP_DEPTH).estimate;
            if best.is_none_or(|b| v > b.0) {
                best = Some((v, t, p.body, p.obstacle));
            }
        }
    }
    if let Some((_, t, body, obstacle)) = best {
        let (q, _) = traj.sample(t);
        checker.update(model, &mut data, &q);
        let v = checker.overlap_volume(body, obstacle, DEFAULT_OVERLAP_DEPTH);
        s.overlap_volume = v.estimate;
        s.overlap_error_bound = v.error_bound();
        s.overlap_obstacle = Some(checker.obstacles()[obstacle].name.clone());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::solve_gripper_position;
    use crate::model::JointVector;
    use crate::planners::validation::validate;
    use crate::scene::{Obstacles, Scene};
    use nalgebra::Vector3;

    fn still(q: JointVector, samples: usize) -> Trajectory {
        Trajectory { dt: 0.1, q: vec![q; samples], qd: vec![JointVector::zeros(); samples], u: None }
    }

    fn grapple_index(checker: &CollisionChecker) -> usize {
        checker.crane_bodies().iter().position(|b| b.name.contains("grapple")).expect("a grapple body")
    }

    #[test]
    fn a_grapple_resting_5cm_deep_in_the_wall_top() {
        let model = Model::default_crane();
        let ik = solve_gripper_position(&model, &Vector3::new(2.75, 3.2, 2.6), 0.0, None).unwrap();
        // The grapple's lowest point at this pose, then a wall whose top is 5 cm above it.
        let mut probe = CollisionChecker::new(&model, &Scene::truck_only());
        probe.update(&model, &mut Data::new(&model), &ik.q);
        let bottom = probe.body_aabb(grapple_index(&probe)).0.z;
        let scene = Scene::new(&Obstacles::Wall { height: bottom + 0.05 });
        let mut checker = CollisionChecker::new(&model, &scene);
        let s = collision_summary(&model, &mut checker, &still(ik.q, 3));
        assert!(s.collided && s.first_collision_s == Some(0.0), "{s:?}");
        assert_eq!(s.depth_obstacle.as_deref(), Some("wall"));
        // The grapple hangs ≤ 1.1° off plumb, so its lowest corner may lie beside the wall's
        // 0.3 m top: the depth is 5 cm less at most the tilt's drop over the box (< 1 cm).
        assert!(s.wall_depth <= 0.05 + 1e-9 && s.wall_depth > 0.04, "{s:?}");
        assert_eq!(s.depth, s.wall_depth);
        // Same verdict and depth as the planners' dense validation.
        let v = validate(&model, &mut checker, &still(ik.q, 3), &ik.qa);
        assert!(!v.collision_free && (v.min_clearance + s.depth).abs() < 1e-12, "{v:?}");

        // Lower the wall 10 cm below the grapple: free, nothing measured.
        let scene = Scene::new(&Obstacles::Wall { height: bottom - 0.1 });
        let mut checker = CollisionChecker::new(&model, &scene);
        let s = collision_summary(&model, &mut checker, &still(ik.q, 3));
        assert!(!s.collided && s.depth == 0.0 && s.overlap_volume == 0.0 && s.overlap_obstacle.is_none());
    }

    #[test]
    fn a_grapple_inside_a_tree_overlaps_by_its_own_volume() {
        let model = Model::default_crane();
        let ik = solve_gripper_position(&model, &Vector3::new(3.0, 5.0, 1.5), 0.0, None).unwrap();
        let mut probe = CollisionChecker::new(&model, &Scene::truck_only());
        let mut data = Data::new(&model);
        probe.update(&model, &mut data, &ik.q);
        let (lo, hi) = probe.body_aabb(grapple_index(&probe));
        let c = (lo + hi) * 0.5;
        // A 0.5 m tree centred under the grapple; the second tree far away.
        let scene = Scene::new(&Obstacles::Trees { positions: vec![[c.x, c.y], [-0.5, 6.5]] });
        let mut checker = CollisionChecker::new(&model, &scene);
        // Move in from a free pose 2 m away along y: the collision starts part-way.
        let far = solve_gripper_position(&model, &Vector3::new(3.0, 7.0, 1.5), 0.0, None).unwrap();
        let (q0, q1) = (far.q, ik.q);
        let samples = 11;
        let q: Vec<JointVector> = (0..samples).map(|k| q0 + (q1 - q0) * (k as f64 / 10.0)).collect();
        let qd = vec![(q1 - q0) / 1.0; samples];
        let traj = Trajectory { dt: 0.1, q, qd, u: None };
        let s = collision_summary(&model, &mut checker, &traj);
        assert!(s.collided, "{s:?}");
        let t0 = s.first_collision_s.unwrap();
        assert!(t0 > 0.0 && t0 < 1.0, "{s:?}");
        // 0.7 × 0.6 × 0.9 m = 0.378 m³, the whole grapple (thesis: 0.38 m³).
        let grapple = 0.7 * 0.6 * 0.9;
        assert!(s.overlap_volume <= grapple + s.overlap_error_bound + 1e-12, "{s:?}");
        assert!(s.overlap_volume >= grapple - s.overlap_error_bound - 1e-12, "{s:?}");
        assert!(s.overlap_error_bound < 0.05 * grapple, "{s:?}");
        assert_eq!(s.overlap_obstacle.as_deref(), Some("tree1"));
        assert_eq!(s.wall_depth, 0.0);
    }
}

//! Collision queries against independent truths: analytic distances of axis-aligned
//! cases, parry's plain GJK/EPA, central finite differences for the gradients, exact
//! volumes for the overlap estimate, and the scene facts of SPEC §2 (start configuration
//! free, obvious collisions detected).

use craneplan::collision::{
    CollisionChecker, CollisionOptions, DEFAULT_OVERLAP_DEPTH, PairDistance, shape_overlap_volume,
    shape_signed_distance,
};
use craneplan::kinematics::{forward_kinematics, frame_placement, gripper_position};
use craneplan::model::{Data, JointVector, Limits, Model, assemble};
use craneplan::scene::{
    self, Obstacle, ObstacleKind, ObstacleShape, Scenario, Scene, TREE_AREA_X, TREE_AREA_Y,
    WALL_TRAINING_HEIGHTS,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Grapple box volume, 0.6 × 0.7 × 0.9 m.
const GRAPPLE_VOLUME: f64 = 0.378;

/// Random configuration inside the limits; grapple hanging plumb, or swinging by up to
/// ±0.6 rad about both pendulum axes.
fn random_q(model: &Model, rng: &mut ChaCha8Rng, swing: bool) -> JointVector {
    let l = &model.limits;
    let qa = l.sample_actuated(rng);
    let mut q = assemble(&qa, Limits::q5_hanging(qa[1], qa[2]), FRAC_PI_2);
    if swing {
        q[4] += rng.random_range(-0.6..0.6);
        q[5] += rng.random_range(-0.6..0.6);
    }
    q
}

/// Plumb-hanging configuration from actuated values.
fn plumb(qa: [f64; 5]) -> JointVector {
    JointVector::from_column_slice(&[
        qa[0],
        qa[1],
        qa[2],
        qa[3],
        Limits::q5_hanging(qa[1], qa[2]),
        FRAC_PI_2,
        qa[4],
    ])
}

fn body_id(c: &CollisionChecker, name: &str) -> usize {
    c.crane_bodies().iter().position(|b| b.name == name).expect("crane body")
}

fn pair(d: &[PairDistance], body: usize, obstacle: usize) -> &PairDistance {
    d.iter().find(|p| p.body == body && p.obstacle == obstacle).expect("pair")
}

fn boxed(name: &str, center: [f64; 3], half: [f64; 3]) -> Obstacle {
    Obstacle {
        name: name.into(),
        kind: ObstacleKind::Truck,
        shape: ObstacleShape::Box { half_extents: Vector3::from(half) },
        pose: Isometry3::translation(center[0], center[1], center[2]),
    }
}

fn cylinder_shape(radius: f64, half_height: f64) -> ObstacleShape {
    ObstacleShape::Cylinder { radius, half_height }
}

fn box_shape(half: [f64; 3]) -> ObstacleShape {
    ObstacleShape::Box { half_extents: Vector3::from(half) }
}

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

fn random_pose(rng: &mut ChaCha8Rng, spread: f64) -> Isometry3<f64> {
    let t = Vector3::from_fn(|_, _| rng.random_range(-spread..spread));
    let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
    let rot = UnitQuaternion::from_scaled_axis(axis.normalize() * rng.random_range(0.0..PI));
    Isometry3::from_parts(Translation3::from(t), rot)
}

// ---------------------------------------------------------------------------------------
// Analytic distances

#[test]
fn box_above_box_is_analytic() {
    let (a, b) = (box_shape([0.5, 0.5, 0.5]), box_shape([1.0, 1.0, 1.0]));
    // Face over face: gap 3 − 0.5 − 1.
    let d = shape_signed_distance(&a, &at(0.2, -0.1, 3.0), &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 1.5).abs() < 1e-9, "{d:?}");
    assert!((d.normal - Vector3::z()).norm() < 1e-9, "normal from the obstacle to the body");
    assert!((d.point_on_body.z - 2.5).abs() < 1e-9 && (d.point_on_obstacle.z - 1.0).abs() < 1e-9);
    // Penetration by 0.2 m: EPA gives the depth along z.
    let d = shape_signed_distance(&a, &at(0.2, -0.1, 1.3), &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance + 0.2).abs() < 1e-9, "{d:?}");
    assert!((d.normal - Vector3::z()).norm() < 1e-9);
    // Edge to edge, diagonal: (1.5, 0, 1.5) apart.
    let d = shape_signed_distance(&a, &at(3.0, 0.0, 3.0), &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 1.5 * 2f64.sqrt()).abs() < 1e-9, "{d:?}");
    // Corner to corner: (1, 2, 3) apart.
    let d = shape_signed_distance(&a, &at(2.5, 3.5, 4.5), &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 14f64.sqrt()).abs() < 1e-9, "{d:?}");
    assert!((d.point_on_body - Vector3::new(2.0, 3.0, 4.0)).norm() < 1e-9);
    assert!((d.point_on_obstacle - Vector3::new(1.0, 1.0, 1.0)).norm() < 1e-9);
}

#[test]
fn cylinder_beside_box_is_analytic() {
    let b = box_shape([1.0, 1.0, 1.0]);
    let c = cylinder_shape(0.2, 1.0);
    let upright = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    // Vertical cylinder beside the box: side to face, 2 − 0.2 − 1.
    let pose = Isometry3::from_parts(Translation3::new(2.0, 0.3, 0.1), upright);
    let d = shape_signed_distance(&c, &pose, &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 0.8).abs() < 1e-9, "{d:?}");
    assert!((d.normal - Vector3::x()).norm() < 1e-9);
    assert!((d.point_on_body.x - 1.8).abs() < 1e-9 && (d.point_on_obstacle.x - 1.0).abs() < 1e-9);
    // Penetrating side by 0.05 m.
    let pose = Isometry3::from_parts(Translation3::new(1.15, 0.3, 0.1), upright);
    let d = shape_signed_distance(&c, &pose, &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance + 0.05).abs() < 1e-6, "{d:?}");
    // Horizontal cylinder (axis y) above the box.
    let d = shape_signed_distance(&c, &at(0.3, 0.0, 2.0), &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 0.8).abs() < 1e-9, "{d:?}");
    // End cap facing the box: axis along x, cap at x = 2.
    let along_x = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2);
    let pose = Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.0), along_x);
    let d = shape_signed_distance(&c, &pose, &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - 1.0).abs() < 1e-9, "{d:?}");
    // Rim against a box corner: axis along z through (3, 3, 3), bottom cap at z = 2. The
    // rim point towards the corner (1, 1, 1) and the corner are each other's nearest
    // points, hence the closest pair.
    let pose = Isometry3::from_parts(Translation3::new(3.0, 3.0, 3.0), upright);
    let d = shape_signed_distance(&c, &pose, &b, &at(0.0, 0.0, 0.0)).unwrap();
    let dir = Vector3::new(-1.0, -1.0, 0.0).normalize();
    let rim = Vector3::new(3.0, 3.0, 2.0) + dir * 0.2;
    let expect: f64 = (rim - Vector3::new(1.0, 1.0, 1.0)).norm();
    assert!((d.distance - expect).abs() < 1e-9, "{} vs {expect}", d.distance);
    assert!((d.point_on_body - rim).norm() < 1e-6, "{:?}", d.point_on_body);
    // Rim against a box edge: axis along z through (3, 0, 3); the nearest box feature to
    // the rim is the edge x = 1, z = 1: distance √(1.8² + 1²).
    let pose = Isometry3::from_parts(Translation3::new(3.0, 0.0, 3.0), upright);
    let d = shape_signed_distance(&c, &pose, &b, &at(0.0, 0.0, 0.0)).unwrap();
    assert!((d.distance - (1.8f64 * 1.8 + 1.0).sqrt()).abs() < 1e-9, "{d:?}");
    // Two parallel vertical cylinders (trees): centre distance − radii.
    let t = cylinder_shape(0.5, 3.5);
    let d = shape_signed_distance(
        &c,
        &Isometry3::from_parts(Translation3::new(0.0, 2.0, 1.0), upright),
        &t,
        &Isometry3::from_parts(Translation3::new(0.0, 0.0, 3.5), upright),
    )
    .unwrap();
    assert!((d.distance - 1.3).abs() < 1e-9, "{d:?}");
}

#[test]
fn ground_half_space_is_analytic() {
    // A tilted box above the ground: the lowest corner is at c_z − Σ |R_zi| h_i.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let g = scene::ground();
    let h = [0.3, 0.35, 0.45];
    for _ in 0..50 {
        let mut pose = random_pose(&mut rng, 1.0);
        pose.translation.z = rng.random_range(-0.5..1.5);
        let r = pose.rotation.to_rotation_matrix();
        let low = pose.translation.z - (0..3).map(|i| r[(2, i)].abs() * h[i]).sum::<f64>();
        let d = shape_signed_distance(&box_shape(h), &pose, &g.shape, &g.pose).unwrap();
        assert!((d.distance - low).abs() < 1e-12, "{} vs {low}", d.distance);
        assert!((d.normal - Vector3::z()).norm() < 1e-12);
        assert!((d.point_on_body.z - low).abs() < 1e-12 && d.point_on_obstacle.z.abs() < 1e-12);
    }
}

#[test]
fn cylinder_pairs_agree_with_plain_parry_gjk() {
    // Our cylinder fast paths (axis reduction, certified projections) against parry's
    // dispatcher (plain GJK/EPA) on random poses, apart and penetrating.
    use parry3d_f64::query;
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::{Cuboid, Cylinder, SupportMap};
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut apart, mut deep, mut uncertified, mut worst_gap) = (0, 0, 0, 0.0f64);
    for k in 0..2000 {
        let (r1, h1) = (rng.random_range(0.1..0.6), rng.random_range(0.2..2.0));
        let he = Vector3::from_fn(|_, _| rng.random_range(0.1..1.0));
        let (p1, p2) = (random_pose(&mut rng, 1.5), random_pose(&mut rng, 1.5));
        let cyl2 = k % 2 == 0;
        let (r2, h2) = (rng.random_range(0.1..0.6), rng.random_range(0.2..3.0));
        let s2 = if cyl2 { cylinder_shape(r2, h2) } else { ObstacleShape::Box { half_extents: he } };
        let ours = shape_signed_distance(&cylinder_shape(r1, h1), &p1, &s2, &p2).unwrap();
        let cyl1 = Cylinder::new(h1, r1);
        let theirs = if cyl2 {
            query::contact(&p1, &Cylinder::new(h1, r1), &p2, &Cylinder::new(h2, r2), 100.0)
        } else {
            query::contact(&p1, &Cylinder::new(h1, r1), &p2, &Cuboid::new(he), 100.0)
        }
        .unwrap()
        .unwrap();
        if theirs.dist > 0.0 {
            apart += 1;
            // Ours is a real pair of points on the two shapes, never farther apart than
            // parry's GJK answer (whose error on curved shapes reaches ~1e-5 m) ...
            assert!(ours.distance <= theirs.dist + 1e-9, "{ours:?} vs {theirs:?}");
            assert!(theirs.dist - ours.distance < 1e-4, "{ours:?} vs {theirs:?}");
            assert!(((ours.point_on_body - ours.point_on_obstacle).norm() - ours.distance).abs() < 1e-9);
            assert!(cyl1.distance_to_point(&p1, &ours.point_on_body.into(), true) < 1e-9);
            let on2 = if cyl2 {
                Cylinder::new(h2, r2).distance_to_point(&p2, &ours.point_on_obstacle.into(), true)
            } else {
                Cuboid::new(he).distance_to_point(&p2, &ours.point_on_obstacle.into(), true)
            };
            assert!(on2 < 1e-9);
            // ... and the separating planes through the support points along the normal
            // bound the true distance from below: the gap certifies the answer.
            let n = nalgebra::Unit::new_normalize(ours.normal);
            let lower = n.dot(&cyl1.support_point_toward(&p1, &-n).coords)
                - n.dot(&if cyl2 {
                    Cylinder::new(h2, r2).support_point_toward(&p2, &n).coords
                } else {
                    Cuboid::new(he).support_point_toward(&p2, &n).coords
                });
            let gap = ours.distance - lower;
            assert!(gap > -1e-12);
            worst_gap = worst_gap.max(gap);
            if gap > 1e-9 {
                uncertified += 1;
            }
        } else {
            deep += 1;
            assert!((ours.distance - theirs.dist).abs() < 1e-6, "{ours:?} vs {theirs:?}");
        }
    }
    assert!(apart > 500 && deep > 200, "{apart} apart, {deep} penetrating");
    println!("{apart} apart ({uncertified} with a gap > 1e-9 m, worst {worst_gap:e} m), {deep} penetrating");
    assert!(uncertified * 100 <= apart, "{uncertified} of {apart} not certified");
}

// ---------------------------------------------------------------------------------------
// The crane in a scene

#[test]
fn crane_distances_are_analytic() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    // Grapple hanging plumb at the side of the truck, a slab under it.
    let q = plumb([1.2, 0.5, 0.0, 0.8, 0.3]);
    forward_kinematics(&model, &mut data, &q);
    let k8 = frame_placement(&model, &data, model.dh_frames[8]);
    assert!((k8.rot.column(2) + Vector3::z()).norm() < 1e-9, "K8's z axis points down when plumb");
    let g = gripper_position(&model, &data);
    let bottom = g.z - 0.9;
    for (top, expect) in [(bottom - 0.4, 0.4), (bottom + 0.05, -0.05)] {
        let slab = boxed("slab", [g.x, g.y, top - 0.5], [2.0, 2.0, 0.5]);
        let mut c = CollisionChecker::new(&model, &Scene { obstacles: vec![slab] });
        let d = c.signed_distances(&model, &mut data, &q);
        let p = pair(&d, body_id(&c, "grapple"), 0);
        assert!((p.distance - expect).abs() < 1e-9, "{p:?} expected {expect}");
        assert!((p.normal - Vector3::z()).norm() < 1e-9);
        assert_eq!(c.collision_free(&model, &mut data, &q), expect > 0.0);
        let (depth, deepest) = c.penetration_depth(&model, &mut data, &q);
        assert!((depth - (-expect).max(0.0)).abs() < 1e-9);
        assert_eq!(deepest.is_some(), expect < 0.0);
    }
    // Main boom horizontal (q2 = 0) along +x: K1 at z = 1.66 + 2.425, radius 0.2; a box
    // under its middle, top at 3.0 m.
    let q = plumb([0.0, 0.0, 1.2, 0.0, 0.0]);
    let under = boxed("under", [2.0, 0.0, 2.5], [0.5, 0.5, 0.5]);
    let mut c = CollisionChecker::new(&model, &Scene { obstacles: vec![under] });
    let d = c.signed_distances(&model, &mut data, &q);
    let p = pair(&d, body_id(&c, "main_boom"), 0);
    assert!((p.distance - (4.085 - 0.2 - 3.0)).abs() < 1e-9, "{p:?}");
}

#[test]
fn pair_counts_follow_the_thesis() {
    let model = Model::default_crane();
    let none = CollisionChecker::new(&model, &Scene::truck_only());
    assert_eq!(none.crane_bodies().len(), 3);
    assert_eq!(none.num_pairs(), 21, "3 crane bodies × 7 truck boxes (4.11)");
    let with_log =
        CollisionChecker::with_options(&model, &Scene::truck_only(), CollisionOptions { with_log: true });
    assert_eq!(with_log.crane_bodies().len(), 4);
    // The column is mounted on the pedestal: that pair is structural, not checked.
    assert_eq!(with_log.num_pairs(), 27);
    assert_eq!(CollisionChecker::new(&model, &Scenario::wall(2.0).scene()).num_pairs(), 24);
    assert_eq!(CollisionChecker::new(&model, &Scenario::builtin("trees").unwrap().scene()).num_pairs(), 30);
}

/// Smallest signed distance at `q`.
fn clearance(model: &Model, scene: &Scene, options: CollisionOptions, q: &JointVector) -> f64 {
    let mut data = Data::new(model);
    let mut c = CollisionChecker::with_options(model, scene, options);
    assert!(c.collision_free(model, &mut data, q));
    c.signed_distances(model, &mut data, q).iter().map(|p| p.distance).fold(f64::INFINITY, f64::min)
}

#[test]
fn start_configuration_is_free_with_clearance() {
    let model = Model::default_crane();
    let q = craneplan::kinematics::start_configuration(&model);
    let mut scenes: Vec<Scenario> =
        ["none", "wall", "trees"].iter().map(|n| Scenario::builtin(n).unwrap()).collect();
    scenes.extend(WALL_TRAINING_HEIGHTS.iter().chain(&[3.5]).map(|&h| Scenario::wall(h)));
    // Random valid tree layouts.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    while scenes.len() < 40 {
        let mut p = || {
            [
                rng.random_range(TREE_AREA_X[0]..TREE_AREA_X[1]),
                rng.random_range(TREE_AREA_Y[0]..TREE_AREA_Y[1]),
            ]
        };
        let s = Scenario::trees([p(), p()]);
        if s.validate(&model).is_ok() {
            scenes.push(s);
        }
    }
    for s in &scenes {
        s.validate(&model).unwrap();
        for with_log in [false, true] {
            // Without a log the grapple is nearest (0.6 m to the left stake wall); with one
            // the column is 0.215 m above the bed.
            let c = clearance(&model, &s.scene(), CollisionOptions { with_log }, &q);
            let margin = if with_log { 0.2 } else { 0.5 };
            assert!(c > margin, "{} (log {with_log}): start clearance {c} m", s.name);
        }
    }
}

/// Random plumb configurations whose grapple centre lies at least 0.1 m inside the
/// obstacle `target` of `scene`; checks that they are detected.
fn detect_grapple_in(scene: &Scene, target: &str, inside: impl Fn(&Vector3<f64>) -> bool) {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut c = CollisionChecker::new(&model, scene);
    let (grapple, obstacle) = (body_id(&c, "grapple"), scene.obstacle_id(target).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut found = 0;
    for _ in 0..400_000 {
        let q = random_q(&model, &mut rng, false);
        c.update(&model, &mut data, &q);
        let centre = c.body_world_shape(grapple).1.translation.vector;
        if !inside(&centre) {
            continue;
        }
        found += 1;
        assert!(!c.collision_free(&model, &mut data, &q), "{target}: grapple at {centre} not detected");
        let d = c.signed_distances(&model, &mut data, &q);
        let p = pair(&d, grapple, obstacle);
        assert!(p.distance < -0.05, "{target}: {p:?}");
        if found == 20 {
            break;
        }
    }
    assert!(found >= 5, "{target}: only {found} configurations found");
}

#[test]
fn grapple_driven_into_obstacles_is_detected() {
    let truck = Scene::truck_only();
    let inside_box = |o: &Obstacle| {
        let (lo, hi) = o.aabb();
        move |p: &Vector3<f64>| (0..3).all(|i| p[i] > lo[i] + 0.1 && p[i] < hi[i] - 0.1)
    };
    for name in ["cab", "bed"] {
        let o = truck.obstacles[truck.obstacle_id(name).unwrap()].clone();
        detect_grapple_in(&truck, name, inside_box(&o));
    }
    let wall_scene = Scenario::wall(3.0).scene();
    let wall = wall_scene.obstacles[wall_scene.obstacle_id("wall").unwrap()].clone();
    let (lo, hi) = wall.aabb();
    // The wall is 0.3 m thick: "inside" along y means within the wall's middle.
    detect_grapple_in(&wall_scene, "wall", move |p| {
        p.x > lo.x + 0.1 && p.x < hi.x - 0.1 && p.y > lo.y + 0.05 && p.y < hi.y - 0.05 && p.z < hi.z - 0.1
    });
    let trees = Scenario::trees([[2.0, 3.5], [5.0, 5.0]]).scene();
    detect_grapple_in(&trees, "tree1", |p| {
        (p.xy() - nalgebra::Vector2::new(2.0, 3.5)).norm() < 0.4 && p.z > 0.1 && p.z < 6.9
    });
    detect_grapple_in(&trees, "ground", |p| p.z < -0.1);
}

#[test]
fn boolean_and_signed_distance_agree() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for s in [Scenario::none(), Scenario::wall(2.5), Scenario::builtin("trees").unwrap()] {
        let mut c = CollisionChecker::new(&model, &s.scene());
        let (mut free, mut hit) = (0, 0);
        for k in 0..400 {
            let q = random_q(&model, &mut rng, k % 2 == 0);
            let d = c.signed_distances(&model, &mut data, &q);
            assert!(d.iter().all(|p| p.resolved));
            let min = d.iter().map(|p| p.distance).fold(f64::INFINITY, f64::min);
            if min.abs() < 1e-9 {
                continue; // touching: either answer is right
            }
            let is_free = c.collision_free(&model, &mut data, &q);
            assert_eq!(is_free, min > 0.0, "{}: min distance {min}", s.name);
            let (depth, _) = c.penetration_depth(&model, &mut data, &q);
            assert!((depth - (-min).max(0.0)).abs() < 1e-12);
            if is_free { free += 1 } else { hit += 1 }
        }
        assert!(free > 50 && hit > 20, "{}: {free} free, {hit} colliding", s.name);
    }
}

/// The folded minimum (pairs far beyond the running minimum not queried) is the minimum
/// over every pair's signed distance, bit for bit, along random sequences of
/// configurations that pass far, near and through the obstacles (swinging grapple too).
#[test]
fn folded_minimum_is_the_minimum_over_all_pairs() {
    let model = Model::default_crane();
    let (mut data, mut data2) = (Data::new(&model), Data::new(&model));
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    for s in [Scenario::none(), Scenario::wall(2.5), Scenario::builtin("trees").unwrap()] {
        let mut c = CollisionChecker::new(&model, &s.scene());
        let mut exact = c.clone();
        let mut negative = 0;
        for path in 0..60 {
            let (a, b) =
                (random_q(&model, &mut rng, path % 2 == 0), random_q(&model, &mut rng, path % 2 == 0));
            let (mut ours, mut theirs) = (f64::INFINITY, f64::INFINITY);
            for k in 0..50 {
                let q = a + (b - a) * (k as f64 / 49.0);
                ours = c.min_signed_distance_folded(&model, &mut data, &q, ours);
                for p in exact.signed_distances(&model, &mut data2, &q) {
                    theirs = theirs.min(p.distance);
                }
                assert_eq!(ours.to_bits(), theirs.to_bits(), "{} path {path} step {k}", s.name);
                assert_eq!(c.collision_free_at_update(), exact.collision_free_at_update());
            }
            negative += usize::from(ours < 0.0);
        }
        assert!(negative > 5 && negative < 55, "{}: {negative} paths collide", s.name);
    }
}

// ---------------------------------------------------------------------------------------
// Gradients

#[derive(Default, Debug)]
struct GradientStats {
    tested_apart: usize,
    tested_contact: usize,
    skipped_apart: usize,
    skipped_contact: usize,
    max_error: f64,
}

/// Analytic gradients against central differences of the signed distance on `configs`.
/// A (pair, joint) is skipped where the distance has a kink (the one-sided differences
/// disagree: witness not unique, e.g. parallel faces) — reported in the stats.
fn check_gradients(model: &Model, scene: &Scene, configs: &[JointVector]) -> GradientStats {
    let h = 1e-4;
    let mut data = Data::new(model);
    let mut c = CollisionChecker::new(model, scene);
    let mut stats = GradientStats::default();
    for q in configs {
        let d = c.signed_distances(model, &mut data, q);
        let grads: Vec<JointVector> = d.iter().map(|p| c.distance_gradient(model, &data, p)).collect();
        for j in 0..7 {
            let (mut qp, mut qm) = (*q, *q);
            qp[j] += h;
            qm[j] -= h;
            let dp = c.signed_distances(model, &mut data, &qp);
            let dm = c.signed_distances(model, &mut data, &qm);
            for k in 0..d.len() {
                let (fwd, bwd) = ((dp[k].distance - d[k].distance) / h, (d[k].distance - dm[k].distance) / h);
                let central = 0.5 * (fwd + bwd);
                let scale = 1.0 + central.abs();
                let contact = d[k].distance < 0.0;
                // Non-unique witness (parallel faces or edges, typical with the grapple
                // hanging plumb beside the axis-aligned truck): the value may still be
                // smooth, but parry's witness at q is then an arbitrary point of the
                // contact set and jumps under a tiny perturbation.
                let jump = (dp[k].point_on_body - d[k].point_on_body)
                    .norm()
                    .max((dm[k].point_on_body - d[k].point_on_body).norm());
                if (fwd - bwd).abs() > 1e-3 * scale || jump > 1e-2 {
                    if contact {
                        stats.skipped_contact += 1
                    } else {
                        stats.skipped_apart += 1
                    }
                    continue;
                }
                let err = (grads[k][j] - central).abs() / scale;
                assert!(
                    err < 1e-3,
                    "pair {} ({} vs {}), joint q{}: analytic {} vs central {central} at d = {}",
                    k,
                    c.crane_bodies()[d[k].body].name,
                    c.obstacles()[d[k].obstacle].name,
                    j + 1,
                    grads[k][j],
                    d[k].distance
                );
                stats.max_error = stats.max_error.max(err);
                if contact { stats.tested_contact += 1 } else { stats.tested_apart += 1 }
            }
        }
    }
    stats
}

#[test]
fn distance_gradients_match_finite_differences() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for s in [Scenario::wall(3.0), Scenario::builtin("trees").unwrap()] {
        let scene = s.scene();
        let mut c = CollisionChecker::new(&model, &scene);
        // Half of the configurations in collision, so that penetrations are well covered.
        let (mut apart, mut contact) = (Vec::new(), Vec::new());
        while apart.len() < 60 || contact.len() < 60 {
            let swing = rng.random_bool(0.7);
            let q = random_q(&model, &mut rng, swing);
            if c.collision_free(&model, &mut data, &q) {
                if apart.len() < 60 {
                    apart.push(q);
                }
            } else if contact.len() < 60 {
                contact.push(q);
            }
        }
        apart.extend(contact);
        let st = check_gradients(&model, &scene, &apart);
        println!("{}: {st:?}", s.name);
        assert!(st.tested_contact >= 300, "{}: {st:?}", s.name);
        let share = |t: usize, s: usize| t as f64 / (t + s) as f64;
        assert!(share(st.tested_apart, st.skipped_apart) > 0.95, "{}: {st:?}", s.name);
        assert!(share(st.tested_contact, st.skipped_contact) > 0.85, "{}: {st:?}", s.name);
    }
}

#[test]
fn jib_gradient_includes_the_telescope_growth() {
    // The jib's tip faces a wall straight ahead: only the growth with q4 moves the closest
    // point, d(distance)/d(q4) = −2 (two stages, to_per_q4 = 2 along the jib).
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    // q2 = 0, q3 = π/2 − 0: find the jib direction from the kinematics.
    let q = plumb([0.0, 0.3, 1.2, 0.5, 0.0]);
    forward_kinematics(&model, &mut data, &q);
    let k3 = frame_placement(&model, &data, model.dh_frames[3]);
    let axis = k3.rot.column(2).into_owned();
    let tip = k3.transform_point(&Vector3::new(0.0, 0.0, 0.25 + 2.0 * q[3]));
    // A thin plate perpendicular to the jib axis, 0.3 m ahead of its tip.
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap();
    let centre = tip + axis * 0.35;
    let plate = Obstacle {
        name: "plate".into(),
        kind: ObstacleKind::Wall,
        shape: ObstacleShape::Box { half_extents: Vector3::new(1.0, 1.0, 0.05) },
        pose: Isometry3::from_parts(Translation3::from(centre), rot),
    };
    let mut c = CollisionChecker::new(&model, &Scene { obstacles: vec![plate] });
    let d = c.signed_distances(&model, &mut data, &q);
    let p = *pair(&d, body_id(&c, "jib"), 0);
    assert!((p.distance - 0.3).abs() < 1e-9, "{p:?}");
    let g = c.distance_gradient(&model, &data, &p);
    assert!((g[3] + 2.0).abs() < 1e-9, "d/dq4 = {}", g[3]);
}

// ---------------------------------------------------------------------------------------
// Overlap volume

#[test]
fn grapple_inside_a_tree_overlaps_its_whole_volume() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let q = plumb([1.3, 0.5, -0.2, 0.6, 0.7]);
    forward_kinematics(&model, &mut data, &q);
    let g = gripper_position(&model, &data);
    assert!(g.z - 0.9 > 0.0 && g.z < 7.0);
    let scene = Scene { obstacles: vec![scene::tree(0, [g.x, g.y])] };
    let mut c = CollisionChecker::new(&model, &scene);
    c.update(&model, &mut data, &q);
    let v = c.overlap_volume(body_id(&c, "grapple"), 0, DEFAULT_OVERLAP_DEPTH);
    assert!((v.estimate - GRAPPLE_VOLUME).abs() <= v.error_bound() + 1e-12, "{v:?}");
    assert!(v.lower <= GRAPPLE_VOLUME + 1e-12 && GRAPPLE_VOLUME <= v.upper + 1e-12, "{v:?}");
    // The grapple's horizontal half diagonal (0.461 m) is inside the radius: no boundary.
    assert!(v.error_bound() < 1e-12, "{v:?}");
    // The tree reaches up to the jib too; the grapple pair is among the overlapping ones.
    let all = c.overlap_volumes(&model, &mut data, &q, DEFAULT_OVERLAP_DEPTH);
    assert!(all.iter().any(|&(b, o, w)| b == body_id(&c, "grapple") && o == 0 && w == v));
}

#[test]
fn grapple_half_inside_a_wall_overlaps_half_its_volume() {
    // The 0.6 m side across the 0.3 m thick wall, centred on it: half of the box inside.
    let w = scene::wall(3.0);
    let grapple = box_shape([0.35, 0.3, 0.45]);
    for depth in [2, 4, 6] {
        let v = shape_overlap_volume(&grapple, &at(2.0, 3.2, 1.5), &w.shape, &w.pose, depth);
        assert!((v.estimate - GRAPPLE_VOLUME / 2.0).abs() <= v.error_bound() + 1e-12, "{v:?}");
        assert!((v.estimate - GRAPPLE_VOLUME / 2.0).abs() < 1e-9, "aligned cells resolve it: {v:?}");
    }
    // Rotated about z by 30°: the overlap is then |cross-section inside the slab| × height,
    // computed exactly in 2D by clipping the rotated rectangle to the slab.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI / 6.0);
    let pose = Isometry3::from_parts(Translation3::new(2.0, 3.2, 1.5), rot);
    let area = clipped_rectangle_area(0.35, 0.3, PI / 6.0, 0.15);
    let v = shape_overlap_volume(&grapple, &pose, &w.shape, &w.pose, 7);
    let exact = area * 0.9;
    assert!((v.estimate - exact).abs() <= v.error_bound(), "{v:?} vs {exact}");
    assert!(v.lower <= exact && exact <= v.upper);
    // The rigorous bound is pessimistic (two cutting planes × a band of cells); the
    // midpoint estimate is much closer.
    assert!(v.error_bound() < 0.06 * exact, "{v:?}");
    assert!((v.estimate - exact).abs() < 0.002 * exact, "{v:?} vs {exact}");
}

/// Area of the rectangle with half sides (a, b) rotated by `angle` inside the slab
/// |y| ≤ t, by polygon clipping (independent of the octree).
fn clipped_rectangle_area(a: f64, b: f64, angle: f64, t: f64) -> f64 {
    let (s, c) = angle.sin_cos();
    let mut poly: Vec<(f64, f64)> =
        [(-a, -b), (a, -b), (a, b), (-a, b)].iter().map(|&(x, y)| (c * x - s * y, s * x + c * y)).collect();
    for (sign, limit) in [(1.0, t), (-1.0, t)] {
        // Keep sign * y <= limit.
        let mut out = Vec::new();
        for i in 0..poly.len() {
            let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
            let (fp, fq) = (sign * p.1 - limit, sign * q.1 - limit);
            if fp <= 0.0 {
                out.push(p);
            }
            if fp * fq < 0.0 {
                let u = fp / (fp - fq);
                out.push((p.0 + u * (q.0 - p.0), p.1 + u * (q.1 - p.1)));
            }
        }
        poly = out;
    }
    0.5 * (0..poly.len())
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
            p.0 * q.1 - q.0 * p.1
        })
        .sum::<f64>()
        .abs()
}

#[test]
fn separated_bodies_do_not_overlap() {
    let v = shape_overlap_volume(
        &box_shape([0.3, 0.35, 0.45]),
        &at(0.0, 0.0, 2.0),
        &box_shape([1.0, 1.0, 1.0]),
        &at(0.0, 0.0, 0.0),
        6,
    );
    assert_eq!((v.estimate, v.lower, v.upper), (0.0, 0.0, 0.0));
    // Close but apart (1 mm): still exactly zero at the bound.
    let t = scene::tree(0, [2.0, 4.0]);
    let v = shape_overlap_volume(
        &box_shape([0.3, 0.35, 0.45]),
        &at(2.0 - 0.5 - 0.301, 4.0, 1.0),
        &t.shape,
        &t.pose,
        6,
    );
    assert_eq!(v.estimate, 0.0);
    assert!(v.upper < 1e-3, "{v:?}");
}

#[test]
fn overlap_volume_against_exact_volumes() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let g = scene::ground();
    let grapple = box_shape([0.3, 0.35, 0.45]);
    // A box centred on the ground plane has half its volume below it, in any orientation
    // (central symmetry).
    let mut bounds = Vec::new();
    for _ in 0..10 {
        let mut pose = random_pose(&mut rng, 1.0);
        pose.translation.z = 0.0;
        let mut prev = f64::INFINITY;
        for depth in [4, 6] {
            let v = shape_overlap_volume(&grapple, &pose, &g.shape, &g.pose, depth);
            assert!((v.estimate - GRAPPLE_VOLUME / 2.0).abs() <= v.error_bound() + 1e-12, "{v:?}");
            assert!(v.error_bound() <= prev);
            prev = v.error_bound();
        }
        bounds.push(prev / GRAPPLE_VOLUME);
    }
    let worst = bounds.iter().cloned().fold(0.0, f64::max);
    assert!(worst < 0.1, "relative bound at depth 6: {worst}");
    // The grapple half above a tree's top: footprint inside the circle, so exactly the
    // lower half overlaps.
    let t = scene::tree(0, [3.0, 4.0]);
    let v = shape_overlap_volume(&grapple, &at(3.05, 4.0, 7.0), &t.shape, &t.pose, 6);
    assert!((v.estimate - GRAPPLE_VOLUME / 2.0).abs() <= v.error_bound() + 1e-12, "{v:?}");
    // A vertical jib-sized cylinder half sunk into a large box: π r² × half length.
    let c = cylinder_shape(0.17, 1.0);
    let upright = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    let v = shape_overlap_volume(
        &c,
        &Isometry3::from_parts(Translation3::new(0.1, 0.2, 1.0), upright),
        &box_shape([2.0, 2.0, 1.0]),
        &at(0.0, 0.0, 0.0),
        7,
    );
    let exact = PI * 0.17 * 0.17 * 1.0;
    assert!((v.estimate - exact).abs() <= v.error_bound(), "{v:?} vs {exact}");
    // Thin body: the band of undecided cells along its curved side is ~10 % of its volume
    // at depth 7; the midpoint estimate is within 0.5 %.
    assert!(v.error_bound() < 0.12 * exact, "{v:?}");
    assert!((v.estimate - exact).abs() < 0.005 * exact, "{v:?} vs {exact}");
    let finer = shape_overlap_volume(
        &c,
        &Isometry3::from_parts(Translation3::new(0.1, 0.2, 1.0), upright),
        &box_shape([2.0, 2.0, 1.0]),
        &at(0.0, 0.0, 0.0),
        8,
    );
    assert!(finer.error_bound() < 0.6 * v.error_bound(), "{finer:?}");
    assert!((finer.estimate - exact).abs() <= finer.error_bound());
}

#[test]
fn renderer_accessors_are_consistent() {
    let model = Model::default_crane();
    let mut data = Data::new(&model);
    let mut c = CollisionChecker::new(&model, &Scenario::builtin("trees").unwrap().scene());
    c.update(&model, &mut data, &craneplan::kinematics::start_configuration(&model));
    for b in 0..c.crane_bodies().len() {
        let (shape, pose) = c.body_world_shape(b);
        let (lo, hi) = c.body_aabb(b);
        let o = Obstacle { name: "x".into(), kind: ObstacleKind::Truck, shape, pose };
        let (olo, ohi) = o.aabb();
        assert!((lo - olo).norm() < 1e-9 && (hi - ohi).norm() < 1e-9, "{}", c.crane_bodies()[b].name);
    }
}

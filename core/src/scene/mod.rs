//! The static world around the crane: the truck it is mounted on and the obstacles of the
//! three scenarios of the thesis (§4.2): `none` (truck only), `wall` (one wall of variable
//! height beside the truck) and `trees` (two trees of variable position, the ground an
//! obstacle too).
//!
//! World frame (SPEC §2): origin on the ground directly below the slewing axis, z up, x
//! along the truck towards its cab; metres. Every obstacle is a convex shape with a world
//! pose, so that the collision queries (`crate::collision`) and a 3D renderer read the same
//! geometry.
//!
//! A [`Scenario`] is the user-facing description (a TOML file, validated field by field); a
//! [`Scene`] is the geometry built from it.

mod scenario;

pub use scenario::{BUILTIN_SCENARIOS, Obstacles, Scenario, ScenarioError};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use std::f64::consts::FRAC_PI_2;

/// One truck box: name, full size x × y × z and centre (world), metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruckBox {
    pub name: &'static str,
    /// Full size along world x, y, z, metres.
    pub size: [f64; 3],
    /// Centre in the world frame, metres.
    pub center: [f64; 3],
}

/// The truck: 7 static axis-aligned boxes of SPEC §2 (derived from the public Epsilon
/// model's truck, shifted to our frame). Unchanged from the SPEC: the start configuration
/// is 0.6 m clear of all of them (nearest: grapple to the left stake wall), 0.215 m with a
/// log (column above the bed) — tested.
pub const TRUCK_BOXES: [TruckBox; 7] = [
    TruckBox { name: "cab", size: [2.2, 2.6, 3.2], center: [7.69, -0.35, 2.12] },
    TruckBox { name: "bed", size: [6.0, 2.6, 0.9], center: [3.44, -0.35, 0.97] },
    TruckBox { name: "left_stake_wall", size: [5.0, 0.1, 3.2], center: [3.74, 0.95, 2.12] },
    TruckBox { name: "right_stake_wall", size: [5.0, 0.1, 3.2], center: [3.74, -1.65, 2.12] },
    TruckBox { name: "headboard", size: [0.3, 2.6, 3.2], center: [6.41, -0.35, 2.12] },
    TruckBox { name: "outrigger_beam", size: [0.4, 4.6, 1.6], center: [6.49, -0.35, 1.32] },
    TruckBox { name: "crane_pedestal", size: [1.0, 1.0, 1.66], center: [0.0, 0.0, 0.83] },
];

/// Wall centre in the ground plane `(x, y)`, metres: beside the truck on its +y side,
/// between the truck and a good part of the goal area.
pub const WALL_CENTER_XY: [f64; 2] = [2.75, 3.2];
/// Wall footprint: length along x and thickness along y, metres.
pub const WALL_SIZE_XY: [f64; 2] = [5.5, 0.3];
/// Valid wall heights `[min, max]`, metres (the wall stands on the ground, z ∈ [0, h]).
pub const WALL_HEIGHT_RANGE: [f64; 2] = [0.3, 3.5];
/// The six wall heights of the training data (thesis §4.2.2), metres.
pub const WALL_TRAINING_HEIGHTS: [f64; 6] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0];

/// Radius of a tree (vertical cylinder), metres.
pub const TREE_RADIUS: f64 = 0.5;
/// Height of a tree, metres (it stands on the ground, z ∈ [0, height]).
pub const TREE_HEIGHT: f64 = 7.0;
/// Number of trees in the `trees` scenario.
pub const TREE_COUNT: usize = 2;
/// Range of the tree centres' x coordinate `[min, max]`, metres.
pub const TREE_AREA_X: [f64; 2] = [-1.0, 6.5];
/// Range of the tree centres' y coordinate `[min, max]`, metres (beside the truck, +y).
pub const TREE_AREA_Y: [f64; 2] = [2.5, 7.0];

/// What an obstacle stands for (evaluation reports wall depth and tree volume separately).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObstacleKind {
    Truck,
    Wall,
    Tree,
    Ground,
}

/// Convex shape of an obstacle, in its own frame (the pose maps it into the world).
///
/// The conventions are parry3d's, so that the collision module uses them as they are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstacleShape {
    /// Box centred at the frame origin, half extents along the local axes, metres.
    Box { half_extents: Vector3<f64> },
    /// Cylinder centred at the frame origin with its axis along the **local y axis**
    /// (parry's convention; a tree's pose turns local y into world z), metres.
    Cylinder { radius: f64, half_height: f64 },
    /// Half-space of the points `p` with `p · normal <= 0` in the local frame: the solid
    /// is on the side opposite to `normal` (the ground: normal +z, solid below z = 0).
    HalfSpace { normal: Vector3<f64> },
}

/// A static obstacle: name, what it is, convex shape and world pose.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub name: String,
    pub kind: ObstacleKind,
    pub shape: ObstacleShape,
    /// Pose of the shape's frame in the world (`x_world = pose * x_local`), metres.
    pub pose: Isometry3<f64>,
}

impl Obstacle {
    /// World axis-aligned bounding box `(min, max)`, metres; infinite along unbounded
    /// directions of a half-space.
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        let c = self.pose.translation.vector;
        let r = self.pose.rotation.to_rotation_matrix();
        let r = r.matrix();
        match self.shape {
            ObstacleShape::Box { half_extents } => {
                let e = r.abs() * half_extents;
                (c - e, c + e)
            }
            ObstacleShape::Cylinder { radius, half_height } => {
                let axis = r.column(1).into_owned();
                let e = Vector3::from_fn(|i, _| {
                    (axis[i] * half_height).abs() + radius * (1.0 - axis[i] * axis[i]).max(0.0).sqrt()
                });
                (c - e, c + e)
            }
            ObstacleShape::HalfSpace { normal } => {
                let n = self.pose.rotation * normal;
                let inf = f64::INFINITY;
                let mut lo = Vector3::repeat(-inf);
                let mut hi = Vector3::repeat(inf);
                // Only an axis-aligned half-space has a finite face in its AABB.
                for i in 0..3 {
                    let others = (0..3).filter(|&j| j != i).all(|j| n[j] == 0.0);
                    if others && n[i] > 0.0 {
                        hi[i] = c[i];
                    } else if others && n[i] < 0.0 {
                        lo[i] = c[i];
                    }
                }
                (lo, hi)
            }
        }
    }

    /// Volume in m³ (infinite for a half-space).
    pub fn volume(&self) -> f64 {
        match self.shape {
            ObstacleShape::Box { half_extents: h } => 8.0 * h.x * h.y * h.z,
            ObstacleShape::Cylinder { radius, half_height } => {
                std::f64::consts::PI * radius * radius * 2.0 * half_height
            }
            ObstacleShape::HalfSpace { .. } => f64::INFINITY,
        }
    }
}

/// The geometry of one scenario: truck boxes first (in [`TRUCK_BOXES`] order), then the
/// wall, or the trees followed by the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub obstacles: Vec<Obstacle>,
}

impl Scene {
    /// The truck alone (scenario `none`).
    pub fn truck_only() -> Scene {
        Scene { obstacles: truck_obstacles() }
    }

    /// The scene of an obstacle description. Geometry only: call
    /// [`Scenario::validate`] first to reject out-of-range values.
    pub fn new(obstacles: &Obstacles) -> Scene {
        let mut list = truck_obstacles();
        match obstacles {
            Obstacles::None => {}
            Obstacles::Wall { height } => list.push(wall(*height)),
            Obstacles::Trees { positions } => {
                for (i, p) in positions.iter().enumerate() {
                    list.push(tree(i, *p));
                }
                list.push(ground());
            }
        }
        Scene { obstacles: list }
    }

    /// Index of an obstacle by name.
    pub fn obstacle_id(&self, name: &str) -> Option<usize> {
        self.obstacles.iter().position(|o| o.name == name)
    }
}

fn truck_obstacles() -> Vec<Obstacle> {
    TRUCK_BOXES
        .iter()
        .map(|b| Obstacle {
            name: b.name.to_string(),
            kind: ObstacleKind::Truck,
            shape: ObstacleShape::Box { half_extents: Vector3::from(b.size) * 0.5 },
            pose: Isometry3::translation(b.center[0], b.center[1], b.center[2]),
        })
        .collect()
}

/// The wall of height `h` (m): a box on the ground at [`WALL_CENTER_XY`].
pub fn wall(height: f64) -> Obstacle {
    Obstacle {
        name: "wall".to_string(),
        kind: ObstacleKind::Wall,
        shape: ObstacleShape::Box {
            half_extents: Vector3::new(WALL_SIZE_XY[0] * 0.5, WALL_SIZE_XY[1] * 0.5, height * 0.5),
        },
        pose: Isometry3::translation(WALL_CENTER_XY[0], WALL_CENTER_XY[1], height * 0.5),
    }
}

/// Tree number `index` standing on the ground at `(x, y)` (m).
pub fn tree(index: usize, xy: [f64; 2]) -> Obstacle {
    // parry's cylinder axis is local y: a quarter turn about x stands it up along world z.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    Obstacle {
        name: format!("tree{}", index + 1),
        kind: ObstacleKind::Tree,
        shape: ObstacleShape::Cylinder { radius: TREE_RADIUS, half_height: TREE_HEIGHT * 0.5 },
        pose: Isometry3::from_parts(Translation3::new(xy[0], xy[1], TREE_HEIGHT * 0.5), rot),
    }
}

/// The ground z = 0 as a half-space (solid below).
pub fn ground() -> Obstacle {
    Obstacle {
        name: "ground".to_string(),
        kind: ObstacleKind::Ground,
        shape: ObstacleShape::HalfSpace { normal: Vector3::z() },
        pose: Isometry3::identity(),
    }
}

/// Distance in the ground plane from a point to a truck box's footprint rectangle, metres
/// (0 inside).
pub(crate) fn footprint_distance(b: &TruckBox, p: Vector2<f64>) -> f64 {
    let dx = ((p.x - b.center[0]).abs() - 0.5 * b.size[0]).max(0.0);
    let dy = ((p.y - b.center[1]).abs() - 0.5 * b.size[1]).max(0.0);
    dx.hypot(dy)
}

//! Crane and scene geometry as the review tools draw it: the model's collision shapes
//! expressed in the frames of the moving bodies they are fixed to, and the scene's
//! obstacles as plain boxes and cylinders. Shared by the Rerun recorder and the zenoh
//! publisher, so both show the same shapes. World frame, metres.

use craneplan::Model;
use craneplan::model::CollisionShape;
use craneplan::scene::{ObstacleKind, ObstacleShape, Scene};
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};

type V3 = Vector3<f64>;

/// One collision shape of the crane, in the frame of the moving body (link) it is fixed to.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkShape {
    /// The collision body's name (`main_boom`, `jib`, …).
    pub name: String,
    /// Index into [`Model::bodies`].
    pub body: usize,
    pub kind: LinkShapeKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum LinkShapeKind {
    /// Box: centre, orientation and half extents in the body frame, m.
    Box { center: V3, rotation: UnitQuaternion<f64>, half_extents: V3 },
    /// Cylinder from `from` to `to + q4 · to_per_q4` in the body frame (the telescope grows
    /// with q4), radius, m.
    Cylinder { from: V3, to: V3, to_per_q4: V3, radius: f64 },
}

/// Pose and size of a shape at one configuration, body frame: a box or a cylinder whose
/// axis is the local z axis (Rerun's and viser's convention), centred at `center`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapePose {
    pub center: V3,
    pub rotation: UnitQuaternion<f64>,
    /// Box: half extents; cylinder: (radius, radius, length / 2).
    pub half_extents: V3,
    pub is_cylinder: bool,
}

impl LinkShape {
    /// Whether the shape changes with q4 (the telescope's cylinder).
    pub fn varies_with_q4(&self) -> bool {
        matches!(self.kind, LinkShapeKind::Cylinder { to_per_q4, .. } if to_per_q4 != V3::zeros())
    }

    /// The shape at telescope extension `q4` (m), body frame.
    pub fn pose(&self, q4: f64) -> ShapePose {
        match &self.kind {
            LinkShapeKind::Box { center, rotation, half_extents } => ShapePose {
                center: *center,
                rotation: *rotation,
                half_extents: *half_extents,
                is_cylinder: false,
            },
            LinkShapeKind::Cylinder { from, to, to_per_q4, radius } => {
                let (center, rotation, length) = segment_pose(from, &(to + to_per_q4 * q4));
                ShapePose {
                    center,
                    rotation,
                    half_extents: V3::new(*radius, *radius, 0.5 * length),
                    is_cylinder: true,
                }
            }
        }
    }
}

/// Centre, rotation taking local z onto the segment and length of the segment a→b.
pub fn segment_pose(a: &V3, b: &V3) -> (V3, UnitQuaternion<f64>, f64) {
    let d = b - a;
    let length = d.norm();
    let rotation = if length > 1e-12 {
        UnitQuaternion::rotation_between(&V3::z(), &d)
            // Antiparallel to z: any half turn about a horizontal axis.
            .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&V3::x_axis(), std::f64::consts::PI))
    } else {
        UnitQuaternion::identity()
    };
    (0.5 * (a + b), rotation, length)
}

fn quat(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m))
}

/// The model's collision shapes moved into the frames of the bodies they belong to.
/// Shapes on frames fixed to the world (none in the shipped crane) are left out.
pub fn crane_shapes(model: &Model) -> Vec<LinkShape> {
    model
        .collision_bodies
        .iter()
        .filter_map(|cb| {
            let frame = &model.frames[cb.frame];
            let body = frame.body?;
            let (r, t) = (frame.placement.rot, frame.placement.trans);
            let kind = match &cb.shape {
                CollisionShape::Box { center, half_extents } => LinkShapeKind::Box {
                    center: r * center + t,
                    rotation: quat(&r),
                    half_extents: *half_extents,
                },
                CollisionShape::Cylinder { from, to, to_per_q4, radius } => LinkShapeKind::Cylinder {
                    from: r * from + t,
                    to: r * to + t,
                    to_per_q4: r * to_per_q4,
                    radius: *radius,
                },
            };
            Some(LinkShape { name: cb.name.clone(), body, kind })
        })
        .collect()
}

/// Entity-style path of each moving body: the names from the root down, `/`-joined
/// (`column/main_boom/jib/…`), mirroring the kinematic chain.
pub fn body_paths(model: &Model) -> Vec<String> {
    let mut paths: Vec<String> = Vec::with_capacity(model.bodies.len());
    for (i, b) in model.bodies.iter().enumerate() {
        // Parents come before children in the model's body order.
        let path = match b.parent {
            Some(p) if p < i => format!("{}/{}", paths[p], b.name),
            _ => b.name.clone(),
        };
        paths.push(path);
    }
    paths
}

/// Origins of a body's child joints in the body frame, m (to draw the link as a stick).
pub fn child_joint_origins(model: &Model, body: usize) -> Vec<V3> {
    model.bodies.iter().filter(|b| b.parent == Some(body)).map(|b| b.joint_placement.trans).collect()
}

/// A scene obstacle as something drawable: a box (the ground half-space becomes a thin
/// slab) or a cylinder with its axis along local z.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneShape {
    pub name: String,
    /// `truck`, `wall`, `tree`, `ground`.
    pub kind: &'static str,
    /// World pose of the shape's centre; cylinders have their axis along local z.
    pub pose: Isometry3<f64>,
    /// Box half extents, or (radius, radius, half height) for a cylinder, m.
    pub half_extents: V3,
    pub is_cylinder: bool,
}

/// Extent of the drawn ground slab, m (x and y half sizes, thickness).
const GROUND_HALF: [f64; 3] = [16.0, 16.0, 0.025];

/// Every obstacle of `scene`, plus the ground as a slab when the scene has none (it is
/// always drawn, an obstacle only in the trees scenario).
pub fn scene_shapes(scene: &Scene) -> Vec<SceneShape> {
    let mut out: Vec<SceneShape> = scene
        .obstacles
        .iter()
        .map(|o| {
            let kind = match o.kind {
                ObstacleKind::Truck => "truck",
                ObstacleKind::Wall => "wall",
                ObstacleKind::Tree => "tree",
                ObstacleKind::Ground => "ground",
            };
            match o.shape {
                ObstacleShape::Box { half_extents } => {
                    SceneShape { name: o.name.clone(), kind, pose: o.pose, half_extents, is_cylinder: false }
                }
                ObstacleShape::Cylinder { radius, half_height } => {
                    // parry's cylinder axis is local y; turn it onto local z.
                    let y_to_z = UnitQuaternion::from_axis_angle(&V3::x_axis(), -std::f64::consts::FRAC_PI_2);
                    let pose = Isometry3::from_parts(o.pose.translation, o.pose.rotation * y_to_z);
                    SceneShape {
                        name: o.name.clone(),
                        kind,
                        pose,
                        half_extents: V3::new(radius, radius, half_height),
                        is_cylinder: true,
                    }
                }
                ObstacleShape::HalfSpace { .. } => ground_slab(&o.name),
            }
        })
        .collect();
    if !out.iter().any(|s| s.kind == "ground") {
        out.push(ground_slab("ground"));
    }
    out
}

fn ground_slab(name: &str) -> SceneShape {
    SceneShape {
        name: name.to_string(),
        kind: "ground",
        pose: Isometry3::translation(3.0, 2.0, -GROUND_HALF[2]),
        half_extents: V3::from(GROUND_HALF),
        is_cylinder: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use craneplan::kinematics::forward_kinematics;
    use craneplan::model::Data;
    use craneplan::scene::Obstacles;

    #[test]
    fn shapes_in_body_frames_match_the_collision_checker() {
        // Independent truth: the collision checker places the same bodies in the world
        // from the model's frames directly.
        let m = Model::default_crane();
        let scene = Scene::new(&Obstacles::None);
        let checker_opts = craneplan::collision::CollisionOptions { with_log: true };
        let mut checker = craneplan::collision::CollisionChecker::with_options(&m, &scene, checker_opts);
        let mut q = craneplan::kinematics::start_configuration(&m);
        q[3] = 0.8;
        let mut data = Data::new(&m);
        checker.update(&m, &mut data, &q);
        forward_kinematics(&m, &mut data, &q);
        let shapes = crane_shapes(&m);
        assert_eq!(shapes.len(), m.collision_bodies.len());
        for s in &shapes {
            let i = checker.crane_bodies().iter().position(|b| b.name == s.name).unwrap();
            let p = s.pose(q[3]);
            let w = data.world_m_body[s.body].to_isometry();
            let center_world = w * nalgebra::Point3::from(p.center);
            let (lo, hi) = checker.body_aabb(i);
            let mid = 0.5 * (lo + hi);
            assert!((center_world.coords - mid).norm() < 1e-6, "{}: {center_world} vs {mid}", s.name);
        }
        assert!(shapes.iter().any(LinkShape::varies_with_q4));
    }

    #[test]
    fn body_paths_follow_the_chain() {
        let m = Model::default_crane();
        let paths = body_paths(&m);
        let last = paths.last().unwrap();
        assert!(last.starts_with("column/main_boom/jib/"), "{last}");
        assert_eq!(last.split('/').count(), m.bodies.len());
    }

    #[test]
    fn trees_stand_upright_and_ground_is_always_drawn() {
        let scene = Scene::new(&Obstacles::Trees { positions: vec![[1.0, 4.0], [4.0, 5.0]] });
        let shapes = scene_shapes(&scene);
        let tree = shapes.iter().find(|s| s.name == "tree1").unwrap();
        let axis = tree.pose.rotation * V3::z();
        assert!((axis - V3::z()).norm() < 1e-12, "{axis}");
        assert_eq!(shapes.iter().filter(|s| s.kind == "ground").count(), 1);
        let none = scene_shapes(&Scene::new(&Obstacles::None));
        assert_eq!(none.iter().filter(|s| s.kind == "ground").count(), 1);
        assert_eq!(none.iter().filter(|s| s.kind == "truck").count(), 7);
    }
}

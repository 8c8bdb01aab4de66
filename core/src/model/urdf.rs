//! URDF (via `urdf-rs`) + `crane.toml` → [`Model`].

use super::{
    Body, CollisionBody, CollisionBodyFile, CollisionShape, Frame, JointKind, Limits, Model, ModelError,
    N_DH_FRAMES, NQ, ParamsFile,
};
use crate::spatial::{Inertia, Se3};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

fn pose(p: &urdf_rs::Pose) -> Se3 {
    Se3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

fn link_inertia(link: &urdf_rs::Link) -> Inertia {
    let i = &link.inertial.inertia;
    let m = link.inertial.mass.value;
    if m == 0.0 {
        return Inertia::zero();
    }
    let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    // URDF: inertia about the centre of mass in the axes of the inertial origin frame.
    Inertia { mass: m, com: Vector3::zeros(), rot_inertia: tensor }.transformed(&pose(&link.inertial.origin))
}

/// A finite number above zero (NaN is not).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn err(msg: impl Into<String>) -> ModelError {
    ModelError::Urdf(msg.into())
}

pub(super) fn build_model(robot: &urdf_rs::Robot, params: &ParamsFile) -> Result<Model, ModelError> {
    let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut has_parent: HashMap<&str, &str> = HashMap::new();
    for j in &robot.joints {
        for l in [&j.parent.link, &j.child.link] {
            if !links.contains_key(l.as_str()) {
                return Err(err(format!("joint '{}' refers to unknown link '{}'", j.name, l)));
            }
        }
        if let Some(prev) = has_parent.insert(j.child.link.as_str(), j.name.as_str()) {
            return Err(err(format!(
                "link '{}' has two parent joints ('{prev}', '{}')",
                j.child.link, j.name
            )));
        }
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let roots: Vec<&str> =
        robot.links.iter().map(|l| l.name.as_str()).filter(|n| !has_parent.contains_key(n)).collect();
    let [root] = roots.as_slice() else {
        return Err(err(format!("expected exactly one root link, found {roots:?}")));
    };

    let coord_of = |name: &str| params.joints.iter().position(|j| j == name);
    let mut bodies: Vec<Body> = Vec::new();
    let mut frames: Vec<Frame> = Vec::new();
    // Depth-first walk: (link, body it is fixed to, placement of the link in that body).
    let mut stack: Vec<(&str, Option<usize>, Se3)> = vec![(root, None, Se3::identity())];
    let mut seen_coords = [false; NQ];
    while let Some((name, body, placement)) = stack.pop() {
        let link = links[name];
        let inertia = link_inertia(link);
        if let Some(b) = body {
            bodies[b].inertia = bodies[b].inertia.added(&inertia.transformed(&placement));
        }
        frames.push(Frame { name: name.to_string(), body, placement, inertia });
        // Reverse so that the walk visits children in file order.
        for j in children.get(name).into_iter().flatten().rev() {
            let origin = placement.compose(&pose(&j.origin));
            let child = j.child.link.as_str();
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    stack.push((child, body, origin));
                    continue;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => return Err(err(format!("joint '{}': type {other:?} is not supported", j.name))),
            };
            let axis = Vector3::from(j.axis.xyz.0);
            if (axis.norm() - 1.0).abs() > 1e-9 {
                return Err(err(format!("joint '{}': axis {:?} is not a unit vector", j.name, j.axis.xyz.0)));
            }
            let (driver, multiplier) = match &j.mimic {
                Some(m) => {
                    if m.offset.unwrap_or(0.0) != 0.0 {
                        return Err(err(format!("joint '{}': mimic offsets are not supported", j.name)));
                    }
                    (m.joint.as_str(), m.multiplier.unwrap_or(1.0))
                }
                None => (j.name.as_str(), 1.0),
            };
            let coord = coord_of(driver).ok_or_else(|| {
                err(format!(
                    "moving joint '{driver}' is not listed in crane.toml `joints` {:?}",
                    params.joints
                ))
            })?;
            if j.mimic.is_none() {
                seen_coords[coord] = true;
            }
            bodies.push(Body {
                name: child.to_string(),
                joint_name: j.name.clone(),
                parent: body,
                joint_placement: origin,
                kind,
                axis,
                coord,
                multiplier,
                inertia: Inertia::zero(),
            });
            stack.push((child, Some(bodies.len() - 1), Se3::identity()));
        }
    }
    if let Some(missing) = (0..NQ).find(|&c| !seen_coords[c]) {
        return Err(err(format!("joint '{}' from crane.toml is not in the URDF", params.joints[missing])));
    }

    let frame_id = |n: &str| frames.iter().position(|f| f.name == n);
    let mut dh_frames = [0; N_DH_FRAMES];
    for (k, slot) in dh_frames.iter_mut().enumerate() {
        *slot = frame_id(&format!("K{k}")).ok_or_else(|| err(format!("DH frame link 'K{k}' is missing")))?;
    }

    let p = |msg: String| ModelError::Params(msg);
    let expected_actuated = [true, true, true, true, false, false, true];
    if params.actuated != expected_actuated {
        return Err(p(format!("`actuated` must be {expected_actuated:?} (q5, q6 hang freely)")));
    }
    let check_finite = |name: &str, v: &[f64]| -> Result<(), ModelError> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(p(format!("`{name}[{i}]` is not a finite number"))),
            None => Ok(()),
        }
    };
    let l = &params.limits;
    check_finite("limits.position_lower", &l.position_lower)?;
    check_finite("limits.position_upper", &l.position_upper)?;
    check_finite("limits.velocity", &l.velocity)?;
    check_finite("limits.acceleration", &l.acceleration)?;
    check_finite("viscous_friction", &params.viscous_friction)?;
    check_finite("start_qa", &params.start_qa)?;
    for i in 0..NQ {
        if l.position_lower[i] >= l.position_upper[i] {
            return Err(p(format!(
                "limits: q{} lower {} must be below upper {}",
                i + 1,
                l.position_lower[i],
                l.position_upper[i]
            )));
        }
        if l.velocity[i] <= 0.0 {
            return Err(p(format!("limits.velocity[{i}] must be > 0")));
        }
    }
    if l.acceleration.iter().any(|&a| a <= 0.0) {
        return Err(p("limits.acceleration entries must be > 0".into()));
    }
    if !positive(params.sampling_time) {
        return Err(p(format!("sampling_time must be > 0 s, got {}", params.sampling_time)));
    }
    if !(params.gravity.is_finite() && params.gravity >= 0.0) {
        return Err(p(format!("gravity must be >= 0 m/s², got {}", params.gravity)));
    }

    let mut collision_bodies = Vec::new();
    for (name, cb) in &params.collision {
        let (frame_name, shape, only_with_log) = match cb {
            CollisionBodyFile::Box { frame, center, half_extents, only_with_log } => {
                if half_extents.iter().any(|h| !positive(*h)) {
                    return Err(p(format!("collision.{name}.half_extents must be > 0")));
                }
                (
                    frame,
                    CollisionShape::Box { center: (*center).into(), half_extents: (*half_extents).into() },
                    *only_with_log,
                )
            }
            CollisionBodyFile::Cylinder { frame, from, to, to_per_q4, radius, only_with_log } => {
                if !positive(*radius) {
                    return Err(p(format!("collision.{name}.radius must be > 0")));
                }
                (
                    frame,
                    CollisionShape::Cylinder {
                        from: (*from).into(),
                        to: (*to).into(),
                        to_per_q4: (*to_per_q4).into(),
                        radius: *radius,
                    },
                    *only_with_log,
                )
            }
        };
        let frame = frame_id(frame_name)
            .ok_or_else(|| p(format!("collision.{name}.frame: no link named '{frame_name}'")))?;
        collision_bodies.push(CollisionBody { name: name.clone(), frame, shape, only_with_log });
    }

    Ok(Model {
        name: robot.name.clone(),
        bodies,
        frames,
        dh_frames,
        gravity: Vector3::new(0.0, 0.0, -params.gravity),
        sampling_time: params.sampling_time,
        viscous_friction: params.viscous_friction.into(),
        limits: Limits {
            position_lower: l.position_lower.into(),
            position_upper: l.position_upper.into(),
            q5_relative_to_hanging: l.q5_relative_to_hanging,
            velocity: l.velocity.into(),
            acceleration: l.acceleration.into(),
        },
        start_qa: params.start_qa.into(),
        collision_bodies,
    })
}

//! What the 3D view shows, as meshes: the truck, the crane at a configuration (visual
//! shapes: slewing base, column, main boom, lift cylinder, jib with two telescope stages,
//! pendulum link, rotator, grapple with jaws), the scenario's wall or trees, the ground,
//! the goal marker, a translucent ghost crane at the goal, gripper paths and, on request,
//! the collision bodies. Geometry comes from core (DH frames, truck boxes, obstacles);
//! everything here is decoration of it. World frame, metres.

use super::mesh::Mesh;
use craneplan::Model;
use craneplan::collision::{CollisionChecker, CollisionOptions};
use craneplan::kinematics::dh_frames;
use craneplan::model::{Data, JointVector};
use craneplan::scene::{
    ObstacleKind, ObstacleShape, Obstacles, Scene, TREE_AREA_X, TREE_AREA_Y, TREE_HEIGHT, TREE_RADIUS,
    TRUCK_BOXES, WALL_CENTER_XY, WALL_SIZE_XY,
};
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// Linear-RGB colours (alpha 1 = opaque).
mod palette {
    pub const CRANE: [f32; 4] = [0.78, 0.36, 0.02, 1.0];
    pub const CRANE_DARK: [f32; 4] = [0.06, 0.06, 0.07, 1.0];
    pub const STEEL: [f32; 4] = [0.32, 0.33, 0.35, 1.0];
    pub const CHROME: [f32; 4] = [0.75, 0.76, 0.78, 1.0];
    pub const CAB: [f32; 4] = [0.55, 0.03, 0.02, 1.0];
    pub const GLASS: [f32; 4] = [0.02, 0.04, 0.07, 1.0];
    pub const CHASSIS: [f32; 4] = [0.05, 0.05, 0.06, 1.0];
    pub const BED: [f32; 4] = [0.20, 0.22, 0.25, 1.0];
    pub const TYRE: [f32; 4] = [0.015, 0.015, 0.015, 1.0];
    pub const WALL: [f32; 4] = [0.42, 0.41, 0.38, 1.0];
    pub const BARK: [f32; 4] = [0.20, 0.10, 0.04, 1.0];
    pub const LEAVES: [f32; 4] = [0.05, 0.22, 0.05, 1.0];
    pub const GROUND: [f32; 4] = [0.30, 0.32, 0.24, 0.0];
    pub const AREA: [f32; 4] = [0.55, 0.55, 0.15, 1.0];
    pub const GOAL_OK: [f32; 4] = [0.05, 0.75, 0.15, 1.0];
    pub const GOAL_BAD: [f32; 4] = [0.85, 0.05, 0.05, 1.0];
    pub const HANDLE: [f32; 4] = [0.95, 0.80, 0.05, 1.0];
    pub const INVALID: [f32; 4] = [0.85, 0.05, 0.05, 1.0];
    pub const GHOST: [f32; 4] = [0.25, 0.65, 1.0, 0.32];
    pub const COLLISION: [f32; 4] = [1.0, 0.15, 0.55, 0.35];
}

/// A gripper path to draw: world points (m) and linear RGB colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub points: Vec<V3>,
    pub color: [f32; 3],
}

/// Colour of a planner's path, in `PlannerKind` order: VP-STO blue, iLQR magenta,
/// via-point net orange, control net green, VP-STO hybrid cyan, iLQR hybrid dark red.
pub const PATH_COLORS: [[f32; 3]; 6] = [
    [0.05, 0.25, 0.95],
    [0.80, 0.05, 0.65],
    [0.95, 0.40, 0.02],
    [0.05, 0.55, 0.10],
    [0.02, 0.70, 0.80],
    [0.55, 0.05, 0.05],
];

/// Everything the view shows, as plain data (built by the CLI or the workbench).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    pub obstacles: Obstacles,
    /// Crane configuration drawn solid, q1..q7 (rad, m).
    pub q: JointVector,
    /// Draw the crane at `q` (off while playback shows the planners' cranes instead).
    pub show_crane: bool,
    /// Further cranes drawn solid in one colour each (playback: one per trajectory),
    /// configuration and linear RGB colour.
    pub cranes: Vec<(JointVector, [f32; 3])>,
    /// Configuration of the translucent ghost crane (the goal), if any.
    pub ghost_q: Option<JointVector>,
    /// Goal gripper point (world, m) and whether the goal is valid.
    pub goal: Option<(V3, bool)>,
    pub paths: Vec<Path>,
    /// Overlay the collision bodies of crane and obstacles.
    pub show_collision: bool,
    /// Draw the editing handles (wall top edge, tree area, goal height arrow).
    pub show_handles: bool,
    /// Trees drawn in the "invalid" colour (index), e.g. a tree on the truck.
    pub invalid_trees: Vec<usize>,
}

/// Opaque and translucent geometry of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneMesh {
    pub opaque: Mesh,
    pub translucent: Mesh,
}

impl SceneMesh {
    pub fn triangle_count(&self) -> usize {
        self.opaque.triangle_count() + self.translucent.triangle_count()
    }
}

pub use craneplan::kinematics::gripper_path;

pub fn build(model: &Model, spec: &SceneSpec) -> SceneMesh {
    let mut out = SceneMesh::default();
    ground(&mut out.opaque);
    truck(&mut out.opaque);
    obstacles(&mut out.opaque, spec);
    if spec.show_crane {
        crane(&mut out.opaque, model, &spec.q, None);
    }
    for (q, [r, g, b]) in &spec.cranes {
        crane(&mut out.opaque, model, q, Some([*r, *g, *b, 1.0]));
    }
    if let Some(q) = &spec.ghost_q {
        crane(&mut out.translucent, model, q, Some(palette::GHOST));
    }
    if let Some((p, ok)) = &spec.goal {
        goal_marker(&mut out.opaque, p, *ok, spec.show_handles);
    }
    for path in &spec.paths {
        let [r, g, b] = path.color;
        out.opaque.tube(&path.points, 0.04, [r, g, b, 1.0]);
    }
    if spec.show_collision {
        collision_bodies(&mut out.translucent, model, spec);
    }
    out
}

fn ground(m: &mut Mesh) {
    m.aabb([-30.0, -30.0, -0.05], [36.0, 34.0, 0.0], palette::GROUND);
}

/// The truck: chassis, wheels, bed, stakes, headboard, cab, outriggers, crane pedestal;
/// each part inside its collision box of SPEC §2.
fn truck(m: &mut Mesh) {
    let by = |name: &str| TRUCK_BOXES.iter().find(|b| b.name == name).copied();
    let lo_hi = |b: craneplan::scene::TruckBox| {
        let lo = [0, 1, 2].map(|i| b.center[i] - 0.5 * b.size[i]);
        let hi = [0, 1, 2].map(|i| b.center[i] + 0.5 * b.size[i]);
        (lo, hi)
    };
    let y0 = -0.35;
    // Chassis rails from behind the pedestal to the front bumper.
    for dy in [-0.45, 0.45] {
        m.aabb([-0.7, y0 + dy - 0.12, 0.62], [8.85, y0 + dy + 0.12, 0.9], palette::CHASSIS);
    }
    // Wheels: rear tandem and front axle.
    for x in [1.25, 2.55, 7.55] {
        for side in [-1.0, 1.0] {
            let y = y0 + side * 1.0;
            let (a, b) = (V3::new(x, y - 0.22 * side, 0.5), V3::new(x, y + 0.22 * side, 0.5));
            m.cylinder(&a, &b, 0.5, 20, palette::TYRE);
            m.cylinder(&b, &(b + V3::new(0.0, 0.02 * side, 0.0)), 0.28, 12, palette::STEEL);
        }
    }
    if let Some(b) = by("bed") {
        let (lo, hi) = lo_hi(b);
        m.aabb([lo[0], lo[1], hi[2] - 0.35], hi, palette::BED);
        m.aabb([lo[0] + 0.3, lo[1] + 0.3, lo[2]], [hi[0] - 0.3, hi[1] - 0.3, hi[2] - 0.35], palette::CHASSIS);
    }
    // Stake walls drawn as stakes (posts) — the collision box is the full wall.
    for name in ["left_stake_wall", "right_stake_wall"] {
        if let Some(b) = by(name) {
            let (lo, hi) = lo_hi(b);
            let n = 4;
            for k in 0..n {
                let x = lo[0] + 0.1 + (hi[0] - lo[0] - 0.2) * k as f64 / (n - 1) as f64;
                m.aabb([x - 0.07, lo[1] - 0.02, 1.42], [x + 0.07, hi[1] + 0.02, hi[2]], palette::STEEL);
            }
        }
    }
    if let Some(b) = by("headboard") {
        let (lo, hi) = lo_hi(b);
        m.aabb([lo[0] + 0.05, lo[1], 1.42], [hi[0] - 0.05, hi[1], hi[2]], palette::STEEL);
        for k in 1..6 {
            let z = 1.42 + (hi[2] - 1.42) * k as f64 / 6.0;
            m.aabb([lo[0] - 0.02, lo[1] + 0.05, z - 0.04], [lo[0], hi[1] - 0.05, z + 0.04], palette::CHASSIS);
        }
    }
    if let Some(b) = by("cab") {
        let (lo, hi) = lo_hi(b);
        let top = hi[2] - 0.25;
        m.aabb([lo[0] + 0.05, lo[1] + 0.05, 0.95], [hi[0] - 0.05, hi[1] - 0.05, top], palette::CAB);
        // Windscreen and side windows in the upper part.
        let wz = [top - 1.0, top - 0.15];
        m.aabb([hi[0] - 0.06, lo[1] + 0.2, wz[0]], [hi[0] - 0.02, hi[1] - 0.2, wz[1]], palette::GLASS);
        for (y_in, y_out) in [(lo[1] + 0.05, lo[1] + 0.02), (hi[1] - 0.05, hi[1] - 0.02)] {
            let (ya, yb) = if y_in < y_out { (y_in, y_out) } else { (y_out, y_in) };
            m.aabb([hi[0] - 1.1, ya, wz[0]], [hi[0] - 0.2, yb, wz[1]], palette::GLASS);
        }
        m.aabb([hi[0] - 0.05, lo[1] + 0.05, 0.8], [hi[0] + 0.1, hi[1] - 0.05, 1.15], palette::STEEL);
    }
    if let Some(b) = by("outrigger_beam") {
        let (lo, hi) = lo_hi(b);
        m.aabb([lo[0], lo[1] + 0.1, 1.0], [hi[0], hi[1] - 0.1, 1.6], palette::CRANE);
        for y in [lo[1] + 0.25, hi[1] - 0.25] {
            let top = V3::new(b.center[0], y, 1.1);
            m.cylinder(&top, &V3::new(b.center[0], y, 0.08), 0.09, 12, palette::CHROME);
            m.aabb([b.center[0] - 0.3, y - 0.3, 0.0], [b.center[0] + 0.3, y + 0.3, 0.08], palette::STEEL);
        }
    }
    if let Some(b) = by("crane_pedestal") {
        let (lo, hi) = lo_hi(b);
        m.aabb([lo[0] + 0.1, lo[1] + 0.1, 0.0], [hi[0] - 0.1, hi[1] - 0.1, hi[2] - 0.1], palette::CRANE);
        m.aabb([lo[0], lo[1], hi[2] - 0.1], hi, palette::CRANE_DARK);
    }
}

fn obstacles(m: &mut Mesh, spec: &SceneSpec) {
    match &spec.obstacles {
        Obstacles::None => {}
        Obstacles::Wall { height } => {
            let [cx, cy] = WALL_CENTER_XY;
            let [lx, ly] = WALL_SIZE_XY;
            m.aabb(
                [cx - lx / 2.0, cy - ly / 2.0, 0.0],
                [cx + lx / 2.0, cy + ly / 2.0, *height],
                palette::WALL,
            );
            // Courses of blocks, so that the height reads at a glance.
            let mut z = 0.5;
            while z < *height - 0.05 {
                m.aabb(
                    [cx - lx / 2.0 - 0.01, cy - ly / 2.0 - 0.01, z - 0.015],
                    [cx + lx / 2.0 + 0.01, cy + ly / 2.0 + 0.01, z + 0.015],
                    [0.25, 0.25, 0.23, 1.0],
                );
                z += 0.5;
            }
            if spec.show_handles {
                let a = V3::new(cx - lx / 2.0, cy, *height + 0.02);
                m.beam(&a, &(a + V3::new(lx, 0.0, 0.0)), &V3::z(), ly + 0.08, 0.08, palette::HANDLE);
            }
        }
        Obstacles::Trees { positions } => {
            if spec.show_handles {
                m.ground_rectangle(TREE_AREA_X, TREE_AREA_Y, 0.06, palette::AREA);
            }
            for (i, [x, y]) in positions.iter().enumerate() {
                let bark = if spec.invalid_trees.contains(&i) { palette::INVALID } else { palette::BARK };
                let base = V3::new(*x, *y, 0.0);
                m.cylinder(&base, &(base + V3::new(0.0, 0.0, TREE_HEIGHT)), TREE_RADIUS, 20, bark);
                // Crown above the trunk (decoration only: the obstacle is the trunk).
                for (z0, z1, r) in
                    [(TREE_HEIGHT - 0.6, TREE_HEIGHT + 2.2, 1.7), (TREE_HEIGHT + 1.0, TREE_HEIGHT + 3.4, 1.2)]
                {
                    m.frustum(
                        &(base + V3::new(0.0, 0.0, z0)),
                        &(base + V3::new(0.0, 0.0, z1)),
                        r,
                        0.0,
                        16,
                        palette::LEAVES,
                    );
                }
            }
        }
    }
}

/// The crane's visual shapes at configuration `q`; `tint` draws it in one colour (ghost).
fn crane(m: &mut Mesh, model: &Model, q: &JointVector, tint: Option<[f32; 4]>) {
    let mut data = Data::new(model);
    let k = dh_frames(model, &mut data, q);
    let c = |color: [f32; 4]| tint.unwrap_or(color);
    let p = |f: usize, x: f64, y: f64, z: f64| k[f].rot * V3::new(x, y, z) + k[f].trans;
    let axis = |f: usize, i: usize| k[f].rot.column(i).into_owned();

    // Slewing base on the pedestal, turning with q1.
    m.cylinder(&p(0, 0.0, 0.0, -0.1), &p(0, 0.0, 0.0, 0.35), 0.55, 24, c(palette::CRANE_DARK));
    // Column: from the slewing base up to the boom pivot (K1), in K1's plane.
    let col_bottom = p(1, 0.0, -2.3, 0.0);
    let col_top = p(1, 0.0, 0.12, 0.0);
    m.beam(&col_bottom, &col_top, &axis(1, 0), 0.5, 0.55, c(palette::CRANE));
    m.oriented_box(&p(1, 0.03, -0.91, -0.42), &k[1].rot, &V3::new(0.25, 0.3, 0.12), c(palette::STEEL));
    m.oriented_box(&p(1, -0.34, -0.74, 0.0), &k[1].rot, &V3::new(0.12, 0.25, 0.3), c(palette::STEEL));
    // Boom pivot pin (joint 2 axis = K1 z).
    m.cylinder(&p(1, 0.0, 0.0, -0.33), &p(1, 0.0, 0.0, 0.33), 0.14, 14, c(palette::CRANE_DARK));
    // Main boom from the pivot to the jib joint (K2 x axis), tapered box section.
    let boom_a = p(2, -3.6, 0.0, 0.0);
    let boom_mid = p(2, -1.4, 0.0, 0.0);
    let boom_b = p(2, 0.22, 0.0, 0.0);
    m.beam(&boom_a, &boom_mid, &axis(2, 1), 0.36, 0.46, c(palette::CRANE));
    m.beam(&boom_mid, &boom_b, &axis(2, 1), 0.32, 0.36, c(palette::CRANE));
    m.cylinder(&p(2, 0.0, 0.0, -0.25), &p(2, 0.0, 0.0, 0.25), 0.12, 14, c(palette::CRANE_DARK));
    // Lift cylinder: column → underside of the main boom.
    let lift_a = p(1, 0.32, -1.6, 0.0);
    let lift_b = p(2, -2.3, -0.28, 0.0);
    hydraulic(m, &lift_a, &lift_b, 0.11, tint);
    // Jib cylinder: top of the main boom → jib root.
    let jib_a = p(2, -1.5, 0.3, 0.0);
    let jib_b = p(3, 0.0, 0.32, -0.35);
    hydraulic(m, &jib_a, &jib_b, 0.08, tint);
    // Jib and two telescope stages along K3 z; each stage extends by q4.
    let q4 = q[3];
    let up3 = axis(3, 1);
    m.beam(&p(3, 0.0, 0.0, -0.5), &p(3, 0.0, 0.0, 0.38), &up3, 0.36, 0.40, c(palette::CRANE));
    m.beam(&p(3, 0.0, 0.0, -0.35), &p(3, 0.0, 0.0, q4 + 0.32), &up3, 0.29, 0.32, c(palette::CRANE));
    m.beam(&p(3, 0.0, 0.0, q4 - 0.2), &p(3, 0.0, 0.0, 2.0 * q4 + 0.28), &up3, 0.23, 0.25, c(palette::CRANE));
    // Pendulum link from the tip to the tilt joint, then shaft and rotator down to K8.
    let tip = k[5].trans;
    m.cylinder(&(tip + axis(5, 2) * 0.14), &(tip - axis(5, 2) * 0.14), 0.06, 10, c(palette::CRANE_DARK));
    m.cylinder(&tip, &k[6].trans, 0.045, 10, c(palette::CRANE_DARK));
    m.cylinder(
        &(k[7].trans - axis(7, 0) * 0.12),
        &(k[7].trans + axis(7, 0) * 0.12),
        0.05,
        10,
        c(palette::CRANE_DARK),
    );
    m.cylinder(&k[7].trans, &p(7, 0.0, 0.0, 0.3), 0.04, 10, c(palette::CHROME));
    m.cylinder(&p(7, 0.0, 0.0, 0.28), &p(8, 0.0, 0.0, -0.02), 0.13, 18, c(palette::CRANE_DARK));
    // Grapple head and the two jaws (pivot K9 → tip K10, pivot K11 → tip K12).
    let head_c = p(8, 0.0, 0.0, 0.09);
    m.oriented_box(&head_c, &k[8].rot, &V3::new(0.38, 0.17, 0.09), c(palette::STEEL));
    let centre = k[8].trans;
    for (pivot, tip) in [(k[9].trans, k[10].trans), (k[11].trans, k[12].trans)] {
        jaw(m, &centre, &pivot, &tip, c(palette::CRANE_DARK));
    }
}

/// A hydraulic cylinder: barrel from `a`, chrome rod to `b`.
fn hydraulic(m: &mut Mesh, a: &V3, b: &V3, r: f64, tint: Option<[f32; 4]>) {
    let mid = a + (b - a) * 0.55;
    m.cylinder(a, &mid, r, 12, tint.unwrap_or(palette::CRANE_DARK));
    m.cylinder(&(a + (b - a) * 0.5), b, r * 0.55, 10, tint.unwrap_or(palette::CHROME));
}

/// One curved grapple jaw (two tines) from its pivot to its tip, bulging away from the
/// grapple centre.
fn jaw(m: &mut Mesh, centre: &V3, pivot: &V3, tip: &V3, color: [f32; 4]) {
    let down = tip - pivot;
    let mut out = pivot - centre;
    out -= down * (out.dot(&down) / down.norm_squared());
    if out.norm() < 1e-9 {
        return;
    }
    let out = out.normalize();
    let across = down.cross(&out).normalize();
    let n = 6;
    let point = |s: f64| pivot + down * s + out * (0.24 * (std::f64::consts::PI * s).sin() - 0.1 * s * s);
    for tine in [-1.0, 1.0] {
        let shift = across * (0.13 * tine);
        for i in 0..n {
            let (a, b) = (point(i as f64 / n as f64) + shift, point((i + 1) as f64 / n as f64) + shift);
            m.beam(&a, &b, &out, 0.16, 0.05, color);
        }
    }
    m.cylinder(&(pivot - across * 0.25), &(pivot + across * 0.25), 0.05, 10, color);
}

fn goal_marker(m: &mut Mesh, p: &V3, ok: bool, handle: bool) {
    let color = if ok { palette::GOAL_OK } else { palette::GOAL_BAD };
    m.sphere(p, 0.16, color);
    let foot = V3::new(p.x, p.y, 0.0);
    m.cylinder(&foot, p, 0.025, 8, color);
    m.cylinder(&foot, &(foot + V3::new(0.0, 0.0, 0.025)), 0.35, 24, color);
    if handle {
        // Height handle: an arrow pair above and below the marker.
        let up = p + V3::new(0.0, 0.0, 0.3);
        m.frustum(&up, &(up + V3::new(0.0, 0.0, 0.3)), 0.12, 0.0, 12, palette::HANDLE);
        let dn = p - V3::new(0.0, 0.0, 0.3);
        m.frustum(&dn, &(dn - V3::new(0.0, 0.0, 0.3)), 0.12, 0.0, 12, palette::HANDLE);
    }
}

/// The collision bodies: the crane's (with the column) and every obstacle but the ground.
fn collision_bodies(m: &mut Mesh, model: &Model, spec: &SceneSpec) {
    let scene = Scene::new(&spec.obstacles);
    let mut checker = CollisionChecker::with_options(model, &scene, CollisionOptions { with_log: true });
    let mut data = Data::new(model);
    checker.update(model, &mut data, &spec.q);
    let shapes = (0..checker.crane_bodies().len())
        .map(|b| checker.body_world_shape(b))
        .chain(scene.obstacles.iter().filter(|o| o.kind != ObstacleKind::Ground).map(|o| (o.shape, o.pose)));
    for (shape, pose) in shapes {
        let rot: Matrix3<f64> = pose.rotation.to_rotation_matrix().into_inner();
        let c = pose.translation.vector;
        match shape {
            ObstacleShape::Box { half_extents } => {
                m.oriented_box(&c, &rot, &(half_extents + V3::repeat(0.005)), palette::COLLISION)
            }
            ObstacleShape::Cylinder { radius, half_height } => {
                let ax = rot.column(1).into_owned() * half_height;
                m.cylinder(&(c - ax), &(c + ax), radius + 0.005, 20, palette::COLLISION);
            }
            ObstacleShape::HalfSpace { .. } => {}
        }
    }
}

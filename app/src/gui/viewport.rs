//! The 3D view inside egui: the scene renderer runs in the paint callback's `prepare`
//! (own colour + depth target, so it works in a window, in kittest and everywhere egui's
//! pass has no depth buffer) and `paint` copies the image into the view's rectangle.
//!
//! Pointer: drag empty space to orbit (right/middle button: pan), wheel to zoom; click
//! the ground to put the goal there; drag the goal's arrows for its height, the wall's
//! yellow top edge for the wall height, a tree to move it.

use super::state::{Drag, State};
use crate::render::SceneMesh;
use crate::render::camera::ray_plane_z;
use crate::render::gpu::{Blit, Renderer};
use craneplan::scene::{Obstacles, TREE_HEIGHT, TREE_RADIUS, WALL_CENTER_XY, WALL_SIZE_XY};
use egui_wgpu::wgpu;
use nalgebra::{Point3, Vector3};
use std::sync::Arc;

/// GPU resources of the view, kept in egui-wgpu's callback resources.
#[derive(Debug)]
pub struct ViewResources {
    renderer: Renderer,
    blit: Blit,
    mesh_revision: Option<u64>,
}

/// Create the view's GPU resources for a render state (window or test harness).
pub fn register(render_state: &egui_wgpu::RenderState) {
    let resources = ViewResources {
        renderer: Renderer::new(&render_state.device),
        blit: Blit::new(&render_state.device, render_state.target_format),
        mesh_revision: None,
    };
    render_state.renderer.write().callback_resources.insert(resources);
}

struct ViewCallback {
    mesh: Arc<SceneMesh>,
    revision: u64,
    camera: crate::render::Camera,
    size: [u32; 2],
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(r) = resources.get_mut::<ViewResources>() else { return Vec::new() };
        if r.mesh_revision != Some(self.revision) {
            r.renderer.set_mesh(device, &self.mesh);
            r.mesh_revision = Some(self.revision);
        }
        r.renderer.render(device, queue, encoder, self.size, &self.camera);
        r.blit.bind(device, &r.renderer);
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(r) = resources.get::<ViewResources>() {
            r.blit.draw(pass);
        }
    }
}

type Ray = (Point3<f64>, Vector3<f64>);

fn ray_point_distance((o, d): &Ray, p: &Point3<f64>) -> f64 {
    let v = p - o;
    (v - d * v.dot(d).max(0.0)).norm()
}

/// Closest distance between a ray and a segment (sampled: accurate to a few cm here).
fn ray_segment_distance(ray: &Ray, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    (0..=40)
        .map(|i| ray_point_distance(ray, &(a + (b - a) * (i as f64 / 40.0))))
        .fold(f64::INFINITY, f64::min)
}

/// Intersection of a ray with the vertical plane through `p` with horizontal normal `n`.
fn ray_vertical_plane(ray: &Ray, p: &Point3<f64>, n: &Vector3<f64>) -> Option<Point3<f64>> {
    let (o, d) = ray;
    let denom = d.dot(n);
    if denom.abs() < 1e-6 {
        return None;
    }
    let t = (p - o).dot(n) / denom;
    (t > 0.0).then(|| o + d * t)
}

/// What a press at `ray` grabs.
fn pick(state: &State, ray: &Ray) -> Drag {
    let goal = state.goal.reached.unwrap_or(state.goal.target);
    if ray_point_distance(ray, &Point3::from(goal)) < 0.5 {
        return Drag::GoalHeight;
    }
    match state.obstacles() {
        Obstacles::Wall { height } => {
            let [cx, cy] = WALL_CENTER_XY;
            let a = Point3::new(cx - WALL_SIZE_XY[0] / 2.0, cy, *height);
            let b = Point3::new(cx + WALL_SIZE_XY[0] / 2.0, cy, *height);
            if ray_segment_distance(ray, &a, &b) < 0.35 {
                return Drag::WallTop;
            }
        }
        Obstacles::Trees { positions } => {
            for (i, [x, y]) in positions.iter().enumerate() {
                let a = Point3::new(*x, *y, 0.0);
                if ray_segment_distance(ray, &a, &Point3::new(*x, *y, TREE_HEIGHT)) < TREE_RADIUS + 0.1 {
                    return Drag::Tree(i);
                }
            }
        }
        Obstacles::None => {}
    }
    Drag::Camera
}

/// Where a world point (m) appears in the view rectangle `rect` (egui points).
pub fn world_to_screen(state: &State, rect: egui::Rect, p: &Vector3<f64>) -> Option<egui::Pos2> {
    let aspect = (rect.width() / rect.height().max(1.0)) as f64;
    state.camera.project(&Point3::from(*p), aspect).map(|[x, y]| {
        egui::pos2(
            rect.left() + ((x + 1.0) * 0.5) as f32 * rect.width(),
            rect.top() + ((1.0 - y) * 0.5) as f32 * rect.height(),
        )
    })
}

/// Draw the 3D view into the remaining space and handle its pointer input.
pub fn show(ui: &mut egui::Ui, state: &mut State, mesh: Arc<SceneMesh>) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    state.view_rect = Some(rect);
    let aspect = (rect.width() / rect.height().max(1.0)) as f64;
    let camera = state.camera;
    let ray_at = |pos: egui::Pos2| {
        let ndc = [
            ((pos.x - rect.left()) / rect.width() * 2.0 - 1.0) as f64,
            (1.0 - (pos.y - rect.top()) / rect.height() * 2.0) as f64,
        ];
        camera.ray(ndc, aspect)
    };

    if response.drag_started() {
        let origin = ui.input(|i| i.pointer.press_origin()).or(response.interact_pointer_pos());
        let primary = response.dragged_by(egui::PointerButton::Primary);
        state.drag = Some(match origin {
            Some(p) if primary => pick(state, &ray_at(p)),
            _ => Drag::Camera,
        });
    }
    if response.dragged() {
        let delta = response.drag_delta();
        let pointer = response.interact_pointer_pos();
        match (state.drag, pointer) {
            (Some(Drag::WallTop), Some(p)) => {
                let plane = Point3::new(WALL_CENTER_XY[0], WALL_CENTER_XY[1], 0.0);
                if let Some(hit) = ray_vertical_plane(&ray_at(p), &plane, &Vector3::y()) {
                    state.set_wall_height(hit.z);
                }
            }
            (Some(Drag::Tree(i)), Some(p)) => {
                if let Some(hit) = ray_plane_z(&ray_at(p).0, &ray_at(p).1, 0.0) {
                    state.set_tree(i, [hit.x, hit.y]);
                }
            }
            (Some(Drag::GoalHeight), Some(p)) => {
                let g = state.goal.target;
                let fwd = state.camera.target - state.camera.eye();
                let n = Vector3::new(fwd.x, fwd.y, 0.0);
                if n.norm() > 1e-6
                    && let Some(hit) = ray_vertical_plane(&ray_at(p), &Point3::from(g), &n.normalize())
                {
                    state.set_goal_target(Vector3::new(g.x, g.y, hit.z.max(0.0)));
                }
            }
            _ => {
                if response.dragged_by(egui::PointerButton::Primary) {
                    state.camera.orbit(-delta.x as f64 * 0.008, delta.y as f64 * 0.008);
                } else {
                    state
                        .camera
                        .pan(delta.x as f64 / rect.height() as f64, delta.y as f64 / rect.height() as f64);
                }
            }
        }
    }
    if response.drag_stopped() {
        state.drag = None;
    }
    if response.clicked()
        && let Some(p) = response.interact_pointer_pos()
    {
        let (o, d) = ray_at(p);
        if let Some(hit) = ray_plane_z(&o, &d, 0.0) {
            let z = state.goal.target.z;
            state.set_goal_target(Vector3::new(hit.x, hit.y, z));
        }
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            state.camera.zoom((-scroll as f64 * 0.002).exp());
        }
    }

    let ppp = ui.ctx().pixels_per_point();
    let size = [(rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32];
    let callback = ViewCallback { mesh: mesh.clone(), revision: state.revision, camera: state.camera, size };
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));

    // Invalid states, in place, with the reason.
    let painter = ui.painter_at(rect);
    let to_screen = |p: &Vector3<f64>| world_to_screen(state, rect, p);
    let warn = |at: egui::Pos2, text: &str| {
        let galley =
            painter.layout(text.to_string(), egui::FontId::proportional(13.0), egui::Color32::WHITE, 340.0);
        let r = egui::Rect::from_min_size(at + egui::vec2(14.0, -8.0), galley.size()).expand(4.0);
        let r = r.translate(egui::vec2(
            (rect.right() - r.right()).min(0.0),
            (rect.bottom() - r.bottom()).min(0.0),
        ));
        painter.rect_filled(r, 4.0, egui::Color32::from_rgba_unmultiplied(150, 10, 10, 225));
        painter.galley(r.min + egui::vec2(4.0, 4.0), galley, egui::Color32::WHITE);
    };
    if let Some(problem) = &state.goal.problem
        && let Some(at) = to_screen(&state.goal.reached.unwrap_or(state.goal.target))
    {
        warn(at, &format!("goal: {problem}"));
    }
    if let Some((problem, tree)) = &state.scene_problem {
        let at = match (tree, state.obstacles()) {
            (Some(i), Obstacles::Trees { positions }) => {
                positions.get(*i).and_then(|[x, y]| to_screen(&Vector3::new(*x, *y, TREE_HEIGHT * 0.5)))
            }
            _ => None,
        };
        warn(at.unwrap_or(rect.left_top() + egui::vec2(10.0, 10.0)), problem);
    }
    painter.text(
        rect.left_bottom() + egui::vec2(8.0, -8.0),
        egui::Align2::LEFT_BOTTOM,
        format!("{} triangles", mesh.triangle_count()),
        egui::FontId::monospace(11.0),
        egui::Color32::from_gray(40),
    );
}

//! Orbit camera around a target point: yaw (azimuth of the eye around the target, from
//! world +x towards +y), pitch (elevation) and distance; perspective projection with
//! wgpu's depth range [0, 1]. World frame, metres, radians.

use nalgebra::{Matrix4, Point3, Vector3, Vector4};

/// Named viewpoints (thesis Fig. 4.41 shows top and side views).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ViewPreset {
    /// Elevated three-quarter view from the obstacles' side.
    Iso,
    /// Straight down, truck along the image's x axis.
    Top,
    /// From the side of the truck opposite to the obstacles, nearly horizontal.
    Side,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Point orbited around, world, m.
    pub target: Point3<f64>,
    /// Azimuth of the eye seen from the target, rad (0 = eye on +x).
    pub yaw: f64,
    /// Elevation of the eye, rad, within ±89°.
    pub pitch: f64,
    /// Eye–target distance, m.
    pub distance: f64,
    /// Vertical field of view, rad.
    pub fov_y: f64,
}

const NEAR: f64 = 0.1;
const FAR: f64 = 200.0;
const MAX_PITCH: f64 = 89.5 * std::f64::consts::PI / 180.0;

impl Camera {
    pub fn preset(view: ViewPreset) -> Camera {
        let deg = std::f64::consts::PI / 180.0;
        let fov_y = 40.0 * deg;
        match view {
            ViewPreset::Iso => Camera {
                target: Point3::new(3.0, 2.0, 1.8),
                yaw: 125.0 * deg,
                pitch: 30.0 * deg,
                distance: 15.5,
                fov_y,
            },
            ViewPreset::Top => Camera {
                target: Point3::new(3.2, 1.8, 0.0),
                yaw: -90.0 * deg,
                pitch: MAX_PITCH,
                distance: 24.0,
                fov_y,
            },
            ViewPreset::Side => Camera {
                target: Point3::new(3.2, 0.0, 3.0),
                yaw: -90.0 * deg,
                pitch: 6.0 * deg,
                distance: 17.0,
                fov_y,
            },
        }
    }

    /// Eye position, world, m.
    pub fn eye(&self) -> Point3<f64> {
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        self.target + Vector3::new(cp * cy, cp * sy, sp) * self.distance
    }

    pub fn view(&self) -> Matrix4<f64> {
        Matrix4::look_at_rh(&self.eye(), &self.target, &Vector3::z())
    }

    /// Right-handed perspective mapping view depth [NEAR, FAR] to [0, 1].
    #[rustfmt::skip]
    pub fn projection(&self, aspect: f64) -> Matrix4<f64> {
        let f = 1.0 / (self.fov_y * 0.5).tan();
        let (n, fa) = (NEAR, FAR);
        Matrix4::new(
            f / aspect, 0.0, 0.0, 0.0,
            0.0, f, 0.0, 0.0,
            0.0, 0.0, fa / (n - fa), n * fa / (n - fa),
            0.0, 0.0, -1.0, 0.0,
        )
    }

    pub fn view_projection(&self, aspect: f64) -> Matrix4<f64> {
        self.projection(aspect) * self.view()
    }

    /// Turn by pixel-like deltas (rad).
    pub fn orbit(&mut self, d_yaw: f64, d_pitch: f64) {
        self.yaw += d_yaw;
        self.pitch = (self.pitch + d_pitch).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Move the target in the view plane by a fraction of the visible height.
    pub fn pan(&mut self, dx: f64, dy: f64) {
        let fwd = (self.target - self.eye()).normalize();
        let right = fwd.cross(&Vector3::z()).normalize();
        let up = right.cross(&fwd);
        let scale = 2.0 * self.distance * (self.fov_y * 0.5).tan();
        self.target += (-right * dx + up * dy) * scale;
    }

    /// Zoom by a factor (< 1 comes closer).
    pub fn zoom(&mut self, factor: f64) {
        self.distance = (self.distance * factor).clamp(1.0, 150.0);
    }

    /// World ray through a point given in normalised device coordinates (x right, y up,
    /// both in [-1, 1]): origin and unit direction.
    pub fn ray(&self, ndc: [f64; 2], aspect: f64) -> (Point3<f64>, Vector3<f64>) {
        let inv = self.view_projection(aspect).try_inverse().unwrap_or_else(Matrix4::identity);
        let unproject = |z: f64| {
            let p = inv * Vector4::new(ndc[0], ndc[1], z, 1.0);
            Point3::from(p.xyz() / p.w)
        };
        let (a, b) = (unproject(0.0), unproject(1.0));
        (a, (b - a).normalize())
    }

    /// Where a world point lands in normalised device coordinates; `None` behind the eye.
    pub fn project(&self, p: &Point3<f64>, aspect: f64) -> Option<[f64; 2]> {
        let c = self.view_projection(aspect) * p.to_homogeneous();
        (c.w > 1e-9).then(|| [c.x / c.w, c.y / c.w])
    }
}

/// Intersection of a ray with the horizontal plane z = `height`.
pub fn ray_plane_z(origin: &Point3<f64>, dir: &Vector3<f64>, height: f64) -> Option<Point3<f64>> {
    if dir.z.abs() < 1e-9 {
        return None;
    }
    let t = (height - origin.z) / dir.z;
    (t > 0.0).then(|| origin + dir * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_through_a_projected_point_passes_through_it() {
        for view in [ViewPreset::Iso, ViewPreset::Top, ViewPreset::Side] {
            let cam = Camera::preset(view);
            let p = Point3::new(4.0, 3.0, 1.0);
            let ndc = cam.project(&p, 16.0 / 9.0).unwrap();
            let (o, d) = cam.ray(ndc, 16.0 / 9.0);
            let off = (p - o) - d * (p - o).dot(&d);
            assert!(off.norm() < 1e-6, "{view:?}: {}", off.norm());
        }
    }
}

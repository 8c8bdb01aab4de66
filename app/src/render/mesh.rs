//! Triangle meshes built on the CPU: a few solid primitives (box, beam, frustum, sphere,
//! tube) in world coordinates, metres. Colours are linear RGB; alpha 1 = opaque lit solid,
//! alpha 0 = ground (the shader draws the grid), 0 < alpha < 1 = translucent (ghost and
//! collision-body overlays, drawn in a blended pass).

use nalgebra::{Matrix3, Vector3};

/// One vertex: position (world, m), unit normal, linear RGBA colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
}

/// Floats per vertex in the GPU buffer (position, normal, colour).
pub const VERTEX_FLOATS: usize = 10;

/// Indexed triangle list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

type V3 = Vector3<f64>;

fn f32x3(v: &V3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Two unit vectors perpendicular to `axis` (unit) and to each other.
fn basis_around(axis: &V3) -> (V3, V3) {
    let helper = if axis.z.abs() < 0.9 { V3::z() } else { V3::x() };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    (u, v)
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Append `other` (its indices re-based).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    fn vertex(&mut self, p: &V3, n: &V3, color: [f32; 4]) -> u32 {
        self.vertices.push(Vertex { position: f32x3(p), normal: f32x3(n), color });
        (self.vertices.len() - 1) as u32
    }

    fn quad(&mut self, corners: [V3; 4], n: &V3, color: [f32; 4]) {
        let i: Vec<u32> = corners.iter().map(|c| self.vertex(c, n, color)).collect();
        self.indices.extend_from_slice(&[i[0], i[1], i[2], i[0], i[2], i[3]]);
    }

    /// Box with centre `c`, axes = columns of `rot` (orthonormal), half extents `h`.
    pub fn oriented_box(&mut self, c: &V3, rot: &Matrix3<f64>, h: &V3, color: [f32; 4]) {
        let ax = [rot.column(0).into_owned(), rot.column(1).into_owned(), rot.column(2).into_owned()];
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            for s in [1.0, -1.0] {
                let n = ax[k] * s;
                let fc = c + n * h[k];
                let (a, b) = (ax[i] * h[i], ax[j] * h[j] * s);
                // Counter-clockwise seen from outside.
                self.quad([fc - a - b, fc + a - b, fc + a + b, fc - a + b], &n, color);
            }
        }
    }

    /// Axis-aligned box from its minimum and maximum corner.
    pub fn aabb(&mut self, lo: [f64; 3], hi: [f64; 3], color: [f32; 4]) {
        let c = (V3::from(lo) + V3::from(hi)) * 0.5;
        let h = (V3::from(hi) - V3::from(lo)) * 0.5;
        self.oriented_box(&c, &Matrix3::identity(), &h, color);
    }

    /// Rectangular beam from `a` to `b`, cross-section `width` (along the component of
    /// `up` perpendicular to the axis: `height`) metres.
    pub fn beam(&mut self, a: &V3, b: &V3, up: &V3, width: f64, height: f64, color: [f32; 4]) {
        let axis = b - a;
        let len = axis.norm();
        if len < 1e-9 {
            return;
        }
        let x = axis / len;
        let mut z = up - x * up.dot(&x);
        if z.norm() < 1e-9 {
            z = basis_around(&x).0;
        }
        let z = z.normalize();
        let y = z.cross(&x);
        let rot = Matrix3::from_columns(&[x, y, z]);
        self.oriented_box(&((a + b) * 0.5), &rot, &V3::new(len * 0.5, width * 0.5, height * 0.5), color);
    }

    /// Frustum (cylinder when `r0 == r1`, cone when `r1 == 0`) from `a` (radius `r0`) to
    /// `b` (radius `r1`), `segments` sides, with end caps.
    pub fn frustum(&mut self, a: &V3, b: &V3, r0: f64, r1: f64, segments: usize, color: [f32; 4]) {
        let axis = b - a;
        let len = axis.norm();
        if len < 1e-9 {
            return;
        }
        let w = axis / len;
        let (u, v) = basis_around(&w);
        let slope = (r0 - r1) / len;
        let base = self.vertices.len() as u32;
        for s in 0..=segments {
            let t = s as f64 / segments as f64 * std::f64::consts::TAU;
            let radial = u * t.cos() + v * t.sin();
            let n = (radial + w * slope).normalize();
            self.vertex(&(a + radial * r0), &n, color);
            self.vertex(&(b + radial * r1), &n, color);
        }
        for s in 0..segments as u32 {
            let i = base + 2 * s;
            self.indices.extend_from_slice(&[i, i + 2, i + 3, i, i + 3, i + 1]);
        }
        for (centre, r, n) in [(a, r0, -w), (b, r1, w)] {
            if r <= 0.0 {
                continue;
            }
            let c = self.vertex(centre, &n, color);
            let ring = self.vertices.len() as u32;
            for s in 0..segments {
                let t = s as f64 / segments as f64 * std::f64::consts::TAU;
                self.vertex(&(centre + (u * t.cos() + v * t.sin()) * r), &n, color);
            }
            for s in 0..segments as u32 {
                let (p, q) = (ring + s, ring + (s + 1) % segments as u32);
                if n.dot(&w) > 0.0 {
                    self.indices.extend_from_slice(&[c, p, q]);
                } else {
                    self.indices.extend_from_slice(&[c, q, p]);
                }
            }
        }
    }

    /// Cylinder of radius `r` from `a` to `b`.
    pub fn cylinder(&mut self, a: &V3, b: &V3, r: f64, segments: usize, color: [f32; 4]) {
        self.frustum(a, b, r, r, segments, color);
    }

    /// UV sphere.
    pub fn sphere(&mut self, c: &V3, r: f64, color: [f32; 4]) {
        let (rings, segs) = (10usize, 16usize);
        let base = self.vertices.len() as u32;
        for i in 0..=rings {
            let phi = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..=segs {
                let th = std::f64::consts::TAU * j as f64 / segs as f64;
                let n = V3::new(phi.sin() * th.cos(), phi.sin() * th.sin(), phi.cos());
                self.vertex(&(c + n * r), &n, color);
            }
        }
        let row = segs as u32 + 1;
        for i in 0..rings as u32 {
            for j in 0..segs as u32 {
                let p = base + i * row + j;
                self.indices.extend_from_slice(&[p, p + row, p + row + 1, p, p + row + 1, p + 1]);
            }
        }
    }

    /// A polyline as a chain of thin cylinders of radius `r`.
    pub fn tube(&mut self, points: &[V3], r: f64, color: [f32; 4]) {
        for w in points.windows(2) {
            self.cylinder(&w[0], &w[1], r, 6, color);
        }
        for p in points.iter().step_by(points.len().max(2) - 1) {
            self.sphere(p, r * 1.6, color);
        }
    }

    /// Flat rectangle outline on the ground (slightly above z = 0 to win the depth test),
    /// strips `width` metres wide.
    pub fn ground_rectangle(&mut self, x: [f64; 2], y: [f64; 2], width: f64, color: [f32; 4]) {
        let (z0, z1, w) = (0.0, 0.02, width * 0.5);
        self.aabb([x[0] - w, y[0] - w, z0], [x[1] + w, y[0] + w, z1], color);
        self.aabb([x[0] - w, y[1] - w, z0], [x[1] + w, y[1] + w, z1], color);
        self.aabb([x[0] - w, y[0] - w, z0], [x[0] + w, y[1] + w, z1], color);
        self.aabb([x[1] - w, y[0] - w, z0], [x[1] + w, y[1] + w, z1], color);
    }

    /// Vertex data as packed floats ([`VERTEX_FLOATS`] per vertex).
    pub fn vertex_floats(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.vertices.len() * VERTEX_FLOATS);
        for v in &self.vertices {
            out.extend_from_slice(&v.position);
            out.extend_from_slice(&v.normal);
            out.extend_from_slice(&v.color);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_faces_point_outwards() {
        let mut m = Mesh::default();
        m.aabb([0.0; 3], [1.0, 2.0, 3.0], [1.0; 4]);
        assert_eq!(m.triangle_count(), 12);
        for t in m.indices.chunks(3) {
            let p = |i: u32| V3::from(m.vertices[i as usize].position.map(f64::from));
            let n = (p(t[1]) - p(t[0])).cross(&(p(t[2]) - p(t[0])));
            let stored = V3::from(m.vertices[t[0] as usize].normal.map(f64::from));
            assert!(n.dot(&stored) > 0.0, "winding agrees with the normal");
        }
    }

    #[test]
    fn frustum_caps_point_outwards() {
        let mut m = Mesh::default();
        m.frustum(&V3::zeros(), &V3::new(0.0, 0.0, 2.0), 0.5, 0.3, 8, [1.0; 4]);
        for t in m.indices.chunks(3) {
            let p = |i: u32| V3::from(m.vertices[i as usize].position.map(f64::from));
            let n = (p(t[1]) - p(t[0])).cross(&(p(t[2]) - p(t[0])));
            let stored = V3::from(m.vertices[t[0] as usize].normal.map(f64::from));
            if n.norm() > 1e-9 {
                assert!(n.dot(&stored) > 0.0);
            }
        }
    }
}

//! Minimal spatial algebra (Featherstone / Pinocchio conventions) over a generic scalar.
//!
//! Motion and force vectors are split as `[linear; angular]`, both expressed in one frame
//! and taken at that frame's origin. [`Se3`] `aMb` maps coordinates of frame b into frame
//! a: `x_a = rot * x_b + trans`. The algebra is generic over [`Real`] so that the same
//! dynamics code runs on `f64` and on dual numbers (exact Jacobians for the planners).

use nalgebra::{Matrix3, RealField, Vector3};

/// Scalar type of kinematics and dynamics: `f64`, or a forward-mode dual number.
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// Lift an `f64` constant into the scalar type.
#[inline]
pub fn real<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Rigid transform `aMb` (rotation matrix and translation, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3<T: Real = f64> {
    /// Rotation of frame b's axes expressed in frame a.
    pub rot: Matrix3<T>,
    /// Origin of frame b expressed in frame a, metres.
    pub trans: Vector3<T>,
}

impl<T: Real> Se3<T> {
    pub fn identity() -> Self {
        Self { rot: Matrix3::identity(), trans: Vector3::zeros() }
    }

    pub fn new(rot: Matrix3<T>, trans: Vector3<T>) -> Self {
        Self { rot, trans }
    }

    /// Rotation by `angle` (rad) about a unit `axis` (Rodrigues).
    pub fn rotation(axis: &Vector3<f64>, angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let k = axis.cast::<T>().cross_matrix();
        let rot = Matrix3::identity() + k * s + k * k * (T::one() - c);
        Self { rot, trans: Vector3::zeros() }
    }

    /// Translation by `dist` (m) along a unit `axis`.
    pub fn translation(axis: &Vector3<f64>, dist: T) -> Self {
        Self { rot: Matrix3::identity(), trans: axis.cast::<T>() * dist }
    }

    /// Composition `aMc = aMb * bMc`.
    #[inline]
    pub fn compose(&self, other: &Se3<T>) -> Se3<T> {
        Se3 { rot: self.rot * other.rot, trans: self.rot * other.trans + self.trans }
    }

    pub fn inverse(&self) -> Se3<T> {
        let rt = self.rot.transpose();
        Se3 { rot: rt, trans: -(rt * self.trans) }
    }

    /// A point of frame b, expressed in frame a.
    #[inline]
    pub fn transform_point(&self, p: &Vector3<T>) -> Vector3<T> {
        self.rot * p + self.trans
    }

    /// Motion of b (in b) expressed in a.
    #[inline]
    pub fn act_motion(&self, m: &Motion<T>) -> Motion<T> {
        let ang = self.rot * m.ang;
        Motion { lin: self.rot * m.lin + self.trans.cross(&ang), ang }
    }

    /// Motion given in a, expressed in b.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion<T>) -> Motion<T> {
        let rt = self.rot.transpose();
        Motion { lin: rt * (m.lin - self.trans.cross(&m.ang)), ang: rt * m.ang }
    }

    /// Force of b (in b) expressed in a.
    #[inline]
    pub fn act_force(&self, f: &Force<T>) -> Force<T> {
        let lin = self.rot * f.lin;
        Force { lin, ang: self.rot * f.ang + self.trans.cross(&lin) }
    }
}

impl Se3<f64> {
    /// Lift an `f64` transform into the scalar type `T`.
    pub fn lift<T: Real>(&self) -> Se3<T> {
        Se3 { rot: self.rot.map(real), trans: self.trans.map(real) }
    }

    /// URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let rot = nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Se3 { rot: *rot.matrix(), trans: Vector3::from(xyz) }
    }

    /// As an `Isometry3` (for parry3d).
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let rot = nalgebra::UnitQuaternion::from_matrix(&self.rot);
        nalgebra::Isometry3::from_parts(self.trans.into(), rot)
    }
}

/// Spatial motion vector (velocity or acceleration), `[linear; angular]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<T: Real = f64> {
    pub lin: Vector3<T>,
    pub ang: Vector3<T>,
}

impl<T: Real> Motion<T> {
    pub fn zero() -> Self {
        Self { lin: Vector3::zeros(), ang: Vector3::zeros() }
    }

    /// Motion cross product `self × m`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion { lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang), ang: self.ang.cross(&m.ang) }
    }

    /// Force cross product `self ×* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        Force { lin: self.ang.cross(&f.lin), ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin) }
    }

    #[inline]
    pub fn scale(&self, s: T) -> Motion<T> {
        Motion { lin: self.lin * s, ang: self.ang * s }
    }

    #[inline]
    pub fn add(&self, o: &Motion<T>) -> Motion<T> {
        Motion { lin: self.lin + o.lin, ang: self.ang + o.ang }
    }

    /// Power pairing `m · f`.
    #[inline]
    pub fn dot(&self, f: &Force<T>) -> T {
        self.lin.dot(&f.lin) + self.ang.dot(&f.ang)
    }
}

/// Spatial force vector, `[force; moment]` (N, N m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<T: Real = f64> {
    pub lin: Vector3<T>,
    pub ang: Vector3<T>,
}

impl<T: Real> Force<T> {
    pub fn zero() -> Self {
        Self { lin: Vector3::zeros(), ang: Vector3::zeros() }
    }

    #[inline]
    pub fn add(&self, o: &Force<T>) -> Force<T> {
        Force { lin: self.lin + o.lin, ang: self.ang + o.ang }
    }
}

/// Rigid-body inertia: mass (kg), centre of mass (m) and rotational inertia about the
/// centre of mass (kg m²), all in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<T: Real = f64> {
    pub mass: T,
    pub com: Vector3<T>,
    pub rot_inertia: Matrix3<T>,
}

impl<T: Real> Inertia<T> {
    pub fn zero() -> Self {
        Self { mass: T::zero(), com: Vector3::zeros(), rot_inertia: Matrix3::zeros() }
    }

    /// Momentum `I · v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion<T>) -> Force<T> {
        let lin = (v.lin - self.com.cross(&v.ang)) * self.mass;
        Force { lin, ang: self.rot_inertia * v.ang + self.com.cross(&lin) }
    }

    /// The same inertia seen from frame a, given `aMb` and this inertia in b.
    pub fn transformed(&self, a_m_b: &Se3<T>) -> Inertia<T> {
        Inertia {
            mass: self.mass,
            com: a_m_b.transform_point(&self.com),
            rot_inertia: a_m_b.rot * self.rot_inertia * a_m_b.rot.transpose(),
        }
    }

    /// Sum of two inertias given in the same frame (parallel-axis theorem).
    pub fn added(&self, o: &Inertia<T>) -> Inertia<T> {
        let mass = self.mass + o.mass;
        if mass == T::zero() {
            return Inertia::zero();
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |m: T, d: Vector3<T>| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * m;
        let rot_inertia =
            self.rot_inertia + o.rot_inertia + shift(self.mass, self.com - com) + shift(o.mass, o.com - com);
        Inertia { mass, com, rot_inertia }
    }
}

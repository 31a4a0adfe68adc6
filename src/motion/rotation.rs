//! Rotations: unit quaternions, Euler angles in any order, 3×3 matrices, spherical interpolation.
//!
//! Conventions: right-handed, column vectors, `a * b` applies `b` first. BVH Euler channels
//! `A B C` mean the local rotation `R = R_A · R_B · R_C` (intrinsic, in listed order).

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// Euler order as the BVH channels list the axes, e.g. `[Z, Y, X]` for
/// `Zrotation Yrotation Xrotation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EulerOrder(pub [Axis; 3]);

/// A unit quaternion `w + xi + yj + zk`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quat {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Quat {
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
}

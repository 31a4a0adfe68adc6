//! Rotations: unit quaternions, Euler angles in any order, 3×3 matrices, spherical interpolation.
//!
//! Conventions: right-handed, column vectors, `a * b` applies `b` first. BVH Euler channels
//! `A B C` mean the local rotation `R = R_A · R_B · R_C` (intrinsic, in listed order).
//! Euler angles are in degrees (as BVH stores them); axis-angle takes radians.

use std::ops::{Mul, Neg};

/// A 3×3 matrix, `m[row][col]`.
pub type Mat3 = [[f64; 3]; 3];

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

    pub fn unit(self) -> [f64; 3] {
        let mut v = [0.0; 3];
        v[self.index()] = 1.0;
        v
    }

    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Euler order as the BVH channels list the axes, e.g. `[Z, Y, X]` for
/// `Zrotation Yrotation Xrotation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EulerOrder(pub [Axis; 3]);

impl EulerOrder {
    pub const XYZ: EulerOrder = EulerOrder([Axis::X, Axis::Y, Axis::Z]);
    pub const XZY: EulerOrder = EulerOrder([Axis::X, Axis::Z, Axis::Y]);
    pub const YXZ: EulerOrder = EulerOrder([Axis::Y, Axis::X, Axis::Z]);
    pub const YZX: EulerOrder = EulerOrder([Axis::Y, Axis::Z, Axis::X]);
    pub const ZXY: EulerOrder = EulerOrder([Axis::Z, Axis::X, Axis::Y]);
    pub const ZYX: EulerOrder = EulerOrder([Axis::Z, Axis::Y, Axis::X]);
    /// The six Tait-Bryan orders.
    pub const ALL: [EulerOrder; 6] = [
        Self::XYZ,
        Self::XZY,
        Self::YXZ,
        Self::YZX,
        Self::ZXY,
        Self::ZYX,
    ];

    /// Whether angles in this order describe every rotation: consecutive axes must differ
    /// (Tait-Bryan `XYZ`… or proper Euler `XYX`…).
    pub fn is_valid(self) -> bool {
        let [a, b, c] = self.0;
        a != b && b != c
    }
}

/// A unit quaternion `w + xi + yj + zk`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quat {
    pub w: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Default for Quat {
    fn default() -> Self {
        Quat::IDENTITY
    }
}

impl Mul for Quat {
    type Output = Quat;

    /// Hamilton product: `(a * b).rotate(v) == a.rotate(b.rotate(v))`.
    fn mul(self, b: Quat) -> Quat {
        let a = self;
        Quat {
            w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        }
    }
}

impl Neg for Quat {
    type Output = Quat;

    /// `-q`: the same rotation.
    fn neg(self) -> Quat {
        Quat::new(-self.w, -self.x, -self.y, -self.z)
    }
}

impl Quat {
    pub const IDENTITY: Quat = Quat {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    pub fn new(w: f64, x: f64, y: f64, z: f64) -> Quat {
        Quat { w, x, y, z }
    }

    pub fn conjugate(self) -> Quat {
        Quat::new(self.w, -self.x, -self.y, -self.z)
    }

    /// The inverse; for a unit quaternion the conjugate. A zero quaternion gives identity.
    pub fn inverse(self) -> Quat {
        let n2 = self.dot(self);
        if n2 <= f64::MIN_POSITIVE {
            return Quat::IDENTITY;
        }
        let c = self.conjugate();
        Quat::new(c.w / n2, c.x / n2, c.y / n2, c.z / n2)
    }

    pub fn dot(self, o: Quat) -> f64 {
        self.w * o.w + self.x * o.x + self.y * o.y + self.z * o.z
    }

    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }

    /// Scaled to unit length; a zero (or non-finite) quaternion gives identity.
    pub fn normalize(self) -> Quat {
        let n = self.norm();
        if !n.is_finite() || n <= f64::MIN_POSITIVE {
            return Quat::IDENTITY;
        }
        Quat::new(self.w / n, self.x / n, self.y / n, self.z / n)
    }

    /// The representative with `w >= 0`.
    pub fn canonical(self) -> Quat {
        if self.w < 0.0 {
            -self
        } else {
            self
        }
    }

    /// Rotation by `radians` about `axis` (need not be unit; a zero axis gives identity).
    pub fn from_axis_angle(axis: [f64; 3], radians: f64) -> Quat {
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        if n <= f64::MIN_POSITIVE {
            return Quat::IDENTITY;
        }
        let (s, c) = (radians * 0.5).sin_cos();
        Quat::new(c, axis[0] / n * s, axis[1] / n * s, axis[2] / n * s)
    }

    /// Rotation by `degrees` about a coordinate axis.
    pub fn about(axis: Axis, degrees: f64) -> Quat {
        Quat::from_axis_angle(axis.unit(), degrees.to_radians())
    }

    /// `R_A(a0) · R_B(a1) · R_C(a2)` for order `A B C`, angles in degrees in listed order.
    pub fn from_euler(order: EulerOrder, degrees: [f64; 3]) -> Quat {
        let [a, b, c] = order.0;
        Quat::about(a, degrees[0]) * Quat::about(b, degrees[1]) * Quat::about(c, degrees[2])
    }

    /// Angles in degrees, in listed order, such that `from_euler(order, angles)` is this
    /// rotation. The middle angle is in [-90, 90] (Tait-Bryan) or [0, 180] (proper Euler); at
    /// gimbal lock the last angle is 0. An order with equal consecutive axes (not
    /// [`EulerOrder::is_valid`]) cannot describe all rotations and gives the nearest it can.
    pub fn to_euler(self, order: EulerOrder) -> [f64; 3] {
        let m = self.to_matrix();
        let [a, b, c] = order.0;
        let (i, j) = (a.index(), b.index());
        let angles = if a == c && a != b {
            proper_euler(&m, i, j)
        } else {
            tait_bryan(&m, i, j, c.index())
        };
        angles.map(f64::to_degrees)
    }

    pub fn to_matrix(self) -> Mat3 {
        let q = self.normalize();
        let (w, x, y, z) = (q.w, q.x, q.y, q.z);
        [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ]
    }

    /// The rotation of a 3×3 matrix (Shepperd's method: pivot on the largest of the trace and
    /// the diagonal, so no division by a small number). A matrix that is not quite orthonormal
    /// gives a nearby rotation; the result is normalised and has `w >= 0`.
    pub fn from_matrix(m: &Mat3) -> Quat {
        let trace = m[0][0] + m[1][1] + m[2][2];
        let q = if trace >= m[0][0] && trace >= m[1][1] && trace >= m[2][2] {
            let s = 2.0 * (1.0 + trace).max(0.0).sqrt();
            Quat::new(
                0.25 * s,
                (m[2][1] - m[1][2]) / s,
                (m[0][2] - m[2][0]) / s,
                (m[1][0] - m[0][1]) / s,
            )
        } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
            let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).max(0.0).sqrt();
            Quat::new(
                (m[2][1] - m[1][2]) / s,
                0.25 * s,
                (m[0][1] + m[1][0]) / s,
                (m[0][2] + m[2][0]) / s,
            )
        } else if m[1][1] >= m[2][2] {
            let s = 2.0 * (1.0 - m[0][0] + m[1][1] - m[2][2]).max(0.0).sqrt();
            Quat::new(
                (m[0][2] - m[2][0]) / s,
                (m[0][1] + m[1][0]) / s,
                0.25 * s,
                (m[1][2] + m[2][1]) / s,
            )
        } else {
            let s = 2.0 * (1.0 - m[0][0] - m[1][1] + m[2][2]).max(0.0).sqrt();
            Quat::new(
                (m[1][0] - m[0][1]) / s,
                (m[0][2] + m[2][0]) / s,
                (m[1][2] + m[2][1]) / s,
                0.25 * s,
            )
        };
        q.normalize().canonical()
    }

    /// The rotation nearest to an arbitrary 3×3 matrix (the orthogonal factor of its polar
    /// decomposition, by Higham's iteration), for matrices such as a network's output that are
    /// only roughly orthonormal. A singular or reflecting matrix falls back to
    /// [`from_matrix`](Self::from_matrix) of the matrix as given.
    pub fn from_matrix_nearest(m: &Mat3) -> Quat {
        let mut x = *m;
        for _ in 0..30 {
            let d = det(&x);
            if !d.is_finite() || d <= 1e-9 {
                return Quat::from_matrix(m);
            }
            // X ← (X + X⁻ᵀ) / 2; X⁻ᵀ is the cofactor matrix over the determinant.
            let mut next = x;
            let mut change = 0.0f64;
            for r in 0..3 {
                for c in 0..3 {
                    let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
                    let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
                    let cofactor = x[r1][c1] * x[r2][c2] - x[r1][c2] * x[r2][c1];
                    next[r][c] = 0.5 * (x[r][c] + cofactor / d);
                    change = change.max((next[r][c] - x[r][c]).abs());
                }
            }
            x = next;
            if change < 1e-13 {
                break;
            }
        }
        Quat::from_matrix(&x)
    }

    /// `R v`.
    pub fn rotate(self, v: [f64; 3]) -> [f64; 3] {
        // v' = v + 2w (u × v) + 2 u × (u × v), u the vector part.
        let u = [self.x, self.y, self.z];
        let t = cross(u, v).map(|c| 2.0 * c);
        let ut = cross(u, t);
        [
            v[0] + self.w * t[0] + ut[0],
            v[1] + self.w * t[1] + ut[1],
            v[2] + self.w * t[2] + ut[2],
        ]
    }

    /// Spherical interpolation along the shorter arc: `t = 0` gives `self`, `t = 1` gives `to`
    /// (possibly as `-to`, the same rotation).
    pub fn slerp(self, to: Quat, t: f64) -> Quat {
        let mut b = to;
        let mut d = self.dot(b);
        if d < 0.0 {
            b = -b;
            d = -d;
        }
        if d > 0.9995 {
            return Quat::new(
                self.w + (b.w - self.w) * t,
                self.x + (b.x - self.x) * t,
                self.y + (b.y - self.y) * t,
                self.z + (b.z - self.z) * t,
            )
            .normalize();
        }
        let theta = d.min(1.0).acos();
        let sin = theta.sin();
        let wa = ((1.0 - t) * theta).sin() / sin;
        let wb = (t * theta).sin() / sin;
        Quat::new(
            wa * self.w + wb * b.w,
            wa * self.x + wb * b.x,
            wa * self.y + wb * b.y,
            wa * self.z + wb * b.z,
        )
        .normalize()
    }

    /// The angle of the rotation taking `self` to `other`, in degrees, in [0, 180].
    pub fn angle_between(self, other: Quat) -> f64 {
        let d = self.conjugate() * other;
        let v = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        (2.0 * v.atan2(d.w.abs())).to_degrees()
    }
}

pub fn det(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// +1 when `(i, j, k)` is an even permutation of `(0, 1, 2)`, else -1.
fn parity(i: usize, j: usize) -> f64 {
    if (j + 3 - i) % 3 == 1 {
        1.0
    } else {
        -1.0
    }
}

/// Radians for `R = R_i(α) R_j(β) R_k(γ)`, `i, j, k` distinct.
fn tait_bryan(m: &Mat3, i: usize, j: usize, k: usize) -> [f64; 3] {
    let s = parity(i, j);
    let cos_b = (m[i][i] * m[i][i] + m[i][j] * m[i][j]).sqrt();
    let beta = (s * m[i][k]).atan2(cos_b);
    if cos_b > 1e-9 {
        let alpha = (-s * m[j][k]).atan2(m[k][k]);
        let gamma = (-s * m[i][j]).atan2(m[i][i]);
        [alpha, beta, gamma]
    } else {
        // Gimbal lock: R = R_i(α) R_j(β) with γ = 0, and R e_j = R_i(α) e_j.
        let alpha = (s * m[k][j]).atan2(m[j][j]);
        [alpha, beta, 0.0]
    }
}

/// Radians for `R = R_i(α) R_j(β) R_i(γ)`, `i != j`.
fn proper_euler(m: &Mat3, i: usize, j: usize) -> [f64; 3] {
    let k = 3 - i - j;
    let s = parity(i, j);
    let sin_b = (m[i][j] * m[i][j] + m[i][k] * m[i][k]).sqrt();
    let beta = sin_b.atan2(m[i][i]);
    if sin_b > 1e-9 {
        let alpha = m[j][i].atan2(-s * m[k][i]);
        let gamma = m[i][j].atan2(s * m[i][k]);
        [alpha, beta, gamma]
    } else {
        // β is 0 or 180°: only α ± γ is defined; take γ = 0, R = R_i(α) R_j(β).
        let alpha = (s * m[k][j]).atan2(m[j][j]);
        [alpha, beta, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn same_rotation(a: Quat, b: Quat) -> bool {
        a.angle_between(b) < 1e-7
    }

    /// A deterministic spread of angles including gimbal-ish middle angles.
    fn sample_angles() -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let values = [
            -179.0, -135.5, -90.0, -45.0, -0.1, 0.0, 12.3, 60.0, 90.0, 170.0,
        ];
        let middles = [
            -90.0, -89.9999, -89.0, -30.0, 0.0, 1e-5, 45.0, 89.0, 89.9999, 90.0,
        ];
        for &a in &values {
            for &b in &middles {
                for &c in &values {
                    out.push([a, b, c]);
                }
            }
        }
        out
    }

    #[test]
    fn single_axis_rotations_match_right_hand_rule() {
        let x90 = Quat::about(Axis::X, 90.0);
        let v = x90.rotate([0.0, 1.0, 0.0]);
        assert!(close(v[2], 1.0, 1e-12) && close(v[1], 0.0, 1e-12));
        let y90 = Quat::about(Axis::Y, 90.0);
        let v = y90.rotate([0.0, 0.0, 1.0]);
        assert!(close(v[0], 1.0, 1e-12));
        let z90 = Quat::about(Axis::Z, 90.0);
        let v = z90.rotate([1.0, 0.0, 0.0]);
        assert!(close(v[1], 1.0, 1e-12));
    }

    #[test]
    fn product_applies_right_factor_first() {
        let a = Quat::about(Axis::Z, 90.0);
        let b = Quat::about(Axis::X, 90.0);
        let v = [0.0, 1.0, 0.0];
        let lhs = (a * b).rotate(v);
        let rhs = a.rotate(b.rotate(v));
        for i in 0..3 {
            assert!(close(lhs[i], rhs[i], 1e-12));
        }
        // X by 90 takes +Y to +Z; Z leaves +Z.
        assert!(close(lhs[2], 1.0, 1e-12));
    }

    #[test]
    fn from_euler_is_product_in_listed_order() {
        let q = Quat::from_euler(EulerOrder::ZYX, [30.0, -20.0, 70.0]);
        let p =
            Quat::about(Axis::Z, 30.0) * Quat::about(Axis::Y, -20.0) * Quat::about(Axis::X, 70.0);
        assert!(same_rotation(q, p));
    }

    #[test]
    fn euler_round_trip_all_tait_bryan_orders() {
        for order in EulerOrder::ALL {
            for angles in sample_angles() {
                let q = Quat::from_euler(order, angles);
                let back = q.to_euler(order);
                let q2 = Quat::from_euler(order, back);
                assert!(
                    q.angle_between(q2) < 1e-6,
                    "{order:?} {angles:?} -> {back:?}: {}",
                    q.angle_between(q2)
                );
                assert!(back[1] >= -90.0 - 1e-9 && back[1] <= 90.0 + 1e-9);
            }
        }
    }

    #[test]
    fn euler_round_trip_recovers_angles_away_from_gimbal() {
        for order in EulerOrder::ALL {
            let angles = [35.0, -25.0, 110.0];
            let back = Quat::from_euler(order, angles).to_euler(order);
            for i in 0..3 {
                assert!(close(back[i], angles[i], 1e-9), "{order:?}: {back:?}");
            }
        }
    }

    #[test]
    fn euler_round_trip_proper_orders() {
        use Axis::*;
        let orders = [
            [X, Y, X],
            [X, Z, X],
            [Y, X, Y],
            [Y, Z, Y],
            [Z, X, Z],
            [Z, Y, Z],
        ];
        for axes in orders {
            let order = EulerOrder(axes);
            assert!(order.is_valid());
            for angles in sample_angles() {
                let q = Quat::from_euler(order, angles);
                let q2 = Quat::from_euler(order, q.to_euler(order));
                assert!(q.angle_between(q2) < 1e-6, "{order:?} {angles:?}");
            }
            let angles = [35.0, 25.0, -110.0];
            let back = Quat::from_euler(order, angles).to_euler(order);
            for i in 0..3 {
                assert!(close(back[i], angles[i], 1e-9), "{order:?}: {back:?}");
            }
        }
    }

    #[test]
    fn matrix_round_trip_and_orthonormality() {
        for angles in sample_angles() {
            let q = Quat::from_euler(EulerOrder::YXZ, angles);
            let m = q.to_matrix();
            for r in 0..3 {
                for c in 0..3 {
                    let d: f64 = (0..3).map(|k| m[r][k] * m[c][k]).sum();
                    assert!(close(d, if r == c { 1.0 } else { 0.0 }, 1e-12));
                }
            }
            let back = Quat::from_matrix(&m);
            assert!(same_rotation(q, back), "{angles:?}");
            assert!(back.w >= 0.0);
        }
        // 180° rotations exercise the non-trace pivots.
        for axis in [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 0.0],
        ] {
            let q = Quat::from_axis_angle(axis, std::f64::consts::PI);
            assert!(same_rotation(q, Quat::from_matrix(&q.to_matrix())));
        }
    }

    #[test]
    fn matrix_matches_rotate() {
        let q = Quat::from_euler(EulerOrder::XZY, [10.0, 50.0, -80.0]);
        let m = q.to_matrix();
        let v = [0.3, -1.2, 2.0];
        let r = q.rotate(v);
        for i in 0..3 {
            let mv: f64 = (0..3).map(|k| m[i][k] * v[k]).sum();
            assert!(close(mv, r[i], 1e-12));
        }
    }

    #[test]
    fn from_matrix_of_a_perturbed_matrix_is_near() {
        let q = Quat::from_euler(EulerOrder::XYZ, [20.0, 30.0, 40.0]);
        let mut m = q.to_matrix();
        m[0][1] += 1e-4;
        m[2][2] -= 1e-4;
        let back = Quat::from_matrix(&m);
        assert!((back.norm() - 1.0).abs() < 1e-12);
        assert!(q.angle_between(back) < 0.05);
    }

    #[test]
    fn nearest_rotation_of_a_noisy_or_scaled_matrix() {
        let q = Quat::from_euler(EulerOrder::ZYX, [40.0, -30.0, 120.0]);
        let mut m = q.to_matrix();
        for row in m.iter_mut() {
            for v in row.iter_mut() {
                *v *= 1.7;
            }
        }
        assert!(q.angle_between(Quat::from_matrix_nearest(&m)) < 1e-9);
        let mut noisy = q.to_matrix();
        noisy[0][1] += 0.05;
        noisy[1][2] -= 0.04;
        noisy[2][0] += 0.03;
        let near = Quat::from_matrix_nearest(&noisy);
        assert!(q.angle_between(near) < 5.0);
        // The polar factor is at least as close (Frobenius) as Shepperd's reading.
        let frob = |a: &Mat3| -> f64 {
            (0..3)
                .flat_map(|r| (0..3).map(move |c| (r, c)))
                .map(|(r, c)| (a[r][c] - noisy[r][c]).powi(2))
                .sum()
        };
        let shepperd = Quat::from_matrix(&noisy).to_matrix();
        assert!(frob(&near.to_matrix()) <= frob(&shepperd) + 1e-12);
        let zero = [[0.0; 3]; 3];
        assert!((Quat::from_matrix_nearest(&zero).norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn inverse_and_conjugate() {
        let q = Quat::from_euler(EulerOrder::ZXY, [33.0, 44.0, 55.0]);
        assert!(same_rotation(q * q.inverse(), Quat::IDENTITY));
        assert!(same_rotation(q.conjugate() * q, Quat::IDENTITY));
        let scaled = Quat::new(2.0 * q.w, 2.0 * q.x, 2.0 * q.y, 2.0 * q.z);
        let p = scaled * scaled.inverse();
        assert!(close(p.w, 1.0, 1e-12) && close(p.x, 0.0, 1e-12));
        assert_eq!(Quat::new(0.0, 0.0, 0.0, 0.0).normalize(), Quat::IDENTITY);
    }

    #[test]
    fn slerp_endpoints_midpoint_and_shortest_path() {
        let a = Quat::about(Axis::Y, 10.0);
        let b = Quat::about(Axis::Y, 70.0);
        assert!(same_rotation(a.slerp(b, 0.0), a));
        assert!(same_rotation(a.slerp(b, 1.0), b));
        assert!(same_rotation(a.slerp(b, 0.5), Quat::about(Axis::Y, 40.0)));
        // -b is the same rotation; the path must not go the long way round.
        assert!(same_rotation(a.slerp(-b, 0.5), Quat::about(Axis::Y, 40.0)));
        let c = Quat::about(Axis::Y, 170.0);
        let d = Quat::about(Axis::Y, -170.0);
        assert!(same_rotation(c.slerp(d, 0.5), Quat::about(Axis::Y, 180.0)));
        // Nearly equal inputs take the linear branch and stay unit.
        let e = Quat::about(Axis::X, 0.001);
        let mid = Quat::IDENTITY.slerp(e, 0.5);
        assert!((mid.norm() - 1.0).abs() < 1e-12);
        assert!(close(Quat::IDENTITY.angle_between(mid), 0.0005, 1e-9));
    }

    #[test]
    fn angle_between_is_in_degrees_and_sign_blind() {
        let a = Quat::about(Axis::Z, 20.0);
        let b = Quat::about(Axis::Z, 65.0);
        assert!(close(a.angle_between(b), 45.0, 1e-9));
        assert!(close(a.angle_between(-b), 45.0, 1e-9));
        assert!(close(
            Quat::IDENTITY.angle_between(Quat::about(Axis::X, 180.0)),
            180.0,
            1e-9
        ));
        let tiny = Quat::about(Axis::X, 1e-6);
        assert!(close(Quat::IDENTITY.angle_between(tiny), 1e-6, 1e-12));
    }
}

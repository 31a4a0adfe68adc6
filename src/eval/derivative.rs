//! Finite-difference derivatives of joint positions, as the GENEA numerical evaluations take them.

use super::positions::{distance, EvalMotion, Positions};

/// The `order`-th forward difference of the positions, per frame and joint as the norm of the
/// 3-d difference vector, times `fps^order` (cm/s, cm/s², cm/s³). `T − order` frames; none
/// when the take is shorter.
pub fn norms(motion: &EvalMotion, order: usize) -> Vec<[f64; 15]> {
    let mut d: Vec<Positions> = motion.positions.clone();
    for _ in 0..order {
        d = d
            .windows(2)
            .map(|w| std::array::from_fn(|j| std::array::from_fn(|k| w[1][j][k] - w[0][j][k])))
            .collect();
    }
    let scale = motion.fps.powi(order as i32);
    d.iter()
        .map(|f| std::array::from_fn(|j| distance(f[j], [0.0; 3]) * scale))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joint 0 at x = t² (cm) at 2 fps: first differences 1, 3 → speeds 2, 6 cm/s; second
    /// difference 2 → 8 cm/s²; third 0.
    #[test]
    fn differences_by_hand() {
        let frames: Vec<Positions> = (0..3)
            .map(|t| {
                let mut p = [[0.0; 3]; 15];
                p[0][0] = (t * t) as f64;
                p
            })
            .collect();
        let m = EvalMotion {
            fps: 2.0,
            positions: frames,
        };
        let v = norms(&m, 1);
        assert_eq!(v.len(), 2);
        assert_eq!((v[0][0], v[1][0], v[1][3]), (2.0, 6.0, 0.0));
        assert_eq!(norms(&m, 2)[0][0], 8.0);
        assert!(norms(&m, 3).is_empty());
    }
}

//! Diversity as BEAT's `L1div` (PantoMatrix/BEAT, `metric.py`).
//!
//! Per take: the mean pose over its frames, then per frame the L1 distance of the frame from it,
//! summed over all 45 coordinates (15 joints × x, y, z, cm), averaged over frames. Over several
//! takes BEAT accumulates the sums and frame counts of every take (each take against its own
//! mean pose): the pooled value is the frame-weighted mean of the per-take values. Larger is
//! more diverse; a still pose gives 0.

use super::positions::EvalMotion;
use serde::Serialize;

/// Sum over frames of the L1 distance from the take's mean pose, and the frame count.
fn sums(motion: &EvalMotion) -> (f64, usize) {
    let n = motion.len();
    if n == 0 {
        return (0.0, 0);
    }
    let mut mean = [[0.0; 3]; 15];
    for f in &motion.positions {
        for (m, p) in mean.iter_mut().zip(f) {
            for k in 0..3 {
                m[k] += p[k] / n as f64;
            }
        }
    }
    let total = motion
        .positions
        .iter()
        .flat_map(|f| f.iter().zip(&mean))
        .map(|(p, m)| (0..3).map(|k| (p[k] - m[k]).abs()).sum::<f64>())
        .sum();
    (total, n)
}

/// One take's L1div; `None` when it has no frames.
pub fn l1div(motion: &EvalMotion) -> Option<f64> {
    let (sum, n) = sums(motion);
    (n > 0).then(|| sum / n as f64)
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiversityReport {
    pub per_file: Vec<Option<f64>>,
    /// BEAT's accumulation: all takes' sums over all their frames.
    pub pooled: Option<f64>,
}

pub fn report(takes: &[EvalMotion]) -> DiversityReport {
    let (sum, n) = takes
        .iter()
        .map(sums)
        .fold((0.0, 0), |(s, n), (a, b)| (s + a, n + b));
    DiversityReport {
        per_file: takes.iter().map(l1div).collect(),
        pooled: (n > 0).then(|| sum / n as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joint 0 at x = 0 and x = 2 (mean 1): each frame is 1 from the mean, L1div = 1. A second
    /// take of 4 still frames has 0; pooled (2·1 + 4·0) / 6 = 1/3.
    #[test]
    fn l1div_by_hand() {
        let mut a = [[0.0; 3]; 15];
        let b = a;
        a[0][0] = 2.0;
        let moving = EvalMotion {
            fps: 30.0,
            positions: vec![a, b],
        };
        let still = EvalMotion {
            fps: 30.0,
            positions: vec![b; 4],
        };
        assert_eq!(l1div(&moving), Some(1.0));
        let r = report(&[moving, still]);
        assert_eq!(r.per_file, vec![Some(1.0), Some(0.0)]);
        assert!((r.pooled.unwrap() - 1.0 / 3.0).abs() < 1e-12);
    }
}

//! Average jerk and average acceleration (GENEA numerical evaluations,
//! `calk_jerk_or_acceleration.py`).
//!
//! Per take: the third (jerk) or second (acceleration) forward difference of each joint's
//! position, its norm, times `fps³` or `fps²` (cm/s³, cm/s²), averaged over joints and frames.
//! Over several takes GENEA reports the mean of the per-take values and their standard
//! deviation (population, as numpy's `std`), which [`Summary`] holds.

use super::derivative::norms;
use super::positions::EvalMotion;
use serde::Serialize;

/// Mean over joints and frames of the `order`-th derivative's norm; `None` for a take of at
/// most `order` frames.
pub fn average(motion: &EvalMotion, order: usize) -> Option<f64> {
    let n = norms(motion, order);
    if n.is_empty() {
        return None;
    }
    let sum: f64 = n.iter().flatten().sum();
    Some(sum / (n.len() * 15) as f64)
}

pub fn average_jerk(motion: &EvalMotion) -> Option<f64> {
    average(motion, 3)
}

pub fn average_acceleration(motion: &EvalMotion) -> Option<f64> {
    average(motion, 2)
}

/// Per-take values, their mean and population standard deviation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub per_file: Vec<Option<f64>>,
    pub mean: Option<f64>,
    pub std: Option<f64>,
}

impl Summary {
    pub fn of(values: Vec<Option<f64>>) -> Summary {
        let known: Vec<f64> = values.iter().flatten().copied().collect();
        let (mean, std) = if known.is_empty() {
            (None, None)
        } else {
            let n = known.len() as f64;
            let mean = known.iter().sum::<f64>() / n;
            let var = known.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
            (Some(mean), Some(var.sqrt()))
        };
        Summary {
            per_file: values,
            mean,
            std,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joint 0 at x = t³ (cm), 5 frames at 2 fps: third differences are 6 everywhere (2 of them),
    /// times 2³ = 48 cm/s³ for that joint, 0 for the other 14: mean 48 / 15 = 3.2.
    /// Second differences 6, 12, 18 → mean 12 · 2² = 48 for joint 0, over 15 joints 3.2 too.
    #[test]
    fn averages_by_hand() {
        let frames = (0..5)
            .map(|t| {
                let mut p = [[0.0; 3]; 15];
                p[0][0] = (t * t * t) as f64;
                p
            })
            .collect();
        let m = EvalMotion {
            fps: 2.0,
            positions: frames,
        };
        assert!((average_jerk(&m).unwrap() - 3.2).abs() < 1e-12);
        assert!((average_acceleration(&m).unwrap() - 3.2).abs() < 1e-12);
        let short = EvalMotion {
            fps: 2.0,
            positions: vec![[[0.0; 3]; 15]; 3],
        };
        assert_eq!(average_jerk(&short), None);
    }

    /// Values 1 and 3 (and one unknown): mean 2, population std 1.
    #[test]
    fn summary_by_hand() {
        let s = Summary::of(vec![Some(1.0), None, Some(3.0)]);
        assert_eq!((s.mean, s.std), (Some(2.0), Some(1.0)));
        assert_eq!(Summary::of(vec![None]).mean, None);
    }
}

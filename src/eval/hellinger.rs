//! Hellinger distance between joint-speed histograms (GENEA numerical evaluations,
//! `calc_histogram.py` and `hellinger_distance.py`).
//!
//! Speed per joint and frame pair: `|p[t+1] − p[t]| · fps` (cm/s). Histograms of fixed-width
//! bins from 0: [`BIN_WIDTH`] cm/s wide, [`BINS`] bins up to [`MAX_SPEED`], plus one overflow
//! bin for faster speeds (GENEA drops speeds past its range, 49 cm/s at 1 cm/s; at 60 fps hands
//! move faster than that often, and dropping them would hide a difference). Counts are
//! normalised to probabilities `p`, `q`, and `H = sqrt(1 − Σ sqrt(p_i q_i))`, 0 for equal
//! histograms and 1 for disjoint ones. "Total" is GENEA's: the histogram of every joint's
//! speeds pooled (their per-joint counts summed).

use super::derivative::norms;
use super::positions::EvalMotion;
use crate::motion::canonical::CANONICAL_JOINTS;
use serde::Serialize;

pub const BIN_WIDTH: f64 = 1.0;
pub const MAX_SPEED: f64 = 200.0;
/// Regular bins; index `BINS` is the overflow bin.
pub const BINS: usize = 200;

/// Counts per bin (`BINS + 1`, the last the overflow).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram(pub Vec<u64>);

impl Histogram {
    pub fn new() -> Histogram {
        Histogram(vec![0; BINS + 1])
    }

    pub fn add(&mut self, speed: f64) {
        let bin = if speed.is_finite() && speed >= 0.0 {
            ((speed / BIN_WIDTH).floor() as usize).min(BINS)
        } else {
            BINS
        };
        self.0[bin] += 1;
    }

    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }

    /// The counts as probabilities (all zero when empty).
    pub fn probabilities(&self) -> Vec<f64> {
        let n = self.total().max(1) as f64;
        self.0.iter().map(|&c| c as f64 / n).collect()
    }

    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            *a += b;
        }
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

/// Per canonical joint its speed histogram, over any number of takes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedHistograms {
    pub joints: Vec<Histogram>,
}

impl SpeedHistograms {
    /// The speeds of all `takes`, pooled.
    pub fn of(takes: &[EvalMotion]) -> SpeedHistograms {
        let mut joints = vec![Histogram::new(); 15];
        for take in takes {
            for frame in norms(take, 1) {
                for (h, v) in joints.iter_mut().zip(frame) {
                    h.add(v);
                }
            }
        }
        SpeedHistograms { joints }
    }

    /// Every joint's counts summed (GENEA's "Total" column).
    pub fn total(&self) -> Histogram {
        let mut t = Histogram::new();
        for h in &self.joints {
            t.merge(h);
        }
        t
    }
}

/// `sqrt(1 − Σ sqrt(p q))` of the normalised histograms; `None` when either is empty.
pub fn hellinger(a: &Histogram, b: &Histogram) -> Option<f64> {
    if a.total() == 0 || b.total() == 0 {
        return None;
    }
    let bc: f64 = a
        .probabilities()
        .iter()
        .zip(b.probabilities())
        .map(|(p, q)| (p * q).sqrt())
        .sum();
    Some((1.0 - bc).max(0.0).sqrt())
}

/// The Hellinger distances of natural vs generated speeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HellingerReport {
    pub bin_width_cm_s: f64,
    pub max_speed_cm_s: f64,
    pub overflow_bin: bool,
    /// All joints pooled.
    pub total: Option<f64>,
    /// Per canonical joint, in `CANONICAL_JOINTS` order.
    pub per_joint: Vec<JointDistance>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointDistance {
    pub joint: String,
    pub distance: Option<f64>,
}

pub fn report(natural: &SpeedHistograms, generated: &SpeedHistograms) -> HellingerReport {
    HellingerReport {
        bin_width_cm_s: BIN_WIDTH,
        max_speed_cm_s: MAX_SPEED,
        overflow_bin: true,
        total: hellinger(&natural.total(), &generated.total()),
        per_joint: CANONICAL_JOINTS
            .iter()
            .zip(natural.joints.iter().zip(&generated.joints))
            .map(|(name, (a, b))| JointDistance {
                joint: name.to_string(),
                distance: hellinger(a, b),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hist(pairs: &[(usize, u64)]) -> Histogram {
        let mut h = Histogram::new();
        for &(bin, count) in pairs {
            h.0[bin] = count;
        }
        h
    }

    /// p = (½, ½, 0), q = (0, ½, ½): Σ sqrt(pq) = ½, H = sqrt(½) ≈ 0.7071. Equal: 0. Disjoint: 1.
    #[test]
    fn distances_by_hand() {
        let p = hist(&[(0, 1), (1, 1)]);
        let q = hist(&[(1, 3), (2, 3)]);
        let h = hellinger(&p, &q).unwrap();
        assert!((h - 0.5f64.sqrt()).abs() < 1e-12, "{h}");
        assert_eq!(hellinger(&p, &p), Some(0.0));
        assert_eq!(hellinger(&p, &hist(&[(5, 2)])), Some(1.0));
        assert_eq!(hellinger(&p, &Histogram::new()), None);
    }

    /// 0.5 → bin 0, 1.0 → bin 1, 250 and NaN → the overflow bin.
    #[test]
    fn binning() {
        let mut h = Histogram::new();
        for s in [0.5, 1.0, 250.0, f64::NAN] {
            h.add(s);
        }
        assert_eq!((h.0[0], h.0[1], h.0[BINS]), (1, 1, 2));
    }

    /// One joint moving 1 cm per frame at 3 fps (3 cm/s, bin 3) in both takes; the other 14
    /// joints still (bin 0). Same motion: every distance 0.
    #[test]
    fn speeds_of_takes() {
        let frames = (0..4)
            .map(|t| {
                let mut p = [[0.0; 3]; 15];
                p[10][1] = t as f64;
                p
            })
            .collect();
        let m = EvalMotion {
            fps: 3.0,
            positions: frames,
        };
        let h = SpeedHistograms::of(std::slice::from_ref(&m));
        assert_eq!(h.joints[10].0[3], 3);
        assert_eq!(h.total().0[0], 14 * 3);
        let r = report(&h, &h);
        // 1 − Σ p may round to 1e-16 rather than 0: its square root is 1e-8.
        assert!(r.total.unwrap() < 1e-6);
        assert!(r.per_joint.iter().all(|j| j.distance.unwrap() < 1e-6));
    }
}

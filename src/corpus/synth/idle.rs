//! Motion at rest: breathing and sway, added to every frame on top of the gestures.
//!
//! Each component is a sine `A · sin(2π f t + φ)` on one joint's Euler angle. The frequencies
//! are fixed and mutually incommensurate and the phases are drawn per take, so the body is
//! never still: at any time some component is moving.

use super::skeleton::*;
use rand::Rng;
use serde::Serialize;

/// One oscillation on one joint angle (`axis`: 0 = X, 1 = Y, 2 = Z), degrees and hertz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Oscillator {
    pub joint: &'static str,
    #[serde(skip)]
    pub index: usize,
    pub axis: usize,
    pub amplitude: f64,
    pub hz: f64,
    pub phase: f64,
}

/// Breathing (chest and shoulders at the style's breathing rate, the neck compensating) and
/// sway (spine, head and arms, slow).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Idle {
    pub oscillators: Vec<Oscillator>,
}

impl Idle {
    pub fn draw<R: Rng>(breath_hz: f64, rng: &mut R) -> Idle {
        // (joint index, name, axis, amplitude, hz or None for the breathing rate)
        let table: [(usize, &'static str, usize, f64, Option<f64>); 16] = [
            (SPINE1, "Spine1", 0, -0.6, None),
            (SPINE2, "Spine2", 0, -0.5, None),
            (SPINE3, "Spine3", 0, -0.4, None),
            (NECK, "Neck", 0, 0.9, None),
            (RIGHT_SHOULDER, "RightShoulder", 2, -0.6, None),
            (LEFT_SHOULDER, "LeftShoulder", 2, 0.6, None),
            (SPINE, "Spine", 2, 1.2, Some(0.071)),
            (SPINE, "Spine", 1, 1.5, Some(0.113)),
            (SPINE1, "Spine1", 2, 0.6, Some(0.089)),
            (NECK, "Neck", 1, 2.0, Some(0.093)),
            (NECK1, "Neck1", 1, 0.8, Some(0.271)),
            (HEAD, "Head", 0, 1.2, Some(0.157)),
            (HEAD, "Head", 2, 0.8, Some(0.211)),
            (RIGHT_ARM, "RightArm", 0, 0.8, Some(0.131)),
            (LEFT_ARM, "LeftArm", 0, 0.8, Some(0.149)),
            (RIGHT_FOREARM, "RightForeArm", 1, 1.0, Some(0.167)),
        ];
        let mut phase = || (rng.random_range(0.0..1000.0f64)).round() / 1000.0;
        let breath_phase = phase();
        let mut oscillators: Vec<Oscillator> = table
            .iter()
            .map(|&(index, joint, axis, amplitude, hz)| Oscillator {
                joint,
                index,
                axis,
                amplitude,
                hz: hz.unwrap_or(breath_hz),
                phase: if hz.is_none() { breath_phase } else { phase() },
            })
            .collect();
        oscillators.push(Oscillator {
            joint: "LeftForeArm",
            index: LEFT_FOREARM,
            axis: 1,
            amplitude: -1.0,
            hz: 0.181,
            phase: phase(),
        });
        Idle { oscillators }
    }

    /// Euler offsets (degrees) per joint at time `t`.
    pub fn offsets(&self, t: f64) -> [[f64; 3]; JOINT_COUNT] {
        let mut out = [[0.0; 3]; JOINT_COUNT];
        for o in &self.oscillators {
            out[o.index][o.axis] +=
                o.amplitude * (std::f64::consts::TAU * (o.hz * t + o.phase)).sin();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn idle_never_stops_moving() {
        let idle = Idle::draw(0.25, &mut ChaCha8Rng::seed_from_u64(2));
        let mut prev = idle.offsets(0.0);
        for k in 1..(60 * 120) {
            let cur = idle.offsets(k as f64 / 60.0);
            let change = cur
                .iter()
                .zip(&prev)
                .flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs()))
                .fold(0.0, f64::max);
            assert!(change > 1e-3, "still at frame {k}");
            prev = cur;
        }
    }
}

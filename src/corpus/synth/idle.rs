//! Motion at rest and under every gesture: breathing, sway and drift, added to every frame.
//!
//! Each component is a sine `A · sin(2π (f t + φ))` on one joint's Euler angle. Breathing and
//! sway have fixed frequencies; the drift has two components per joint angle whose frequencies
//! (0.15–0.7 Hz) and phases are drawn per take, so the hands, torso and head wander slowly
//! through space and are never still, and no two takes drift alike.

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

/// Breathing (chest and shoulders at the style's breathing rate, the neck compensating), sway
/// (spine and head, fixed slow frequencies) and drift (arms, spine, neck and head).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Idle {
    pub oscillators: Vec<Oscillator>,
}

/// Breathing and sway: (joint index, name, axis, amplitude, hz or `None` for the breathing rate).
const FIXED: [(usize, &str, usize, f64, Option<f64>); 14] = [
    (SPINE1, "Spine1", 0, -0.6, None),
    (SPINE2, "Spine2", 0, -0.5, None),
    (SPINE3, "Spine3", 0, -0.4, None),
    (NECK, "Neck", 0, 0.9, None),
    (RIGHT_SHOULDER, "RightShoulder", 2, -0.6, None),
    (LEFT_SHOULDER, "LeftShoulder", 2, 0.6, None),
    (SPINE, "Spine", 2, 1.6, Some(0.071)),
    (SPINE, "Spine", 1, 2.5, Some(0.113)),
    (SPINE1, "Spine1", 2, 0.8, Some(0.089)),
    (SPINE1, "Spine1", 0, 0.8, Some(0.127)),
    (NECK, "Neck", 1, 3.0, Some(0.093)),
    (NECK1, "Neck1", 1, 1.0, Some(0.271)),
    (HEAD, "Head", 0, 2.0, Some(0.157)),
    (HEAD, "Head", 2, 1.2, Some(0.211)),
];

/// Drift amplitudes (degrees, before the style's `drift` scale) per joint angle, right arm and
/// body; the left arm uses the right arm's amplitudes. Each gets two components.
const DRIFT_ARM: [(usize, usize, f64); 8] = [
    (0, 2, 2.0),  // Shoulder.Z: the shoulder rises and falls
    (1, 0, 10.0), // Arm.X: the elbow swings forward and back
    (1, 1, 15.0), // Arm.Y: the hand moves in and out
    (1, 2, 6.0),  // Arm.Z: the elbow opens sideways
    (2, 1, 12.0), // ForeArm.Y: the elbow bends
    (3, 0, 6.0),  // Hand.X
    (3, 1, 6.0),  // Hand.Y
    (3, 2, 6.0),  // Hand.Z
];
const DRIFT_BODY: [(usize, &str, usize, f64); 8] = [
    (SPINE, "Spine", 0, 1.0),
    (SPINE, "Spine", 1, 1.5),
    (SPINE, "Spine", 2, 1.0),
    (SPINE2, "Spine2", 0, 0.6),
    (NECK, "Neck", 0, 2.0),
    (NECK, "Neck", 1, 3.0),
    (HEAD, "Head", 0, 2.0),
    (HEAD, "Head", 2, 1.5),
];
/// Drift frequencies are drawn from this range (Hz).
pub const DRIFT_HZ: std::ops::Range<f64> = 0.15..0.7;

const ARMS: [(&str, [usize; 4]); 2] = [
    (
        "Right",
        [RIGHT_SHOULDER, RIGHT_ARM, RIGHT_FOREARM, RIGHT_HAND],
    ),
    ("Left", [LEFT_SHOULDER, LEFT_ARM, LEFT_FOREARM, LEFT_HAND]),
];

fn arm_joint_name(side: &str, slot: usize) -> &'static str {
    match (side, slot) {
        ("Right", 0) => "RightShoulder",
        ("Right", 1) => "RightArm",
        ("Right", 2) => "RightForeArm",
        ("Right", _) => "RightHand",
        (_, 0) => "LeftShoulder",
        (_, 1) => "LeftArm",
        (_, 2) => "LeftForeArm",
        _ => "LeftHand",
    }
}

impl Idle {
    /// Draws the phases (and the drift's frequencies) for a take; `drift` scales the drift.
    pub fn draw<R: Rng>(breath_hz: f64, drift: f64, rng: &mut R) -> Idle {
        let mut draw = |r: std::ops::Range<f64>| (rng.random_range(r) * 1000.0).round() / 1000.0;
        let breath_phase = draw(0.0..1.0);
        let mut oscillators: Vec<Oscillator> = FIXED
            .iter()
            .map(|&(index, joint, axis, amplitude, hz)| Oscillator {
                joint,
                index,
                axis,
                amplitude,
                hz: hz.unwrap_or(breath_hz),
                phase: if hz.is_none() {
                    breath_phase
                } else {
                    draw(0.0..1.0)
                },
            })
            .collect();
        let mut drifting = |index: usize, joint: &'static str, axis: usize, a: f64| {
            for _ in 0..2 {
                let hz = draw(DRIFT_HZ);
                let phase = draw(0.0..1.0);
                oscillators.push(Oscillator {
                    joint,
                    index,
                    axis,
                    amplitude: (a * drift / 2.0_f64.sqrt() * 1000.0).round() / 1000.0,
                    hz,
                    phase,
                });
            }
        };
        for (side, joints) in ARMS {
            for &(slot, axis, a) in &DRIFT_ARM {
                drifting(joints[slot], arm_joint_name(side, slot), axis, a);
            }
        }
        for &(index, joint, axis, a) in &DRIFT_BODY {
            drifting(index, joint, axis, a);
        }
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
        let idle = Idle::draw(0.25, 1.0, &mut ChaCha8Rng::seed_from_u64(2));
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

    #[test]
    fn drift_differs_between_takes_and_both_arms_drift() {
        let a = Idle::draw(0.25, 1.0, &mut ChaCha8Rng::seed_from_u64(2));
        let b = Idle::draw(0.25, 1.0, &mut ChaCha8Rng::seed_from_u64(3));
        assert_ne!(a, b);
        for hand in [RIGHT_HAND, LEFT_HAND, RIGHT_FOREARM, LEFT_FOREARM, NECK] {
            let n = a.oscillators.iter().filter(|o| o.index == hand).count();
            assert!(n >= 2, "joint {hand} has {n} components");
        }
        assert!(a
            .oscillators
            .iter()
            .all(|o| o.amplitude.abs() < 12.0 && o.hz <= 0.7));
    }
}

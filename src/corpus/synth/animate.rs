//! Frames from the plan: at 60 fps, each joint's Euler angles are its limb track's pose plus the
//! idle offsets and the head beats, converted to rotations in the skeleton's X Y Z channel order.

use super::idle::Idle;
use super::schedule::Plan;
use super::secondary::HeadBeats;
use super::skeleton::{self, *};
use crate::motion::{EulerOrder, Motion, Pose, Quat};

pub const FPS: f64 = 60.0;

/// Joints a limb track drives, in limb-pose slot order (`None`: slot unused).
const LIMB_JOINTS: [[Option<usize>; 4]; 3] = [
    [
        Some(RIGHT_SHOULDER),
        Some(RIGHT_ARM),
        Some(RIGHT_FOREARM),
        Some(RIGHT_HAND),
    ],
    [
        Some(LEFT_SHOULDER),
        Some(LEFT_ARM),
        Some(LEFT_FOREARM),
        Some(LEFT_HAND),
    ],
    [Some(NECK), Some(NECK1), Some(HEAD), None],
];

/// Number of frames for a take: the audio's duration at 60 fps, rounded, so the last frame is
/// within half a frame of the audio's end.
pub fn frame_count(duration: f64) -> usize {
    (duration * FPS).round() as usize
}

/// All joints' Euler angles (degrees, X Y Z) at time `t`.
pub fn angles_at(
    plan: &Plan,
    idle: &Idle,
    head_beats: &HeadBeats,
    t: f64,
) -> [[f64; 3]; JOINT_COUNT] {
    let mut a = idle.offsets(t);
    head_beats.add_to(t, &mut a);
    for (track, joints) in plan.tracks.iter().zip(LIMB_JOINTS) {
        let pose = track.pose_at(t);
        for (slot, joint) in joints.iter().enumerate() {
            if let Some(j) = joint {
                for k in 0..3 {
                    a[*j][k] += pose[slot][k];
                }
            }
        }
    }
    a
}

pub fn render(plan: &Plan, idle: &Idle, head_beats: &HeadBeats, duration: f64) -> Motion {
    let skeleton = skeleton::skeleton();
    let translations: Vec<[f64; 3]> = skeleton.joints.iter().map(|j| j.offset).collect();
    let frames = (0..frame_count(duration))
        .map(|k| {
            let a = angles_at(plan, idle, head_beats, k as f64 / FPS);
            Pose {
                translations: translations.clone(),
                rotations: a
                    .iter()
                    .map(|e| Quat::from_euler(EulerOrder::XYZ, *e))
                    .collect(),
            }
        })
        .collect();
    Motion {
        skeleton,
        fps: FPS,
        frames,
    }
}

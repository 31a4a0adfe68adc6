//! The synthetic speaker's skeleton: BEAT's upper-body joints with BEAT's names, rotation order
//! (`Xrotation Yrotation Zrotation`) and spine offsets, in centimetres. Y is up, the speaker faces
//! +Z, its right side is −X. The rest pose (all rotations zero) is a T-pose: arms along ±X.

use crate::motion::{Axis, Channel, Joint, Skeleton};

pub const HIPS: usize = 0;
pub const SPINE: usize = 1;
pub const SPINE1: usize = 2;
pub const SPINE2: usize = 3;
pub const SPINE3: usize = 4;
pub const NECK: usize = 5;
pub const NECK1: usize = 6;
pub const HEAD: usize = 7;
pub const HEAD_END: usize = 8;
pub const RIGHT_SHOULDER: usize = 9;
pub const RIGHT_ARM: usize = 10;
pub const RIGHT_FOREARM: usize = 11;
pub const RIGHT_HAND: usize = 12;
pub const LEFT_SHOULDER: usize = 13;
pub const LEFT_ARM: usize = 14;
pub const LEFT_FOREARM: usize = 15;
pub const LEFT_HAND: usize = 16;
pub const JOINT_COUNT: usize = 17;

/// Upper arm, forearm and hand lengths (cm).
pub const UPPER_ARM_CM: f64 = 28.0;
pub const FOREARM_CM: f64 = 26.0;
pub const HAND_CM: f64 = 18.0;

const ROT: [Channel; 3] = [
    Channel::Rotation(Axis::X),
    Channel::Rotation(Axis::Y),
    Channel::Rotation(Axis::Z),
];

fn joint(name: &str, parent: usize, offset: [f64; 3], end_site: Option<[f64; 3]>) -> Joint {
    Joint {
        name: name.to_string(),
        parent: Some(parent),
        offset,
        channels: ROT.to_vec(),
        end_site,
    }
}

/// The 17-joint hierarchy, in the index order of the constants above.
pub fn skeleton() -> Skeleton {
    let mut hips_channels = vec![
        Channel::Position(Axis::X),
        Channel::Position(Axis::Y),
        Channel::Position(Axis::Z),
    ];
    hips_channels.extend(ROT);
    let arm = |side: f64, prefix: &str, root: usize| {
        vec![
            joint(
                &format!("{prefix}Shoulder"),
                SPINE3,
                [3.5 * side, 14.0, 1.2],
                None,
            ),
            joint(&format!("{prefix}Arm"), root, [15.0 * side, 0.0, 0.0], None),
            joint(
                &format!("{prefix}ForeArm"),
                root + 1,
                [UPPER_ARM_CM * side, 0.0, 0.0],
                None,
            ),
            joint(
                &format!("{prefix}Hand"),
                root + 2,
                [FOREARM_CM * side, 0.0, 0.0],
                Some([HAND_CM * side, 0.0, 0.0]),
            ),
        ]
    };
    let mut joints = vec![
        Joint {
            name: "Hips".into(),
            parent: None,
            offset: [0.0; 3],
            channels: hips_channels,
            end_site: None,
        },
        joint("Spine", HIPS, [0.0, 6.27, -2.26], None),
        joint("Spine1", SPINE, [0.0, 12.48, -2.2], None),
        joint("Spine2", SPINE1, [0.0, 12.62, -1.1], None),
        joint("Spine3", SPINE2, [0.0, 12.67, 0.0], None),
        joint("Neck", SPINE3, [0.0, 16.29, 1.63], None),
        joint("Neck1", NECK, [0.0, 3.46, 0.30], None),
        joint("Head", NECK1, [0.0, 3.42, 0.60], None),
        joint("HeadEnd", HEAD, [0.0, 9.73, 0.0], Some([0.0, 9.73, 0.0])),
    ];
    joints.extend(arm(-1.0, "Right", RIGHT_SHOULDER));
    joints.extend(arm(1.0, "Left", LEFT_SHOULDER));
    Skeleton { joints }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_agree() {
        let s = skeleton();
        assert_eq!(s.joints.len(), JOINT_COUNT);
        for (i, n) in [
            (HIPS, "Hips"),
            (SPINE3, "Spine3"),
            (HEAD_END, "HeadEnd"),
            (RIGHT_HAND, "RightHand"),
            (LEFT_SHOULDER, "LeftShoulder"),
            (LEFT_HAND, "LeftHand"),
        ] {
            assert_eq!(s.find(n), Some(i));
        }
        for (i, j) in s.joints.iter().enumerate() {
            assert!(
                j.parent.is_none_or(|p| p < i),
                "{} before its parent",
                j.name
            );
        }
        assert_eq!(s.joints[RIGHT_ARM].parent, Some(RIGHT_SHOULDER));
        assert_eq!(s.joints[LEFT_FOREARM].offset[0], UPPER_ARM_CM);
        assert_eq!(s.channel_count(), 6 + 3 * 16);
    }
}

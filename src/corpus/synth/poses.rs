//! Key poses in joint-rotation space: Euler angles in degrees, in BVH channel order X Y Z.
//!
//! A limb pose holds four joints: an arm's Shoulder, Arm, ForeArm and Hand, or the head's Neck,
//! Neck1 and Head (the fourth slot unused). Arm poses are written for the right arm; the left
//! arm's is the mirror image across the body's mid-plane (X kept, Y and Z negated). The values
//! were fitted so that the wrist and fingertip reach the targets listed in
//! `docs/SYNTHETIC_SPEAKER.md` on this skeleton.

use super::lexicon::GestureKind;

pub type Angles = [f64; 3];
pub type LimbPose = [Angles; 4];

/// Relaxed rest: upper arms hanging beside the torso, elbows bent 60°, the hands in front of the
/// lower belly (elbow at (−23, 31, −3), wrist at (−22, 19, 20) cm).
pub const ARM_REST: LimbPose = [
    [0.0, 0.0, 0.0],
    [-2.0, 8.0, 80.0],
    [0.0, 60.0, 0.0],
    [0.0, 8.0, 9.0],
];
/// Gesture space for beats: the elbow a little out from the shoulder, the forearm forward at
/// belly height (elbow at (−25, 32, 4), wrist at (−22, 33, 29) cm).
pub const ARM_READY: LimbPose = [
    [0.0, 0.0, 0.0],
    [-15.0, 9.0, 76.0],
    [0.0, 75.0, 0.0],
    [0.0, -8.0, 1.0],
];
/// A beat lifts the forearm (the elbow swings back and bends) and the hand (radial deviation)
/// from its base pose, then strikes down past it, then rebounds part of the way: these are the
/// offsets, added to the base.
pub const BEAT_LIFT: LimbPose = [
    [0.0; 3],
    [-14.0, 0.0, 0.0],
    [0.0, 16.0, 0.0],
    [0.0, 12.0, 0.0],
];
/// The rebound is this share of the lift.
pub const BEAT_REBOUND: f64 = 0.3;
pub const BEAT_DROP: LimbPose = [
    [0.0; 3],
    [15.0, 0.0, 0.0],
    [0.0, -19.0, 0.0],
    [0.0, -14.0, 0.0],
];
/// Half-widths (degrees) of the uniform offsets that place each beat's base around the ready
/// pose (right arm; mirrored for the left), so that no two beats share a path.
pub const BEAT_BASE_SPREAD: LimbPose = [
    [0.0, 2.0, 2.5],
    [14.0, 24.0, 16.0],
    [0.0, 22.0, 0.0],
    [10.0, 14.0, 14.0],
];
/// Half-widths of the offset added to every pose of one keyword gesture instance (its place
/// varies, its shape is kept).
pub const KEYWORD_SPREAD: LimbPose = [[0.0; 3], [5.0, 6.0, 5.0], [0.0, 8.0, 0.0], [4.0, 5.0, 5.0]];

pub const HEAD_NEUTRAL: LimbPose = [[0.0; 3]; 4];

/// Which limbs a gesture uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Use {
    /// The dominant arm (or the other one when the dominant is busy).
    OneArm,
    BothArms,
    Head,
    /// Both arms and the head (the shrug).
    All,
}

/// A keyword gesture's shape: the pose that preparation reaches, then the stroke's key poses
/// with their nominal durations (seconds at tempo 1); the last key is held. The stroke's speed
/// peak is the middle of key `main`.
#[derive(Debug, Clone)]
pub struct Shape {
    pub uses: Use,
    pub arm_pre: LimbPose,
    pub arm_keys: Vec<(LimbPose, f64)>,
    pub head_pre: LimbPose,
    pub head_keys: Vec<(LimbPose, f64)>,
    pub main: usize,
}

const fn arm(a: Angles, f: Angles, h: Angles) -> LimbPose {
    [[0.0; 3], a, f, h]
}

fn single(uses: Use, pre: LimbPose, key: LimbPose) -> Shape {
    Shape {
        uses,
        arm_pre: pre,
        arm_keys: vec![(key, 0.28)],
        head_pre: HEAD_NEUTRAL,
        head_keys: Vec::new(),
        main: 0,
    }
}

fn head(keys: Vec<(LimbPose, f64)>, main: usize) -> Shape {
    Shape {
        uses: Use::Head,
        arm_pre: ARM_REST,
        arm_keys: Vec::new(),
        head_pre: HEAD_NEUTRAL,
        head_keys: keys,
        main,
    }
}

/// Head yaw/pitch/roll spread over Neck, Neck1 and Head (4 : 2 : 3).
fn head_pose(axis: usize, degrees: f64) -> LimbPose {
    let mut p = HEAD_NEUTRAL;
    for (j, share) in [(0, 4.0 / 9.0), (1, 2.0 / 9.0), (2, 3.0 / 9.0)] {
        p[j][axis] = degrees * share;
    }
    p
}

/// The shape of each keyword gesture (right-arm poses).
pub fn shape(kind: GestureKind) -> Shape {
    use GestureKind as G;
    match kind {
        G::PointSelf => single(
            Use::OneArm,
            arm([-2.0, 18.0, 58.0], [8.0, 95.0, 0.0], [0.0, 40.0, 32.0]),
            arm([-17.0, 32.0, 34.0], [22.0, 114.0, 0.0], [0.0, 45.0, 18.0]),
        ),
        G::PointForward => single(
            Use::OneArm,
            arm([-37.0, 20.0, 34.0], [48.0, 85.0, 0.0], [0.0, -31.0, -22.0]),
            arm([-55.0, 50.0, 60.0], [34.0, 20.0, 0.0], [0.0, -1.0, -11.0]),
        ),
        G::Inclusive => single(
            Use::BothArms,
            arm([-34.0, -20.0, 78.0], [10.0, 77.0, 0.0], [0.0, -10.0, 20.0]),
            arm([-23.0, 11.0, 61.0], [22.0, 102.0, 0.0], [0.0, 43.0, 43.0]),
        ),
        G::Spread => single(
            Use::BothArms,
            arm([-20.0, -2.0, 66.0], [7.0, 80.0, 0.0], [0.0, 1.0, 0.0]),
            arm([-27.0, 0.0, 46.0], [-26.0, 52.0, 0.0], [0.0, -6.0, -16.0]),
        ),
        G::Small => single(
            Use::BothArms,
            arm([-16.0, 21.0, 84.0], [-24.0, 86.0, 0.0], [0.0, -12.0, 14.0]),
            arm([-22.0, 7.0, 94.0], [15.0, 81.0, 0.0], [0.0, -11.0, -12.0]),
        ),
        G::Think => single(
            Use::OneArm,
            arm([-32.0, 10.0, 58.0], [-1.0, 120.0, 0.0], [0.0, 34.0, -7.0]),
            arm([-34.0, 24.0, 41.0], [0.0, 142.0, 0.0], [0.0, 16.0, -28.0]),
        ),
        G::PointDown => single(
            Use::OneArm,
            arm([-14.0, 22.0, 67.0], [0.0, 80.0, 0.0], [0.0, -30.0, 5.0]),
            arm([-16.0, 32.0, 64.0], [12.0, 60.0, 0.0], [0.0, -37.0, 20.0]),
        ),
        G::PointAway => single(
            Use::OneArm,
            arm([-25.0, 14.0, 26.0], [36.0, 87.0, 0.0], [0.0, -42.0, -24.0]),
            arm([-41.0, 24.0, 36.0], [36.0, 26.0, 0.0], [0.0, -19.0, -14.0]),
        ),
        G::RaiseUp => single(
            Use::OneArm,
            arm([-20.0, 15.0, 62.0], [-10.0, 95.0, 0.0], [0.0, 15.0, -12.0]),
            arm([-50.0, 8.0, 64.0], [-14.0, 103.0, 0.0], [0.0, 7.0, -5.0]),
        ),
        G::PressDown => single(
            Use::OneArm,
            arm([-16.0, 30.0, 26.0], [30.0, 97.0, 0.0], [0.0, -36.0, -22.0]),
            arm([1.0, 58.0, 52.0], [26.0, 32.0, 0.0], [0.0, -10.0, -50.0]),
        ),
        G::Stop => single(
            Use::OneArm,
            arm([-2.0, 28.0, 34.0], [14.0, 104.0, 0.0], [0.0, -34.0, -80.0]),
            arm([-40.0, 38.0, 40.0], [28.0, 72.0, 0.0], [0.0, -30.0, -80.0]),
        ),
        G::Shrug => Shape {
            uses: Use::All,
            arm_pre: ARM_READY,
            arm_keys: vec![(
                [
                    [0.0, 0.0, -12.0],
                    [-48.0, -27.0, 100.0],
                    [-68.0, 58.0, 0.0],
                    [0.0, -34.0, 38.0],
                ],
                0.32,
            )],
            head_pre: HEAD_NEUTRAL,
            head_keys: vec![(head_pose(2, 9.0), 0.32)],
            main: 0,
        },
        // Yaw left (+Y turns the face towards +X, the speaker's left), right, left, centre.
        G::HeadShake => head(
            vec![
                (head_pose(1, 9.0), 0.12),
                (head_pose(1, -9.0), 0.22),
                (head_pose(1, 9.0), 0.22),
                (HEAD_NEUTRAL, 0.12),
            ],
            1,
        ),
        // Pitch down (+X tips the face down), up, down, up.
        G::HeadNod => head(
            vec![
                (head_pose(0, 12.0), 0.2),
                (head_pose(0, -2.0), 0.18),
                (head_pose(0, 8.0), 0.16),
                (HEAD_NEUTRAL, 0.16),
            ],
            0,
        ),
    }
}

/// The left arm's version of a right-arm pose.
pub fn mirror(p: &LimbPose) -> LimbPose {
    p.map(|[x, y, z]| [x, -y, -z])
}

/// `base + k · (p − base)`: the style's amplitude applied to a pose.
pub fn scale(base: &LimbPose, p: &LimbPose, k: f64) -> LimbPose {
    let mut out = *base;
    for j in 0..4 {
        for a in 0..3 {
            out[j][a] = base[j][a] + k * (p[j][a] - base[j][a]);
        }
    }
    out
}

pub fn add(a: &LimbPose, b: &LimbPose) -> LimbPose {
    let mut out = *a;
    for j in 0..4 {
        for k in 0..3 {
            out[j][k] += b[j][k];
        }
    }
    out
}

pub fn lerp(a: &LimbPose, b: &LimbPose, s: f64) -> LimbPose {
    scale(a, b, s)
}

/// Per joint, the L1 norm of the Euler-angle change: an upper bound on that joint's rotation
/// angle along a linear Euler path.
pub fn joint_deltas(a: &LimbPose, b: &LimbPose) -> [f64; 4] {
    let mut d = [0.0; 4];
    for (j, dj) in d.iter_mut().enumerate() {
        *dj = (0..3).map(|k| (a[j][k] - b[j][k]).abs()).sum();
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_keyword_gesture_moves_and_gestures_differ() {
        let mut seen: Vec<LimbPose> = Vec::new();
        for g in GestureKind::ALL {
            let s = shape(g);
            assert!(s.main < s.arm_keys.len().max(s.head_keys.len()));
            let (pre, keys) = match s.uses {
                Use::Head => (s.head_pre, &s.head_keys),
                _ => (s.arm_pre, &s.arm_keys),
            };
            let from = if s.main == 0 { pre } else { keys[s.main - 1].0 };
            let key = keys[s.main].0;
            assert!(
                joint_deltas(&from, &key).iter().sum::<f64>() > 10.0,
                "{g:?}"
            );
            assert!(!seen.contains(&key), "{g:?} repeats a pose");
            seen.push(key);
        }
    }

    /// Wrist and Head joint heights (cm) of a right-arm pose, the rest of the body neutral.
    fn wrist_and_head_height(p: &LimbPose) -> (f64, f64) {
        use crate::corpus::synth::skeleton::{self, *};
        use crate::motion::{kinematics::forward, EulerOrder, Pose, Quat};
        let sk = skeleton::skeleton();
        let mut rotations = vec![Quat::IDENTITY; sk.joints.len()];
        for (slot, j) in [RIGHT_SHOULDER, RIGHT_ARM, RIGHT_FOREARM, RIGHT_HAND]
            .into_iter()
            .enumerate()
        {
            rotations[j] = Quat::from_euler(EulerOrder::XYZ, p[slot]);
        }
        let pose = Pose {
            translations: sk.joints.iter().map(|j| j.offset).collect(),
            rotations,
        };
        let g = forward(&sk, &pose).expect("fk");
        (g.positions[RIGHT_HAND][1], g.positions[HEAD][1])
    }

    /// Hands stay in a human gesture space: no key pose lifts the wrist more than 2 cm above
    /// the Head joint (the per-instance offsets and the drift add at most a few more).
    #[test]
    fn no_pose_lifts_the_wrist_above_the_head() {
        let mut poses = vec![ARM_REST, ARM_READY];
        for g in GestureKind::ALL {
            let s = shape(g);
            poses.push(s.arm_pre);
            poses.extend(s.arm_keys.iter().map(|k| k.0));
        }
        for p in &poses {
            let (wrist, head) = wrist_and_head_height(p);
            assert!(wrist <= head + 2.0, "{p:?}: wrist {wrist}, head {head}");
        }
        let (rest, _) = wrist_and_head_height(&ARM_REST);
        assert!((15.0..30.0).contains(&rest), "rest wrist at {rest}");
    }

    #[test]
    fn mirror_is_an_involution() {
        let p = shape(GestureKind::Think).arm_keys[0].0;
        assert_eq!(mirror(&mirror(&p)), p);
        assert_eq!(mirror(&p)[1][0], p[1][0]);
        assert_eq!(mirror(&p)[1][1], -p[1][1]);
    }
}

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::motion::rotation::{Axis, EulerOrder};
use crate::motion::skeleton::{Channel, Joint};

fn joint(name: &str, parent: Option<usize>, offset: [f64; 3], root: bool) -> Joint {
    let r = |a| Channel::Rotation(a);
    let mut channels = vec![r(Axis::X), r(Axis::Y), r(Axis::Z)];
    if root {
        let p = |a| Channel::Position(a);
        channels.splice(0..0, [p(Axis::X), p(Axis::Y), p(Axis::Z)]);
    }
    Joint {
        name: name.into(),
        parent,
        offset,
        channels,
        end_site: None,
    }
}

/// BEAT's upper-body topology; `extra` inserts a non-canonical joint between Spine2 and Spine3.
fn skeleton(extra: bool) -> Skeleton {
    let mut joints = vec![joint("Hips", None, [0.0, 90.0, 0.0], true)];
    let mut add = |name: &str, parent: usize| {
        joints.push(joint(name, Some(parent), [0.0, 10.0, 0.0], false));
        joints.len() - 1
    };
    let spine = add("Spine", 0);
    let spine1 = add("Spine1", spine);
    let mut spine2 = add("Spine2", spine1);
    if extra {
        spine2 = add("Spine2Twist", spine2);
    }
    let spine3 = add("Spine3", spine2);
    let neck = add("Neck", spine3);
    let neck1 = add("Neck1", neck);
    add("Head", neck1);
    for side in ["Right", "Left"] {
        let s = add(&format!("{side}Shoulder"), spine3);
        let a = add(&format!("{side}Arm"), s);
        let f = add(&format!("{side}ForeArm"), a);
        add(&format!("{side}Hand"), f);
    }
    add("LeftUpLeg", 0);
    Skeleton { joints }
}

fn random_quat(rng: &mut ChaCha8Rng) -> Quat {
    let angles = [
        rng.random_range(-180.0..180.0),
        rng.random_range(-89.0..89.0),
        rng.random_range(-180.0..180.0),
    ];
    Quat::from_euler(EulerOrder::ZYX, angles)
}

fn random_motion(skeleton: &Skeleton, frames: usize, seed: u64) -> Motion {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let frames = (0..frames)
        .map(|_| {
            let mut pose = Motion::rest_pose(skeleton);
            for q in pose.rotations.iter_mut() {
                *q = random_quat(&mut rng);
            }
            pose.translations[0] = [rng.random_range(-50.0..50.0), 90.0, 3.0];
            pose
        })
        .collect();
    Motion {
        skeleton: skeleton.clone(),
        fps: 60.0,
        frames,
    }
}

fn matrix_of(frame: &Frame, slot: usize) -> Quat {
    Quat::from_matrix(&slot_matrix(frame, slot))
}

#[test]
fn frame_is_135_local_matrices_in_canonical_order() {
    let s = skeleton(false);
    let map = JointMap::resolve(&s);
    let mut m = random_motion(&s, 3, 1);
    m.frames[0].rotations[0] = Quat::about(Axis::Y, 70.0);
    let f = features(&m, &map).unwrap();
    assert_eq!(f.len(), 3);
    for slot in 1..15 {
        let j = s.find(CANONICAL_JOINTS[slot]).unwrap();
        let want = m.frames[0].rotations[j];
        assert!(matrix_of(&f[0], slot).angle_between(want) < 1e-4, "{slot}");
        // Row-major: element (0, 1) is at offset 1.
        let mat = want.to_matrix();
        assert!((f[0][9 * slot + 1] as f64 - mat[0][1]).abs() < 1e-6);
        assert!((f[0][9 * slot + 5] as f64 - mat[1][2]).abs() < 1e-6);
    }
    // A pure heading on the root: Spine keeps just its local rotation.
    let spine = m.frames[0].rotations[1];
    assert!(matrix_of(&f[0], 0).angle_between(spine) < 1e-4);
}

#[test]
fn lean_is_folded_into_spine_and_heading_removed() {
    let s = skeleton(false);
    let map = JointMap::resolve(&s);
    let mut m = random_motion(&s, 1, 2);
    let lean = Quat::from_axis_angle([1.0, 0.0, 0.3], 0.4);
    m.frames[0].rotations[0] = Quat::about(Axis::Y, -120.0) * lean;
    let f = features(&m, &map).unwrap();
    let want = lean * m.frames[0].rotations[1];
    assert!(matrix_of(&f[0], 0).angle_between(want) < 1e-4);
}

#[test]
fn features_ignore_root_translation_and_heading() {
    let s = skeleton(false);
    let map = JointMap::resolve(&s);
    let m = random_motion(&s, 20, 3);
    let mut turned = m.clone();
    for (k, pose) in turned.frames.iter_mut().enumerate() {
        pose.rotations[0] = Quat::about(Axis::Y, 17.0 * k as f64 - 100.0) * pose.rotations[0];
        pose.translations[0] = [k as f64 * 3.0, 80.0, -40.0];
    }
    let a = features(&m, &map).unwrap();
    let b = features(&turned, &map).unwrap();
    for (fa, fb) in a.iter().zip(&b) {
        for k in 0..FRAME_DIM {
            assert!((fa[k] - fb[k]).abs() < 1e-5, "{k}: {} vs {}", fa[k], fb[k]);
        }
    }
}

#[test]
fn rest_pose_is_identity_and_values_are_finite() {
    let s = skeleton(false);
    let m = Motion {
        skeleton: s.clone(),
        fps: 60.0,
        frames: vec![Motion::rest_pose(&s)],
    };
    let f = features(&m, &JointMap::resolve(&s)).unwrap();
    for slot in 0..15 {
        for r in 0..3 {
            for c in 0..3 {
                let want = if r == c { 1.0 } else { 0.0 };
                assert!((f[0][9 * slot + 3 * r + c] - want).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn joints_between_canonical_ones_are_folded_in() {
    let s = skeleton(true);
    let map = JointMap::resolve(&s);
    let m = random_motion(&s, 1, 4);
    let f = features(&m, &map).unwrap();
    let twist = s.find("Spine2Twist").unwrap();
    let spine3 = s.find("Spine3").unwrap();
    let want = m.frames[0].rotations[twist] * m.frames[0].rotations[spine3];
    assert!(matrix_of(&f[0], 3).angle_between(want) < 1e-4);
}

#[test]
fn apply_features_inverts_features() {
    for extra in [false, true] {
        let s = skeleton(extra);
        let map = JointMap::resolve(&s);
        let m = random_motion(&s, 10, 5);
        let f = features(&m, &map).unwrap();
        let mut base = random_motion(&s, 1, 6).frames.remove(0);
        base.rotations[0] = Quat::about(Axis::Y, 33.0) * Quat::about(Axis::X, 12.0);
        let poses = apply_features(&s, &map, &f, &base).unwrap();
        assert_eq!(poses.len(), 10);
        let back = features(
            &Motion {
                skeleton: s.clone(),
                fps: 60.0,
                frames: poses.clone(),
            },
            &map,
        )
        .unwrap();
        for (fa, fb) in f.iter().zip(&back) {
            for slot in 0..15 {
                assert!(matrix_of(fa, slot).angle_between(matrix_of(fb, slot)) < 1e-3);
            }
        }
        // Non-canonical joints and the root keep the base pose.
        let leg = s.find("LeftUpLeg").unwrap();
        assert_eq!(poses[3].rotations[leg], base.rotations[leg]);
        assert_eq!(poses[3].rotations[0], base.rotations[0]);
        assert_eq!(poses[3].translations, base.translations);
    }
}

#[test]
fn apply_features_with_upright_root_sets_local_rotations() {
    let s = skeleton(false);
    let map = JointMap::resolve(&s);
    let mut m = random_motion(&s, 4, 7);
    for pose in m.frames.iter_mut() {
        pose.rotations[0] = Quat::IDENTITY;
    }
    let f = features(&m, &map).unwrap();
    let poses = apply_features(&s, &map, &f, &Motion::rest_pose(&s)).unwrap();
    for (p, want) in poses.iter().zip(&m.frames) {
        for name in CANONICAL_JOINTS {
            let j = s.find(name).unwrap();
            assert!(p.rotations[j].angle_between(want.rotations[j]) < 1e-3);
        }
    }
}

#[test]
fn absent_joints_are_identity_and_missing_ones_refused() {
    let mut s = skeleton(false);
    s.joints[4].name = "Chest".into(); // Spine3 under another name
    let m = random_motion(&s, 2, 8);
    let map = JointMap::resolve(&s);
    let err = features(&m, &map).unwrap_err();
    assert!(err.to_string().contains("Spine3"), "{err}");
    let map = JointMap::with_overrides(&s, [("Spine3", "")]).unwrap();
    let f = features(&m, &map).unwrap();
    assert!(matrix_of(&f[0], 3).angle_between(Quat::IDENTITY) < 1e-6);
    // Neck is then relative to Spine2, folding the unmapped Chest in.
    let want = m.frames[0].rotations[4] * m.frames[0].rotations[5];
    assert!(matrix_of(&f[0], 4).angle_between(want) < 1e-4);
}

#[test]
fn other_rates_and_misplaced_joints_are_refused() {
    let s = skeleton(false);
    let map = JointMap::resolve(&s);
    let mut m = random_motion(&s, 2, 9);
    m.fps = 30.0;
    assert!(features(&m, &map)
        .unwrap_err()
        .to_string()
        .contains("resample"));
    m.fps = 60.0;
    // LeftArm mapped to a joint that is not below LeftShoulder.
    let map = JointMap::with_overrides(&s, [("LeftArm", "LeftUpLeg")]).unwrap();
    let err = features(&m, &map).unwrap_err();
    assert!(err.to_string().contains("not below"), "{err}");
    // Two canonical joints on one skeleton joint.
    let map = JointMap::with_overrides(&s, [("Neck1", "Head")]).unwrap();
    let err = features(&m, &map).unwrap_err();
    assert!(err.to_string().contains("shares"), "{err}");
}

#[test]
fn velocity_is_scaled_difference_with_first_copied() {
    let mut frames = vec![[0.0f32; FRAME_DIM]; 3];
    frames[1][0] = 0.5;
    frames[2][0] = 0.25;
    frames[2][134] = -1.0;
    let v = rotational_velocity(&frames, 60.0);
    assert_eq!(v.len(), 3);
    assert_eq!(v[1][0], 30.0);
    assert_eq!(v[2][0], -15.0);
    assert_eq!(v[2][134], -60.0);
    assert_eq!(v[0], v[1]);
    assert_eq!(
        rotational_velocity(&frames[..1], 60.0),
        vec![[0.0; FRAME_DIM]]
    );
    assert!(rotational_velocity(&[], 60.0).is_empty());
}

#[test]
fn heading_is_the_twist_about_y() {
    let h = Quat::about(Axis::Y, 40.0);
    let lean = Quat::from_axis_angle([0.6, 0.0, -0.8], 0.5);
    assert!(heading(h * lean).angle_between(h) < 1e-9);
    assert_eq!(heading(Quat::about(Axis::X, 180.0)), Quat::IDENTITY);
}

//! The motion layer on the two real takes in `../shared/data` (skipped where absent).

mod skip;
use std::path::PathBuf;

use qpgesture::motion::{
    apply_features, bvh, features, mean_pose, mirror, resample, rotational_velocity, JointMap,
    MirrorMap, Motion, CANONICAL_JOINTS, FRAME_DIM,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data");

struct Take {
    file: &'static str,
    fps: f64,
    frames: usize,
    joints: usize,
}

const BEAT: Take = Take {
    file: "beat/2_scott_0_1_1.bvh",
    fps: 15.0,
    frames: 957,
    joints: 75,
};
const ZEGGS: Take = Take {
    file: "zeggs/067_Speech_2_x_1_0.bvh",
    fps: 30.0,
    frames: 2065,
    joints: 75,
};

fn load(take: &Take) -> Option<Motion> {
    let path = PathBuf::from(DATA).join(take.file);
    if !path.exists() {
        skip::skip(format_args!(
            "{} not found (the real data lives in ../shared/data)",
            path.display()
        ));
        return None;
    }
    let (motion, warnings) = bvh::read(&path).unwrap();
    assert!(warnings.is_empty(), "{}: {warnings:?}", take.file);
    Some(motion)
}

fn check_counts(take: &Take) {
    let Some(motion) = load(take) else { return };
    assert_eq!(motion.fps, take.fps, "{}", take.file);
    assert_eq!(motion.frames.len(), take.frames, "{}", take.file);
    assert_eq!(motion.skeleton.joints.len(), take.joints, "{}", take.file);
    for pose in &motion.frames {
        assert_eq!(pose.rotations.len(), take.joints);
        assert_eq!(pose.translations.len(), take.joints);
    }
}

fn check_round_trip(take: &Take) {
    let Some(motion) = load(take) else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("round_trip.bvh");
    bvh::write(&motion, &path).unwrap();
    let (again, warnings) = bvh::read(&path).unwrap();
    assert!(warnings.is_empty());
    assert_eq!(again.skeleton, motion.skeleton);
    assert_eq!(again.fps, motion.fps);
    assert_eq!(again.frames.len(), motion.frames.len());
    let mut worst = 0.0f64;
    for (a, b) in motion.frames.iter().zip(&again.frames) {
        for (qa, qb) in a.rotations.iter().zip(&b.rotations) {
            worst = worst.max(qa.angle_between(*qb));
        }
        for (ta, tb) in a.translations.iter().zip(&b.translations) {
            for k in 0..3 {
                assert!((ta[k] - tb[k]).abs() < 1e-5);
            }
        }
    }
    println!(
        "{}: worst round-trip rotation error {worst:.2e} degrees",
        take.file
    );
    assert!(worst < 1e-4, "{}: {worst} degrees", take.file);
}

fn check_canonical_joints(take: &Take) {
    let Some(motion) = load(take) else { return };
    let map = JointMap::resolve(&motion.skeleton);
    assert!(
        map.missing().is_empty(),
        "{}: missing {:?}",
        take.file,
        map.missing()
    );
    let found = map.found(&motion.skeleton);
    let names: Vec<&str> = found.iter().map(|(_, joint)| *joint).collect();
    assert_eq!(names, CANONICAL_JOINTS, "{}", take.file);
}

fn check_resample(take: &Take) {
    let Some(motion) = load(take) else { return };
    let r = resample(&motion, 60.0);
    let want = take.frames as f64 / take.fps * 60.0;
    assert_eq!(r.fps, 60.0);
    assert!(
        (r.frames.len() as f64 - want).abs() <= 0.5,
        "{}: {}",
        take.file,
        r.frames.len()
    );
    assert!((r.duration() - motion.duration()).abs() < 1.0 / 60.0);
    // Every source frame reappears (15 and 30 divide 60).
    let step = (60.0 / take.fps) as usize;
    for (k, pose) in motion.frames.iter().enumerate().step_by(97) {
        for (a, b) in pose.rotations.iter().zip(&r.frames[k * step].rotations) {
            assert!(a.angle_between(*b) < 1e-9);
        }
    }
}

fn check_features(take: &Take) {
    let Some(motion) = load(take) else { return };
    let map = JointMap::resolve(&motion.skeleton);
    let r = resample(&motion, 60.0);
    let f = features(&r, &map).unwrap();
    assert_eq!(f.len(), r.frames.len());
    assert!(f
        .iter()
        .all(|frame| frame.len() == FRAME_DIM && frame.iter().all(|v| v.is_finite())));
    // Each 3x3 block is a rotation: rows of unit length.
    for frame in f.iter().step_by(101) {
        for slot in 0..15 {
            for row in 0..3 {
                let n: f32 = (0..3).map(|c| frame[9 * slot + 3 * row + c].powi(2)).sum();
                assert!((n - 1.0).abs() < 1e-5);
            }
        }
    }
    let v = rotational_velocity(&f, 60.0);
    assert_eq!(v.len(), f.len());
    assert!(v.iter().flatten().all(|x| x.is_finite()));
    // The frames write back into poses that give the same features.
    let base = mean_pose(&r.frames).unwrap();
    let poses = apply_features(&r.skeleton, &map, &f[..120], &base).unwrap();
    let back = features(
        &Motion {
            skeleton: r.skeleton.clone(),
            fps: 60.0,
            frames: poses,
        },
        &map,
    )
    .unwrap();
    let worst = f
        .iter()
        .zip(&back)
        .flat_map(|(a, b)| a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "{}: {worst}", take.file);
}

fn check_mirror(take: &Take) {
    let Some(motion) = load(take) else { return };
    let map = MirrorMap::new(&motion.skeleton);
    let names = |(a, b): (usize, usize)| {
        (
            motion.skeleton.joints[a].name.as_str(),
            motion.skeleton.joints[b].name.as_str(),
        )
    };
    let pairs: Vec<(&str, &str)> = map.pairs().into_iter().map(names).collect();
    for side in ["Shoulder", "Arm", "ForeArm", "Hand"] {
        let pair = (format!("Right{side}"), format!("Left{side}"));
        assert!(
            pairs
                .iter()
                .any(|(a, b)| (*a, *b) == (pair.0.as_str(), pair.1.as_str())
                    || (*a, *b) == (pair.1.as_str(), pair.0.as_str())),
            "{}: {side} not paired",
            take.file
        );
    }
    println!(
        "{}: {} mirror pairs, skeleton asymmetry {:.4}",
        take.file,
        pairs.len(),
        map.asymmetry(&motion.skeleton)
    );
    let once = mirror(&motion);
    assert_ne!(once.frames, motion.frames);
    let twice = mirror(&once);
    assert_eq!(twice.frames, motion.frames, "{}", take.file);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn beat_take_reads_with_its_counts() {
    check_counts(&BEAT);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn zeggs_take_reads_with_its_counts() {
    check_counts(&ZEGGS);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn beat_take_round_trips() {
    check_round_trip(&BEAT);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn zeggs_take_round_trips() {
    check_round_trip(&ZEGGS);
}

/// BEAT's known defect: a `Frames:` line left at the 120 fps count over fewer data lines.
#[test]
fn frames_line_over_fewer_lines_warns_and_counts_the_lines() {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition \
         Xrotation Yrotation Zrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 6 -2\n\t\tCHANNELS 3 \
         Xrotation Yrotation Zrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t}\n\t}\n}\n\
         MOTION\nFrames: 7669\nFrame Time: 0.008333\n",
    );
    for i in 0..957 {
        let a = i as f64 * 0.1;
        text.push_str(&format!("0 0 0 {a} 0 0 0 {a} 1\n"));
    }
    let (motion, warnings) = bvh::parse(&text, std::path::Path::new("beat.bvh")).unwrap();
    assert_eq!(motion.frames.len(), 957);
    assert_eq!(motion.fps, 120.0);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("7669") && warnings[0].contains("957"));
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn both_takes_have_the_15_canonical_joints() {
    check_canonical_joints(&BEAT);
    check_canonical_joints(&ZEGGS);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn both_takes_resample_to_60_fps() {
    check_resample(&BEAT);
    check_resample(&ZEGGS);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn both_takes_give_finite_features() {
    check_features(&BEAT);
    check_features(&ZEGGS);
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn both_takes_mirrored_twice_are_unchanged() {
    check_mirror(&BEAT);
    check_mirror(&ZEGGS);
}

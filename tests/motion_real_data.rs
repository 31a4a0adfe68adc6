//! The motion layer on the two real takes in `../shared/data` (skipped where absent).

use std::path::PathBuf;

use qpgesture::motion::{bvh, Motion};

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
        println!(
            "skipping: {} not found (the real data lives in ../shared/data)",
            path.display()
        );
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

#[test]
fn beat_take_reads_with_its_counts() {
    check_counts(&BEAT);
}

#[test]
fn zeggs_take_reads_with_its_counts() {
    check_counts(&ZEGGS);
}

#[test]
fn beat_take_round_trips() {
    check_round_trip(&BEAT);
}

#[test]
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

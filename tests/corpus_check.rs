//! `corpus check` on the real takes (skipped where ../shared/data is absent), through the
//! library and through the built binary.

mod skip;
use qpgesture::corpus::check::check;
use std::process::Command;

mod real_data;
use real_data::shared_data;

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn real_takes_are_usable() {
    let Some(data) = shared_data() else { return };
    for (folder, name, fps, frames, words) in [
        ("beat", "2_scott_0_1_1", 15.0, 957, Some(199)),
        ("zeggs", "067_Speech_2_x_1_0", 30.0, 2065, None),
    ] {
        let report = check(&data.join(folder)).unwrap();
        assert!(report.usable, "{folder}: {report:#?}");
        assert!(
            report.problems.is_empty(),
            "{folder}: {:?}",
            report.problems
        );
        assert_eq!(report.takes.len(), 1);
        let take = &report.takes[0];
        assert_eq!(take.name, name);
        assert!(take.usable);
        let motion = take.motion.as_ref().unwrap();
        assert_eq!(motion.source_fps, fps);
        assert_eq!(motion.frames, frames);
        assert_eq!(motion.joints_found.len(), 15, "{:?}", motion.joints_missing);
        assert!(motion.joints_missing.is_empty());
        let audio = take.audio.as_ref().unwrap();
        assert_eq!(audio.sample_rate, 16_000);
        assert!((motion.duration - audio.duration).abs() <= 0.5);
        assert_eq!(take.words.as_ref().map(|w| w.count), words);
        if let Some(w) = &take.words {
            assert!(w.duration <= audio.duration);
        }
    }
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn binary_exits_zero_on_real_takes_and_prints_the_report() {
    let Some(data) = shared_data() else { return };
    let out = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["corpus", "check"])
        .arg(data.join("beat"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("2_scott_0_1_1: usable"), "{stdout}");
    assert!(stdout.contains("957 frames at 15 fps"), "{stdout}");
    assert!(stdout.contains("15/15 canonical joints found"), "{stdout}");
    assert!(stdout.contains("199 words"), "{stdout}");
    assert!(stdout.contains("1 usable, 0 unusable"), "{stdout}");

    let out = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["corpus", "check", "--json"])
        .arg(data.join("zeggs"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["usable"], true);
    assert_eq!(json["takes"][0]["motion"]["source_fps"], 30.0);
    assert_eq!(
        json["takes"][0]["motion"]["joints_missing"]
            .as_array()
            .map(Vec::len),
        Some(0)
    );
}

#[test]
fn binary_exits_2_on_an_unusable_corpus() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.bvh"), "HIERARCHY\nROOT Hips\n{\n").unwrap();
    std::fs::write(dir.path().join("a.wav"), b"not a wav").unwrap();
    std::fs::write(dir.path().join("b.bvh"), "").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["corpus", "check"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "{stdout}");
    assert!(stdout.contains("a: UNUSABLE"), "{stdout}");
    assert!(stdout.contains("motion unreadable"), "{stdout}");
    assert!(stdout.contains("audio unreadable"), "{stdout}");
    assert!(stdout.contains("b.bvh has no b.wav"), "{stdout}");
    assert!(stdout.contains("corpus NOT usable"), "{stdout}");

    let empty = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_qpgesture"))
        .args(["corpus", "check"])
        .arg(empty.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

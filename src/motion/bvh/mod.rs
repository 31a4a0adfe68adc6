//! BVH motion files: any hierarchy, 0/3/6-channel joints, any Euler order, End Sites.
//!
//! Position channels replace the offset on their axes (the usual reading of a root's
//! `Xposition Yposition Zposition`); rotation channels `A B C` give `R_A · R_B · R_C`. Frame
//! times within 1e-6 s of an integer rate read as that rate (see [`fps_from_frame_time`]).

mod parse;
mod write;

pub use parse::{fps_from_frame_time, parse, read};
pub use write::{to_string, write};

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::motion::rotation::{Axis, EulerOrder, Quat};
    use crate::motion::skeleton::Channel;
    use crate::Error;

    const SAMPLE: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 90.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 -1
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tJOINT Fixed Joint {
\t\t\tOFFSET 1 2 3
\t\t\tCHANNELS 0
\t\t\tJOINT Head
\t\t\t{
\t\t\t\tOFFSET 0 5 0
\t\t\t\tCHANNELS 3 Yrotation Xrotation Zrotation
\t\t\t\tEnd Site
\t\t\t\t{
\t\t\t\t\tOFFSET 0 3 0
\t\t\t\t}
\t\t\t}
\t\t}
\t}
\tJOINT LeftUpLeg
\t{
\t\tOFFSET 8 0 0
\t\tCHANNELS 6 Xposition Yposition Zposition Xrotation Zrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 91 2 10 20 30 5 -6 7 80 -45 12 8 0 0 1 2 3
-1 89 -2 -170 89.9 179 0 0 0 0 0 0 8.5 0.1 -0.2 -1 -2 -3
";

    fn p() -> &'static Path {
        Path::new("sample.bvh")
    }

    fn parse_err(text: &str) -> (usize, String) {
        match parse(text, p()) {
            Err(Error::Parse { line, message, .. }) => (line, message),
            Err(e) => panic!("expected a parse error, got {e}"),
            Ok(_) => panic!("expected a parse error for:\n{text}"),
        }
    }

    #[test]
    fn reads_hierarchy_channels_and_end_sites() {
        let (motion, warnings) = parse(SAMPLE, p()).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let s = &motion.skeleton;
        let names: Vec<&str> = s.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["Hips", "Spine", "Fixed Joint", "Head", "LeftUpLeg"]);
        let parents: Vec<Option<usize>> = s.joints.iter().map(|j| j.parent).collect();
        assert_eq!(parents, [None, Some(0), Some(1), Some(2), Some(0)]);
        assert_eq!(s.joints[2].offset, [1.0, 2.0, 3.0]);
        assert!(s.joints[2].channels.is_empty());
        assert_eq!(s.joints[3].end_site, Some([0.0, 3.0, 0.0]));
        assert_eq!(s.joints[4].end_site, Some([0.0, -40.0, 0.0]));
        assert_eq!(s.joints[1].end_site, None);
        assert_eq!(s.channel_count(), 18);
        assert_eq!(
            s.joints[0].euler_order(),
            Some(EulerOrder([Axis::Z, Axis::Y, Axis::X]))
        );
        assert_eq!(s.joints[4].channels[3], Channel::Rotation(Axis::X));
        assert_eq!(motion.fps, 30.0);
        assert_eq!(motion.frames.len(), 2);
    }

    #[test]
    fn frame_values_become_translations_and_rotations() {
        let (motion, _) = parse(SAMPLE, p()).unwrap();
        let f = &motion.frames[0];
        assert_eq!(f.translations[0], [1.0, 91.0, 2.0]);
        assert_eq!(f.translations[1], [0.0, 10.0, -1.0]);
        assert_eq!(f.translations[2], [1.0, 2.0, 3.0]);
        assert_eq!(f.translations[4], [8.0, 0.0, 0.0]);
        let root = Quat::from_euler(EulerOrder::ZYX, [10.0, 20.0, 30.0]);
        assert!(f.rotations[0].angle_between(root) < 1e-9);
        let spine = Quat::from_euler(EulerOrder::XYZ, [5.0, -6.0, 7.0]);
        assert!(f.rotations[1].angle_between(spine) < 1e-9);
        assert_eq!(f.rotations[2], Quat::IDENTITY);
        let head = Quat::from_euler(EulerOrder::YXZ, [80.0, -45.0, 12.0]);
        assert!(f.rotations[3].angle_between(head) < 1e-9);
        let leg = Quat::from_euler(EulerOrder::XZY, [1.0, 2.0, 3.0]);
        assert!(f.rotations[4].angle_between(leg) < 1e-9);
    }

    #[test]
    fn write_then_read_keeps_hierarchy_and_rotations() {
        let (motion, _) = parse(SAMPLE, p()).unwrap();
        let text = to_string(&motion);
        let (again, warnings) = parse(&text, p()).unwrap();
        assert!(warnings.is_empty());
        assert_eq!(again.skeleton, motion.skeleton);
        assert_eq!(again.fps, motion.fps);
        assert_eq!(again.frames.len(), motion.frames.len());
        for (a, b) in motion.frames.iter().zip(&again.frames) {
            for (qa, qb) in a.rotations.iter().zip(&b.rotations) {
                assert!(qa.angle_between(*qb) < 1e-4);
            }
            for (ta, tb) in a.translations.iter().zip(&b.translations) {
                for k in 0..3 {
                    assert!((ta[k] - tb[k]).abs() < 1e-6);
                }
            }
        }
        // Writing what was read is stable.
        assert_eq!(to_string(&again), text);
    }

    #[test]
    fn write_and_read_a_file() {
        let (motion, _) = parse(SAMPLE, p()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bvh");
        write(&motion, &path).unwrap();
        let (again, _) = read(&path).unwrap();
        assert_eq!(again.skeleton, motion.skeleton);
        assert!(matches!(
            read(&dir.path().join("missing.bvh")),
            Err(Error::Io { .. })
        ));
    }

    #[test]
    fn frame_time_is_written_in_full_and_rates_snap() {
        let (mut motion, _) = parse(SAMPLE, p()).unwrap();
        motion.fps = 60.0;
        let text = to_string(&motion);
        assert!(
            text.contains("Frame Time: 0.016666666666666666\n"),
            "{text}"
        );
        assert_eq!(parse(&text, p()).unwrap().0.fps, 60.0);
        assert_eq!(fps_from_frame_time(0.0666667), 15.0);
        assert_eq!(fps_from_frame_time(0.008333), 120.0);
        assert_eq!(fps_from_frame_time(0.03333333333333333), 30.0);
        assert!((fps_from_frame_time(1.0 / 29.97) - 29.97).abs() < 1e-9);
    }

    #[test]
    fn frames_line_disagreeing_with_data_warns_and_counts_lines() {
        let text = SAMPLE.replace("Frames: 2", "Frames: 7669");
        let (motion, warnings) = parse(&text, p()).unwrap();
        assert_eq!(motion.frames.len(), 2);
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("7669"), "{warnings:?}");
        let text = SAMPLE.replace("Frames: 2", "Frames: 1");
        let (motion, warnings) = parse(&text, p()).unwrap();
        assert_eq!((motion.frames.len(), warnings.len()), (2, 1));
    }

    #[test]
    fn blank_lines_crlf_and_bom_are_tolerated() {
        let text = format!("\u{feff}{}\n\n", SAMPLE.replace('\n', "\r\n"));
        let (motion, warnings) = parse(&text, p()).unwrap();
        assert_eq!(motion.frames.len(), 2);
        assert!(warnings.is_empty());
    }

    #[test]
    fn malformed_frames_give_line_numbers() {
        let data_line = SAMPLE.lines().count(); // the last frame line
        let text = SAMPLE.replace("-1 -2 -3\n", "-1 -2\n");
        let (line, message) = parse_err(&text);
        assert_eq!(line, data_line);
        assert!(
            message.contains("expected 18 values, found 17"),
            "{message}"
        );
        let text = SAMPLE.replace("8.5 0.1", "8.5 abc");
        let (line, message) = parse_err(&text);
        assert_eq!(line, data_line);
        assert!(message.contains("abc"));
        let text = SAMPLE.replace("8.5 0.1", "8.5 nan");
        assert_eq!(parse_err(&text).0, data_line);
        let text = SAMPLE.replace("8.5 0.1", "8.5 0.1 7");
        assert_eq!(parse_err(&text).0, data_line);
    }

    #[test]
    fn frame_times_without_a_finite_rate_are_refused() {
        for bad in ["0", "-0.1", "1e-320"] {
            let text = SAMPLE.replace("Frame Time: 0.0333333", &format!("Frame Time: {bad}"));
            assert!(parse_err(&text).1.contains("bad frame time"), "{bad}");
        }
    }

    #[test]
    fn malformed_hierarchies_give_line_numbers() {
        let (line, message) = parse_err(&SAMPLE.replace(
            "Yrotation Xrotation Zrotation",
            "Yrotation Qrotation Zrotation",
        ));
        assert_eq!(line, 16);
        assert!(message.contains("Qrotation"), "{message}");
        let (line, _) = parse_err(&SAMPLE.replace("OFFSET 0 10 -1", "OFFSET 0 ten -1"));
        assert_eq!(line, 8);
        let (line, _) = parse_err(&SAMPLE.replace("CHANNELS 0", "CHANNELS 2 Xrotation Yrotation"));
        assert_eq!(line, 12);
        // A missing closing brace: MOTION arrives inside the root.
        let idx = SAMPLE.find("}\nMOTION").unwrap();
        let text = format!("{}{}", &SAMPLE[..idx], &SAMPLE[idx + 2..]);
        let (line, message) = parse_err(&text);
        assert!(message.contains("missing `}`"), "{message}");
        assert_eq!(line, 33);
        let (line, _) = parse_err(&SAMPLE.replace("HIERARCHY", "HIERARCH"));
        assert_eq!(line, 1);
        let (_, message) = parse_err(&SAMPLE.replace("Frame Time: 0.0333333", "Frame Time: 0"));
        assert!(message.contains("frame time"));
        let (line, _) = parse_err(&SAMPLE.replace("Frames: 2", "Frames: two"));
        assert_eq!(line, 35);
        let (_, message) = parse_err(&SAMPLE.replace("JOINT Head", "JOINT"));
        assert!(message.contains("without a name"), "{message}");
        let (_, message) = parse_err(&SAMPLE.replace(
            "Zrotation Yrotation Xrotation",
            "Zrotation Zrotation Xrotation",
        ));
        assert!(message.contains("twice"));
    }

    #[test]
    fn truncated_files_are_errors_not_panics() {
        for cut in [0, 5, 9, 40, 200, 400, 560, 600] {
            let end = SAMPLE
                .char_indices()
                .nth(cut)
                .map_or(SAMPLE.len(), |(i, _)| i);
            let text = &SAMPLE[..end];
            if let Ok((motion, _)) = parse(text, p()) {
                panic!(
                    "cut at {cut} parsed into {} joints",
                    motion.skeleton.joints.len()
                );
            }
        }
        // Cut at every byte: never a panic.
        for end in 0..SAMPLE.len() {
            let _ = parse(&SAMPLE[..end], p());
        }
        assert!(parse("", p()).is_err());
    }

    #[test]
    fn degenerate_hierarchies_are_errors() {
        let deep = format!(
            "HIERARCHY\nROOT a\n{{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n{}",
            "JOINT j\n{\nOFFSET 0 1 0\n".repeat(10_000)
        );
        let (_, message) = parse_err(&deep);
        assert!(message.contains("deeper"), "{message}");
        let no_channels = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 99999999999\nFrame Time: 0.1\n";
        let (_, message) = parse_err(no_channels);
        assert!(message.contains("no channels"), "{message}");
        let (_, message) = parse_err("HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.1\n");
        assert!(message.contains("no joints"), "{message}");
    }
}

//! The BVH writer: the skeleton's hierarchy and channel orders as read, 6 decimals per value.

use std::fmt::Write as _;
use std::path::Path;

use crate::motion::rotation::Quat;
use crate::motion::skeleton::{Channel, Skeleton};
use crate::motion::{Motion, Pose};
use crate::{Error, Result};

pub fn write(motion: &Motion, path: &Path) -> Result<()> {
    std::fs::write(path, to_string(motion)).map_err(|e| Error::io(path, e))
}

/// The BVH text of a motion. Values are written with 6 decimals (5e-7 degrees of rounding),
/// the frame time with the shortest text that reads back as exactly `1 / fps`.
pub fn to_string(motion: &Motion) -> String {
    let skeleton = &motion.skeleton;
    let values_per_frame = skeleton.channel_count();
    let mut out = String::with_capacity(4096 + motion.frames.len() * values_per_frame * 11);
    out.push_str("HIERARCHY\n");
    let children = children_lists(skeleton);
    for (i, joint) in skeleton.joints.iter().enumerate() {
        if joint.parent.is_none() {
            write_joint(&mut out, skeleton, &children, i, 0);
        }
    }
    out.push_str("MOTION\n");
    let _ = writeln!(out, "Frames: {}", motion.frames.len());
    let _ = writeln!(out, "Frame Time: {}", 1.0 / motion.fps);
    for pose in &motion.frames {
        write_frame(&mut out, skeleton, pose);
    }
    out
}

fn children_lists(skeleton: &Skeleton) -> Vec<Vec<usize>> {
    let mut children = vec![Vec::new(); skeleton.joints.len()];
    for (i, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent.filter(|p| *p < children.len()) {
            children[p].push(i);
        }
    }
    children
}

fn write_joint(
    out: &mut String,
    skeleton: &Skeleton,
    children: &[Vec<usize>],
    index: usize,
    depth: usize,
) {
    let joint = &skeleton.joints[index];
    let pad = "\t".repeat(depth);
    let keyword = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let _ = writeln!(out, "{pad}{keyword} {}", joint.name);
    let _ = writeln!(out, "{pad}{{");
    let [x, y, z] = joint.offset;
    let _ = writeln!(out, "{pad}\tOFFSET {x:.6} {y:.6} {z:.6}");
    let _ = write!(out, "{pad}\tCHANNELS {}", joint.channels.len());
    for channel in &joint.channels {
        let (axis, kind) = match channel {
            Channel::Position(a) => (a, "position"),
            Channel::Rotation(a) => (a, "rotation"),
        };
        let _ = write!(out, " {}{kind}", axis.letter());
    }
    out.push('\n');
    for &child in &children[index] {
        write_joint(out, skeleton, children, child, depth + 1);
    }
    if let Some([x, y, z]) = joint.end_site {
        let _ = writeln!(out, "{pad}\tEnd Site");
        let _ = writeln!(out, "{pad}\t{{");
        let _ = writeln!(out, "{pad}\t\tOFFSET {x:.6} {y:.6} {z:.6}");
        let _ = writeln!(out, "{pad}\t}}");
    }
    let _ = writeln!(out, "{pad}}}");
}

/// Missing entries in a short pose are written as the offset and identity.
fn write_frame(out: &mut String, skeleton: &Skeleton, pose: &Pose) {
    let mut first = true;
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if joint.channels.is_empty() {
            continue;
        }
        let translation = pose.translations.get(j).copied().unwrap_or(joint.offset);
        let angles = joint.euler_order().map(|order| {
            let q = pose.rotations.get(j).copied().unwrap_or(Quat::IDENTITY);
            q.to_euler(order)
        });
        let mut rotation_index = 0;
        for channel in &joint.channels {
            let v = match channel {
                Channel::Position(a) => translation[a.index()],
                Channel::Rotation(_) => {
                    let v = angles.map_or(0.0, |a| a[rotation_index]);
                    rotation_index += 1;
                    v
                }
            };
            if !first {
                out.push(' ');
            }
            first = false;
            // `-0.000000` reads the same; write it as `0.000000`.
            let v = if v.abs() < 5e-7 { 0.0 } else { v };
            let _ = write!(out, "{v:.6}");
        }
    }
    out.push('\n');
}

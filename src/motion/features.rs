//! The 135-number motion frame of docs/FORMATS.md and its inverse.
//!
//! Per canonical joint, its rotation relative to its canonical parent (`CANONICAL_PARENTS`) as a
//! row-major 3×3 matrix. Joints between a canonical joint and its canonical parent in the rig
//! are folded in, so for BEAT's skeleton these are exactly the local rotations. Spine's
//! reference is the heading-free root: the root's rotation is split as `H · L` with `H` the
//! twist about +Y (swing-twist decomposition) and `L` the lean, a rotation about a horizontal
//! axis; `H` is removed and `L` stays in Spine. The root translation is dropped. A joint
//! declared absent by the joint map is the identity.

use super::canonical::{JointMap, Resolved, CANONICAL_JOINTS, CANONICAL_PARENTS};
use super::rotation::{Mat3, Quat};
use super::skeleton::Skeleton;
use super::{Motion, Pose};
use crate::{Error, Result};

pub const FRAME_DIM: usize = 135;
/// The rate features are defined at.
pub const FEATURE_FPS: f64 = 60.0;

pub type Frame = [f32; FRAME_DIM];

/// The heading (twist about +Y) of a rotation; identity when undefined (a 180° tilt).
pub fn heading(q: Quat) -> Quat {
    let n = (q.w * q.w + q.y * q.y).sqrt();
    if n < 1e-12 {
        Quat::IDENTITY
    } else {
        Quat::new(q.w / n, 0.0, q.y / n, 0.0)
    }
}

/// Which skeleton joints the features read and write, checked once per skeleton.
struct Plan {
    /// Per slot: the skeleton joint, or `None` when declared absent.
    joints: [Option<usize>; 15],
    /// Per slot: the skeleton joint of its nearest present canonical ancestor.
    references: [Option<usize>; 15],
    /// The root whose heading is removed.
    root: usize,
}

impl Plan {
    fn new(skeleton: &Skeleton, map: &JointMap) -> Result<Plan> {
        map.check(skeleton)?;
        let n = skeleton.joints.len();
        if skeleton
            .joints
            .iter()
            .enumerate()
            .any(|(i, j)| j.parent.is_some_and(|p| p >= i))
        {
            return Err(Error::mismatch(
                "skeleton",
                "a joint comes before its parent",
            ));
        }
        let joints: [Option<usize>; 15] = std::array::from_fn(|s| match map.entries()[s] {
            Resolved::Joint(i) => Some(i),
            Resolved::Absent | Resolved::Missing => None,
        });
        let mut seen = vec![false; n];
        for (slot, j) in joints.iter().enumerate() {
            if let Some(j) = *j {
                if std::mem::replace(&mut seen[j], true) {
                    return Err(Error::mismatch(
                        "joint map",
                        format!(
                            "{} shares its joint with another canonical joint",
                            CANONICAL_JOINTS[slot]
                        ),
                    ));
                }
            }
        }
        let references: [Option<usize>; 15] = std::array::from_fn(|slot| {
            let mut up = CANONICAL_PARENTS[slot];
            while let Some(p) = up {
                if joints[p].is_some() {
                    return joints[p];
                }
                up = CANONICAL_PARENTS[p];
            }
            None
        });
        for slot in 0..15 {
            if let (Some(j), Some(r)) = (joints[slot], references[slot]) {
                if !is_ancestor(skeleton, r, j) {
                    return Err(Error::mismatch(
                        "joint map",
                        format!(
                            "{} (`{}`) is not below `{}` in the skeleton",
                            CANONICAL_JOINTS[slot],
                            skeleton.joints[j].name,
                            skeleton.joints[r].name
                        ),
                    ));
                }
            }
        }
        let first = joints.iter().flatten().next().copied().unwrap_or(0);
        let mut root = first;
        while let Some(p) = skeleton.joints.get(root).and_then(|j| j.parent) {
            root = p;
        }
        Ok(Plan {
            joints,
            references,
            root,
        })
    }
}

fn is_ancestor(skeleton: &Skeleton, ancestor: usize, joint: usize) -> bool {
    let mut at = skeleton.joints[joint].parent;
    while let Some(p) = at {
        if p == ancestor {
            return true;
        }
        at = skeleton.joints[p].parent;
    }
    false
}

fn check_pose(skeleton: &Skeleton, pose: &Pose, what: &str) -> Result<()> {
    let n = skeleton.joints.len();
    if pose.rotations.len() != n || pose.translations.len() != n {
        return Err(Error::mismatch(
            what,
            format!(
                "{} rotations and {} translations for a skeleton of {n} joints",
                pose.rotations.len(),
                pose.translations.len()
            ),
        ));
    }
    Ok(())
}

/// Global rotations of every joint, with the heading of `plan.root` removed from all roots.
fn heading_free_globals(skeleton: &Skeleton, pose: &Pose, root: usize) -> Vec<Quat> {
    let unheading = heading(pose.rotations[root]).conjugate();
    let mut globals: Vec<Quat> = Vec::with_capacity(skeleton.joints.len());
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let parent = joint.parent.map_or(unheading, |p| globals[p]);
        globals.push(parent * pose.rotations[j]);
    }
    globals
}

/// The 135 numbers of one pose.
fn frame_of(skeleton: &Skeleton, plan: &Plan, pose: &Pose) -> Frame {
    let globals = heading_free_globals(skeleton, pose, plan.root);
    let mut frame = [0.0f32; FRAME_DIM];
    for slot in 0..15 {
        let relative = match plan.joints[slot] {
            Some(j) => {
                let reference = plan.references[slot].map_or(Quat::IDENTITY, |r| globals[r]);
                reference.conjugate() * globals[j]
            }
            None => Quat::IDENTITY,
        };
        let m = relative.to_matrix();
        for (k, v) in m.iter().flatten().enumerate() {
            frame[9 * slot + k] = *v as f32;
        }
    }
    frame
}

/// The feature frames of a 60 fps motion (resample first: other rates are refused).
pub fn features(motion: &Motion, map: &JointMap) -> Result<Vec<Frame>> {
    if (motion.fps - FEATURE_FPS).abs() > 1e-6 {
        return Err(Error::mismatch(
            "motion",
            format!(
                "features are defined at 60 fps, this motion is {} fps (resample first)",
                motion.fps
            ),
        ));
    }
    let plan = Plan::new(&motion.skeleton, map)?;
    motion
        .frames
        .iter()
        .map(|pose| {
            check_pose(&motion.skeleton, pose, "motion frame")?;
            Ok(frame_of(&motion.skeleton, &plan, pose))
        })
        .collect()
}

/// `v[t] = (x[t] − x[t−1]) · fps` within one take, `v[0] = v[1]` (zero for a single frame).
pub fn rotational_velocity(features: &[Frame], fps: f64) -> Vec<Frame> {
    let mut out: Vec<Frame> = Vec::with_capacity(features.len());
    for t in 1..features.len() {
        out.push(std::array::from_fn(|k| {
            ((features[t][k] as f64 - features[t - 1][k] as f64) * fps) as f32
        }));
    }
    match out.first().copied() {
        Some(first) => out.insert(0, first),
        None if !features.is_empty() => out.push([0.0; FRAME_DIM]),
        None => {}
    }
    out
}

/// The matrix of slot `slot` in a frame.
pub fn slot_matrix(frame: &Frame, slot: usize) -> Mat3 {
    std::array::from_fn(|r| std::array::from_fn(|c| frame[9 * slot + 3 * r + c] as f64))
}

/// Poses whose features are `frames`: `base` (for example the corpus mean pose) with the
/// canonical joints' local rotations set so that [`features`] gives `frames` back. The base
/// root keeps its rotation and translation; the features' heading-free frame is placed at the
/// base root's heading. Matrices need not be orthonormal (the nearest rotation is taken).
pub fn apply_features(
    skeleton: &Skeleton,
    map: &JointMap,
    frames: &[Frame],
    base: &Pose,
) -> Result<Vec<Pose>> {
    let plan = Plan::new(skeleton, map)?;
    check_pose(skeleton, base, "base pose")?;
    let mut slot_of = vec![None; skeleton.joints.len()];
    for (slot, j) in plan.joints.iter().enumerate() {
        if let Some(j) = *j {
            slot_of[j] = Some(slot);
        }
    }
    let frame_heading = heading(base.rotations[plan.root]);
    Ok(frames
        .iter()
        .map(|frame| {
            let mut pose = base.clone();
            let mut globals: Vec<Quat> = Vec::with_capacity(skeleton.joints.len());
            for (j, joint) in skeleton.joints.iter().enumerate() {
                let parent = joint.parent.map_or(Quat::IDENTITY, |p| globals[p]);
                let global = match slot_of[j] {
                    Some(slot) => {
                        let relative = Quat::from_matrix_nearest(&slot_matrix(frame, slot));
                        let reference = plan.references[slot].map_or(frame_heading, |r| globals[r]);
                        let global = reference * relative;
                        pose.rotations[j] = (parent.conjugate() * global).normalize();
                        global
                    }
                    None => parent * pose.rotations[j],
                };
                globals.push(global);
            }
            pose
        })
        .collect())
}

#[cfg(test)]
mod tests;

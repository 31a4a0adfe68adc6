//! The motion every evaluation metric reads: the 15 canonical joints' positions per frame.
//!
//! From a BVH take: resampled to the evaluation rate ([`resample`]), forward kinematics
//! ([`forward`]), then per frame the 15 canonical joints ([`CANONICAL_JOINTS`] order) relative to
//! the skeleton root's global position and in the root's heading frame (the root's yaw about +Y,
//! [`heading`], removed), in the file's units (centimetres for BEAT and ZEGGS). So positions
//! do not depend on where the speaker stands or which way they face, and two rigs' numbers are
//! comparable as far as their proportions are.
//!
//! A canonical joint the rig lacks (not found, or declared absent) takes the position of its
//! nearest found canonical ancestor (`CANONICAL_PARENTS`), or the root's (the origin) when none
//! is found. The eight arm joints (both shoulders, arms, forearms and hands) must be found: the
//! speed metrics are about them.

use crate::motion::canonical::{JointMap, CANONICAL_JOINTS, CANONICAL_PARENTS};
use crate::motion::features::heading;
use crate::motion::kinematics::forward;
use crate::motion::{bvh, resample, Motion};
use crate::{Error, Result};
use std::path::Path;

/// Canonical slots of the eight arm joints: RightShoulder..RightHand, LeftShoulder..LeftHand.
pub const ARM_JOINTS: [usize; 8] = [7, 8, 9, 10, 11, 12, 13, 14];
/// Numbers per frame of positions: 15 joints × (x, y, z).
pub const POSITION_DIM: usize = 45;

/// One frame: per canonical joint its (x, y, z) in cm, root-relative and heading-free.
pub type Positions = [[f64; 3]; 15];

/// A take's canonical joint positions at a fixed rate.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalMotion {
    pub fps: f64,
    pub positions: Vec<Positions>,
}

impl EvalMotion {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Frame-major, joint-major x, y, z as f32: the layout of `corpus positions` and the
    /// motion encoder's input.
    pub fn flat_f32(&self) -> Vec<f32> {
        self.positions
            .iter()
            .flatten()
            .flatten()
            .map(|&x| x as f32)
            .collect()
    }

    /// Frame `t` as the 45 numbers joint-major (x, y, z per joint), as the motion encoder takes.
    pub fn flat(&self, t: usize) -> [f64; POSITION_DIM] {
        let mut v = [0.0; POSITION_DIM];
        for (j, p) in self.positions[t].iter().enumerate() {
            v[3 * j..3 * j + 3].copy_from_slice(p);
        }
        v
    }
}

/// Reads `path` and computes its eval positions at `fps`. A missing file is
/// [`crate::ErrorKind::NotFound`]; a rig without the arm joints a [`Error::Mismatch`] naming
/// the file.
pub fn read_positions(path: &Path, fps: f64) -> Result<EvalMotion> {
    positions(&read_bvh(path)?, fps).map_err(|e| in_file(e, path))
}

/// The motion of the BVH file `path`; a missing file is [`crate::ErrorKind::NotFound`].
pub fn read_bvh(path: &Path) -> Result<Motion> {
    if !path.is_file() {
        return Err(Error::NotFound(format!(
            "{}: no such BVH file",
            path.display()
        )));
    }
    Ok(bvh::read(path)?.0)
}

/// A mismatch error of [`positions`] with the file it is about named.
pub fn in_file(e: Error, path: &Path) -> Error {
    match e {
        Error::Mismatch { what, message } => {
            Error::mismatch(format!("{} ({what})", path.display()), message)
        }
        other => other,
    }
}

/// The eval positions of `motion` at `fps` (see the module documentation).
pub fn positions(motion: &Motion, fps: f64) -> Result<EvalMotion> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::invalid(format!(
            "evaluation rate {fps} is not a positive number of frames per second"
        )));
    }
    let skeleton = &motion.skeleton;
    if skeleton.joints.is_empty() {
        return Err(Error::mismatch("skeleton", "no joints"));
    }
    let map = JointMap::resolve(skeleton);
    let missing: Vec<&str> = ARM_JOINTS
        .iter()
        .filter(|&&s| map.index(s).is_none())
        .map(|&s| CANONICAL_JOINTS[s])
        .collect();
    if !missing.is_empty() {
        return Err(Error::mismatch(
            "skeleton",
            format!(
                "the arm joints {} are not found (the evaluation needs all eight)",
                missing.join(", ")
            ),
        ));
    }
    // Per slot the skeleton joint whose position it takes; `None`: the root (origin).
    let source: [Option<usize>; 15] = std::array::from_fn(|slot| {
        let mut at = Some(slot);
        while let Some(s) = at {
            if let Some(j) = map.index(s) {
                return Some(j);
            }
            at = CANONICAL_PARENTS[s];
        }
        None
    });
    let root = 0;
    let motion = resample(motion, fps);
    let mut out = Vec::with_capacity(motion.frames.len());
    for pose in &motion.frames {
        let g = forward(skeleton, pose)?;
        let origin = g.positions[root];
        let unturn = heading(g.rotations[root]).conjugate();
        out.push(std::array::from_fn(|slot| match source[slot] {
            None => [0.0; 3],
            Some(j) => {
                let p = g.positions[j];
                unturn.rotate([p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]])
            }
        }));
    }
    Ok(EvalMotion {
        fps: motion.fps,
        positions: out,
    })
}

/// Per frame, the mean speed (cm/s) of the eight arm joints: `|p[t] − p[t−1]| · fps` averaged
/// over [`ARM_JOINTS`]. Frame 0 repeats frame 1's value so that the curve has one value per
/// frame (value `t` belongs to time `t / fps`); a take of one frame gives `[0]`.
pub fn gesture_speed(motion: &EvalMotion) -> Vec<f64> {
    let p = &motion.positions;
    if p.len() < 2 {
        return vec![0.0; p.len()];
    }
    let mut speed: Vec<f64> = Vec::with_capacity(p.len());
    speed.push(0.0);
    for t in 1..p.len() {
        let sum: f64 = ARM_JOINTS
            .iter()
            .map(|&j| distance(p[t][j], p[t - 1][j]))
            .sum();
        speed.push(sum / ARM_JOINTS.len() as f64 * motion.fps);
    }
    speed[0] = speed[1];
    speed
}

pub(crate) fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::bvh;

    /// A root (`Hips`) with the canonical chain: spine joints 10 cm apart along +Y, each
    /// shoulder 5 cm to its side of Spine3, then arm, forearm and hand 10 cm further out.
    /// Neck1 is left out of the rig. Two frames: the root at x = 100, then turned 90° about +Y
    /// and at x = 110.
    fn rig() -> String {
        let mut s = String::from(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
        );
        let chain = ["Spine", "Spine1", "Spine2", "Spine3"];
        for j in chain {
            s += &format!(
                "JOINT {j}\n{{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
            );
        }
        s += "JOINT Neck\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
        s += "JOINT Head\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 5 0\n}\n}\n}\n";
        for (side, x) in [("Right", -1.0), ("Left", 1.0)] {
            s += &format!("JOINT {side}Shoulder\n{{\nOFFSET {} 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n", 5.0 * x);
            for j in ["Arm", "ForeArm", "Hand"] {
                s += &format!("JOINT {side}{j}\n{{\nOFFSET {} 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n", 10.0 * x);
            }
            s += "End Site\n{\nOFFSET 1 0 0\n}\n}\n}\n}\n}\n";
        }
        s += &"}\n".repeat(chain.len() + 1);
        let zeros = " 0 0 0".repeat(14);
        s += &format!(
            "MOTION\nFrames: 2\nFrame Time: 0.5\n100 90 0 0 0 0{zeros}\n110 90 0 0 0 90{zeros}\n"
        );
        s
    }

    #[test]
    fn positions_are_root_relative_heading_free_and_fill_absent_joints() {
        let (motion, _) = bvh::parse(&rig(), Path::new("rig.bvh")).unwrap();
        let m = positions(&motion, 2.0).unwrap();
        assert_eq!(m.len(), 2);
        // Spine 10 above the root; Spine3 40; Neck 50; Neck1 (absent) takes Neck's; Head 60.
        assert_eq!(m.positions[0][0], [0.0, 10.0, 0.0]);
        assert_eq!(m.positions[0][4], [0.0, 50.0, 0.0]);
        assert_eq!(m.positions[0][5], m.positions[0][4]);
        assert_eq!(m.positions[0][6], [0.0, 60.0, 0.0]);
        // RightHand: 5 + 10 + 10 + 10 = 35 cm to −X at Spine3's height.
        assert_eq!(m.positions[0][10], [-35.0, 40.0, 0.0]);
        // Frame 1: moved and turned, but root-relative and heading-free it is the same pose.
        for j in 0..15 {
            for k in 0..3 {
                assert!((m.positions[1][j][k] - m.positions[0][j][k]).abs() < 1e-9);
            }
        }
        assert!(gesture_speed(&m).iter().all(|s| s.abs() < 1e-9));
    }

    #[test]
    fn a_rig_without_arms_is_refused() {
        let text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n0 0 0\n";
        let (motion, _) = bvh::parse(text, Path::new("x.bvh")).unwrap();
        let e = positions(&motion, 60.0).unwrap_err();
        assert!(e.to_string().contains("RightShoulder"), "{e}");
    }

    /// Hands 1 cm apart between frames at 10 fps, other arm joints still: the mean over 8 arm
    /// joints is 2 · 1 cm · 10 / 8 = 2.5 cm/s.
    #[test]
    fn gesture_speed_by_hand() {
        let a = [[0.0; 3]; 15];
        let mut b = a;
        b[10] = [1.0, 0.0, 0.0];
        b[14] = [0.0, 0.0, -1.0];
        let m = EvalMotion {
            fps: 10.0,
            positions: vec![a, b, b],
        };
        let s = gesture_speed(&m);
        assert_eq!(s.len(), 3);
        assert!((s[1] - 2.5).abs() < 1e-12);
        assert_eq!(s[0], s[1]);
        assert_eq!(s[2], 0.0);
    }
}

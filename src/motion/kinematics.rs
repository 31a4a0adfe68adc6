//! Forward kinematics: the global position and rotation of every joint of a pose.
//!
//! A joint's global rotation is its parent's global rotation times its local rotation; its
//! global position is the parent's global position plus the parent's global rotation applied to
//! the joint's local translation (its offset, or its position channels, as [`super::bvh`]
//! reads them). A root's global values are its local ones. Units are the file's (centimetres
//! for BEAT and ZEGGS).

use super::rotation::Quat;
use super::skeleton::Skeleton;
use super::Pose;
use crate::{Error, Result};

/// Global position and rotation of every joint, in skeleton order.
#[derive(Debug, Clone, PartialEq)]
pub struct GlobalPose {
    pub positions: Vec<[f64; 3]>,
    pub rotations: Vec<Quat>,
}

/// The global pose of `pose` on `skeleton`. Fails when the pose does not have one translation and
/// one rotation per joint, or a joint comes before its parent.
pub fn forward(skeleton: &Skeleton, pose: &Pose) -> Result<GlobalPose> {
    let n = skeleton.joints.len();
    if pose.translations.len() != n || pose.rotations.len() != n {
        return Err(Error::mismatch(
            "pose",
            format!(
                "{} translations and {} rotations for a skeleton of {n} joints",
                pose.translations.len(),
                pose.rotations.len()
            ),
        ));
    }
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(n);
    let mut rotations: Vec<Quat> = Vec::with_capacity(n);
    for (i, joint) in skeleton.joints.iter().enumerate() {
        let local_t = pose.translations[i];
        let local_r = pose.rotations[i];
        match joint.parent {
            None => {
                positions.push(local_t);
                rotations.push(local_r);
            }
            Some(p) if p < i => {
                let (pp, pr) = (positions[p], rotations[p]);
                let d = pr.rotate(local_t);
                positions.push([pp[0] + d[0], pp[1] + d[1], pp[2] + d[2]]);
                rotations.push(pr * local_r);
            }
            Some(_) => {
                return Err(Error::mismatch(
                    "skeleton",
                    format!("joint `{}` comes before its parent", joint.name),
                ))
            }
        }
    }
    Ok(GlobalPose {
        positions,
        rotations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::rotation::Axis;
    use crate::motion::skeleton::Joint;

    fn joint(name: &str, parent: Option<usize>, offset: [f64; 3]) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset,
            channels: Vec::new(),
            end_site: None,
        }
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    /// Root at (1, 2, 3) turned 90° about +Y; A 10 along +X below it, turned 90° about +Z; B 5
    /// along +X below A. By hand: R_y(90°) maps +X to −Z, so A = (1, 2, 3) + (0, 0, −10) =
    /// (1, 2, −7). A's global rotation R_y(90°)·R_z(90°) maps +X first to +Y (R_z), then +Y
    /// stays +Y (R_y), so B = A + (0, 5, 0) = (1, 7, −7).
    #[test]
    fn a_three_joint_chain_by_hand() {
        let skeleton = Skeleton {
            joints: vec![
                joint("Root", None, [0.0; 3]),
                joint("A", Some(0), [10.0, 0.0, 0.0]),
                joint("B", Some(1), [5.0, 0.0, 0.0]),
            ],
        };
        let pose = Pose {
            translations: vec![[1.0, 2.0, 3.0], [10.0, 0.0, 0.0], [5.0, 0.0, 0.0]],
            rotations: vec![
                Quat::about(Axis::Y, 90.0),
                Quat::about(Axis::Z, 90.0),
                Quat::IDENTITY,
            ],
        };
        let g = forward(&skeleton, &pose).unwrap();
        assert!(close(g.positions[0], [1.0, 2.0, 3.0]), "{:?}", g.positions);
        assert!(close(g.positions[1], [1.0, 2.0, -7.0]), "{:?}", g.positions);
        assert!(close(g.positions[2], [1.0, 7.0, -7.0]), "{:?}", g.positions);
        // B's rotation is A's: identity local rotation.
        assert!(g.rotations[2].angle_between(g.rotations[1]) < 1e-9);
    }

    #[test]
    fn a_pose_of_the_wrong_size_is_refused() {
        let skeleton = Skeleton {
            joints: vec![joint("Root", None, [0.0; 3])],
        };
        let pose = Pose {
            translations: vec![],
            rotations: vec![],
        };
        assert!(forward(&skeleton, &pose).is_err());
    }
}

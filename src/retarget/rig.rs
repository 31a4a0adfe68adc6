//! A target rig: its rest-pose skeleton (names, parents, local offsets, local rest rotations)
//! and which of its bones play the humanoid parts the retarget drives.

use crate::motion::{Channel, Joint, Quat, Skeleton};
use crate::{Error, Result};

/// One joint of a rig at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct RigJoint {
    pub name: String,
    /// `None` for a root.
    pub parent: Option<usize>,
    /// The joint's origin in its parent's frame (the parent's rest rotation applied).
    pub offset: [f64; 3],
    /// The local rotation at rest (identity for BVH skeletons and normalised rigs).
    pub rest: Quat,
    /// Where a leaf bone ends, in the joint's own frame (a BVH `End Site`).
    pub tip: Option<[f64; 3]>,
}

/// Joints with every parent before its children.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RigSkeleton {
    pub joints: Vec<RigJoint>,
}

/// One arm's bones; the shoulder (clavicle) is optional.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arm {
    pub shoulder: Option<usize>,
    pub upper: usize,
    pub lower: usize,
    pub hand: usize,
}

/// Which joints play the humanoid parts. Arms are `[right, left]`, the character's own sides.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BoneMap {
    pub hips: usize,
    /// From the hips up; the last one carries the neck and the shoulders (1 to 5 bones).
    pub spine: Vec<usize>,
    /// Between the spine and the head (0 to 3 bones).
    pub neck: Vec<usize>,
    pub head: usize,
    pub arms: [Arm; 2],
}

/// The humanoid part names of a bone map, VRM's (`leftUpperArm`), in the order
/// [`BoneMap::parts`] lists them.
pub const ARM_PARTS: [&str; 4] = ["Shoulder", "UpperArm", "LowerArm", "Hand"];
/// `[right, left]`, as [`BoneMap::arms`].
pub const SIDES: [&str; 2] = ["right", "left"];

/// A rig the retarget can drive.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    pub name: String,
    pub skeleton: RigSkeleton,
    pub bones: BoneMap,
    /// Metres per skeleton unit (0.01 for centimetres).
    pub metres_per_unit: f64,
}

impl RigSkeleton {
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Refuses a skeleton the retarget cannot walk: no joints, a joint before its parent,
    /// names that repeat or are empty, numbers that are not finite.
    pub fn check(&self, what: &str) -> Result<()> {
        if self.joints.is_empty() {
            return Err(Error::mismatch(what, "a skeleton without joints"));
        }
        for (i, j) in self.joints.iter().enumerate() {
            if j.name.trim().is_empty() {
                return Err(Error::mismatch(what, format!("joint {i} has no name")));
            }
            if j.parent.is_some_and(|p| p >= i) {
                return Err(Error::mismatch(
                    what,
                    format!("joint `{}` comes before its parent", j.name),
                ));
            }
            let rest = [j.rest.w, j.rest.x, j.rest.y, j.rest.z];
            let numbers = j.offset.iter().chain(&rest).chain(j.tip.iter().flatten());
            if numbers.clone().any(|v| !v.is_finite()) || j.rest.norm() < 1e-6 {
                return Err(Error::mismatch(
                    what,
                    format!("joint `{}` has a non-finite offset or rest rotation", j.name),
                ));
            }
            if self.joints[..i].iter().any(|o| o.name == j.name) {
                return Err(Error::mismatch(
                    what,
                    format!("two joints are named `{}`", j.name),
                ));
            }
        }
        Ok(())
    }

    /// Rest-pose global positions and rotations.
    pub fn rest_globals(&self) -> (Vec<[f64; 3]>, Vec<Quat>) {
        let mut positions: Vec<[f64; 3]> = Vec::with_capacity(self.joints.len());
        let mut rotations: Vec<Quat> = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let (p, r) = match j.parent {
                Some(p) => {
                    let d = rotations[p].rotate(j.offset);
                    let pp = positions[p];
                    (
                        [pp[0] + d[0], pp[1] + d[1], pp[2] + d[2]],
                        (rotations[p] * j.rest).normalize(),
                    )
                }
                None => (j.offset, j.rest.normalize()),
            };
            positions.push(p);
            rotations.push(r);
        }
        (positions, rotations)
    }

    /// The rig of a BVH skeleton: its offsets and end sites, identity rest rotations.
    pub fn from_skeleton(skeleton: &Skeleton) -> RigSkeleton {
        RigSkeleton {
            joints: skeleton
                .joints
                .iter()
                .map(|j| RigJoint {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: j.offset,
                    rest: Quat::IDENTITY,
                    tip: j.end_site,
                })
                .collect(),
        }
    }

    /// The joints in depth-first order (children in index order), as a BVH file lists them.
    pub fn depth_first(&self) -> Vec<usize> {
        let mut children = vec![Vec::new(); self.joints.len()];
        let mut roots = Vec::new();
        for (i, j) in self.joints.iter().enumerate() {
            match j.parent {
                Some(p) => children[p].push(i),
                None => roots.push(i),
            }
        }
        let mut order = Vec::with_capacity(self.joints.len());
        let mut stack: Vec<usize> = roots.into_iter().rev().collect();
        while let Some(i) = stack.pop() {
            order.push(i);
            stack.extend(children[i].iter().rev());
        }
        order
    }

    /// The BVH hierarchy of this skeleton in depth-first order (see [`Self::depth_first`]):
    /// roots and `moving` (the hips) with 6 channels, other joints with 3
    /// (`Zrotation Xrotation Yrotation`).
    pub fn bvh_skeleton(&self, moving: Option<usize>) -> Skeleton {
        use crate::motion::Axis;
        let order = self.depth_first();
        let mut new_index = vec![0usize; self.joints.len()];
        for (k, &i) in order.iter().enumerate() {
            new_index[i] = k;
        }
        let rotation = [
            Channel::Rotation(Axis::Z),
            Channel::Rotation(Axis::X),
            Channel::Rotation(Axis::Y),
        ];
        let joints = order
            .iter()
            .map(|&i| {
                let j = &self.joints[i];
                let mut channels = Vec::with_capacity(6);
                if j.parent.is_none() || moving == Some(i) {
                    channels.extend([
                        Channel::Position(Axis::X),
                        Channel::Position(Axis::Y),
                        Channel::Position(Axis::Z),
                    ]);
                }
                channels.extend(rotation);
                Joint {
                    name: j.name.clone(),
                    parent: j.parent.map(|p| new_index[p]),
                    offset: j.offset,
                    channels,
                    end_site: j.tip,
                }
            })
            .collect();
        Skeleton { joints }
    }
}

impl BoneMap {
    /// Every mapped joint with its humanoid part name (VRM's: `hips`, `spine`, `spine2`…,
    /// `neck`…, `head`, `rightShoulder`…).
    pub fn parts(&self) -> Vec<(String, usize)> {
        let mut out = vec![("hips".to_string(), self.hips)];
        for (k, &j) in self.spine.iter().enumerate() {
            out.push((chain_part("spine", k), j));
        }
        for (k, &j) in self.neck.iter().enumerate() {
            out.push((chain_part("neck", k), j));
        }
        out.push(("head".to_string(), self.head));
        for (side, arm) in SIDES.iter().zip(&self.arms) {
            let bones = [arm.shoulder, Some(arm.upper), Some(arm.lower), Some(arm.hand)];
            for (part, bone) in ARM_PARTS.iter().zip(bones) {
                if let Some(j) = bone {
                    out.push((format!("{side}{part}"), j));
                }
            }
        }
        out
    }

    /// Refuses a map whose joints are out of range, repeat, or do not chain from the hips up.
    pub fn check(&self, skeleton: &RigSkeleton, what: &str) -> Result<()> {
        let n = skeleton.joints.len();
        let parts = self.parts();
        for (k, (part, j)) in parts.iter().enumerate() {
            if *j >= n {
                return Err(Error::mismatch(what, format!("{part}: no joint {j}")));
            }
            if let Some((other, _)) = parts[..k].iter().find(|(_, o)| o == j) {
                return Err(Error::mismatch(
                    what,
                    format!(
                        "{part} and {other} are the same joint `{}`",
                        skeleton.joints[*j].name
                    ),
                ));
            }
        }
        if self.spine.is_empty() || self.spine.len() > 5 {
            return Err(Error::mismatch(
                what,
                format!("a spine of {} bones: 1 to 5", self.spine.len()),
            ));
        }
        if self.neck.len() > 3 {
            return Err(Error::mismatch(
                what,
                format!("a neck of {} bones: at most 3", self.neck.len()),
            ));
        }
        let mut chain = vec![self.hips];
        chain.extend(&self.spine);
        chain.extend(&self.neck);
        chain.push(self.head);
        for pair in chain.windows(2) {
            below(skeleton, pair[0], pair[1], what)?;
        }
        let top = self.spine[self.spine.len() - 1];
        for arm in &self.arms {
            let mut limb = vec![top];
            limb.extend(arm.shoulder);
            limb.extend([arm.upper, arm.lower, arm.hand]);
            for pair in limb.windows(2) {
                below(skeleton, pair[0], pair[1], what)?;
            }
        }
        Ok(())
    }
}

/// `spine`, `spine2`, `spine3`… for the k-th bone of a chain.
fn chain_part(name: &str, k: usize) -> String {
    if k == 0 {
        name.to_string()
    } else {
        format!("{name}{}", k + 1)
    }
}

/// Refuses `joint` unless it is below `ancestor`.
fn below(skeleton: &RigSkeleton, ancestor: usize, joint: usize, what: &str) -> Result<()> {
    let mut at = skeleton.joints[joint].parent;
    while let Some(p) = at {
        if p == ancestor {
            return Ok(());
        }
        at = skeleton.joints[p].parent;
    }
    Err(Error::mismatch(
        what,
        format!(
            "`{}` is not below `{}`",
            skeleton.joints[joint].name, skeleton.joints[ancestor].name
        ),
    ))
}

impl Rig {
    /// Checks the skeleton and the bone map.
    pub fn new(
        name: &str,
        skeleton: RigSkeleton,
        bones: BoneMap,
        metres_per_unit: f64,
    ) -> Result<Rig> {
        let what = format!("rig {name}");
        skeleton.check(&what)?;
        bones.check(&skeleton, &what)?;
        if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) {
            return Err(Error::mismatch(what, "metres per unit must be positive"));
        }
        Ok(Rig {
            name: name.to_string(),
            skeleton,
            bones,
            metres_per_unit,
        })
    }
}

//! The retarget itself: a pose on the source skeleton to local rotations on a rig, frame by
//! frame, without allocating.
//!
//! Per source joint the world-space rotation from its rest, `D = G · G₀⁻¹`, is carried to the
//! target joint that plays the same part and applied there to the target's rest,
//! `G' = D · A · G'₀`, then made local again, `L' = G'ₚₐᵣₑₙₜ⁻¹ · G'`. Rest rotations (bone
//! rolls, mirrored axes) thus cancel out, and at the source's rest every target joint is at its
//! rest. `A` lines up an arm bone whose rest direction differs from the source's (an A-pose
//! rig under a T-pose database): the swing from the target bone's rest direction to the
//! source's; it is the identity when they agree, as for every built-in rig.
//!
//! Chains of different lengths (spines of 1 to 5 bones, necks of 0 to 3) are matched by where
//! a bone ends along its chain: the k-th of m target bones takes the source's rotation at
//! k/m of its chain, interpolated (slerp) between the source bones around that point, so the
//! top of every chain, where the arms and head hang, turns exactly as the source's does.
//! Target joints that play no part (legs, fingers, a `root`) keep their rest rotations.

use super::rig::{Arm, BoneMap, Rig, RigSkeleton};
use crate::motion::canonical::{JointMap, Resolved};
use crate::motion::{Pose, Quat, Skeleton};
use crate::{Error, Result};
use std::sync::Arc;

/// How one target joint is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    /// It keeps its rest rotation relative to its parent.
    Rest,
    /// `slerp(D[from], D[to], t) · align · G'₀`.
    Sample {
        from: usize,
        to: usize,
        t: f64,
        align: Quat,
    },
}

/// A source skeleton retargeted to one rig; holds its own scratch, so clone one per stream.
#[derive(Debug, Clone)]
pub struct Retargeter {
    rig: Arc<Rig>,
    drives: Vec<Drive>,
    target_rest: Vec<Quat>,
    source_rest_inverse: Vec<Quat>,
    source_parents: Vec<Option<usize>>,
    source_root: usize,
    source_root_rest: [f64; 3],
    /// Target units per source unit, for the hips' translation.
    scale: f64,
    /// The turn from the source's body axes to the rig's (a rig facing −Z, or Z-up), and back.
    facing: Quat,
    facing_inverse: Quat,
    deltas: Vec<Quat>,
    targets: Vec<Quat>,
}

/// The database skeleton's parts by its canonical joints.
pub fn source_bones(skeleton: &Skeleton, map: &JointMap) -> Result<BoneMap> {
    let slot = |s: usize| match map.entries()[s] {
        Resolved::Joint(j) => Some(j),
        Resolved::Absent | Resolved::Missing => None,
    };
    let need = |s: usize| {
        slot(s).ok_or_else(|| {
            Error::mismatch(
                "the database skeleton",
                format!(
                    "no {} joint to retarget from",
                    crate::motion::CANONICAL_JOINTS[s]
                ),
            )
        })
    };
    let spine: Vec<usize> = (0..4).filter_map(slot).collect();
    let first = *spine.first().ok_or_else(|| {
        Error::mismatch("the database skeleton", "no spine joint to retarget from")
    })?;
    let hips = skeleton.joints[first].parent.ok_or_else(|| {
        Error::mismatch(
            "the database skeleton",
            "its first spine joint is the root: no hips to retarget from",
        )
    })?;
    let arm = |base: usize| -> Result<Arm> {
        Ok(Arm {
            shoulder: slot(base),
            upper: need(base + 1)?,
            lower: need(base + 2)?,
            hand: need(base + 3)?,
        })
    };
    Ok(BoneMap {
        hips,
        spine,
        neck: (4..6).filter_map(slot).collect(),
        head: need(6)?,
        arms: [arm(7)?, arm(11)?],
    })
}

/// Where the k-th of `m` bones of a chain ends (k from 1), on a chain of `n` source points
/// after its base point 0: the two points around it and the weight of the second.
fn chain_sample(points: &[usize], k: usize, m: usize) -> (usize, usize, f64) {
    let n = points.len() - 1;
    if n == 0 {
        return (points[0], points[0], 0.0);
    }
    let x = k as f64 * n as f64 / m as f64;
    let i = (x.ceil() as usize).clamp(1, n);
    let t = (x - (i - 1) as f64).clamp(0.0, 1.0);
    (points[i - 1], points[i], t)
}

/// The rotation taking direction `from` to direction `to` by the shortest arc; exactly the
/// identity when they are parallel.
fn swing(from: [f64; 3], to: [f64; 3]) -> Quat {
    let unit = |v: [f64; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (n > 1e-12).then(|| v.map(|c| c / n))
    };
    let (Some(a), Some(b)) = (unit(from), unit(to)) else {
        return Quat::IDENTITY;
    };
    let c = crate::motion::rotation::cross(a, b);
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if s < 1e-12 {
        if dot > 0.0 {
            return Quat::IDENTITY;
        }
        // Opposite: half a turn about any axis across them.
        let across = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        return Quat::from_axis_angle(crate::motion::rotation::cross(a, across), std::f64::consts::PI);
    }
    Quat::from_axis_angle(c, s.atan2(dot))
}

/// Rest-pose world positions and rotations of a rig skeleton, and each bone's direction.
struct RestFrame {
    positions: Vec<[f64; 3]>,
    rotations: Vec<Quat>,
}

impl RestFrame {
    fn new(skeleton: &RigSkeleton) -> RestFrame {
        let (positions, rotations) = skeleton.rest_globals();
        RestFrame {
            positions,
            rotations,
        }
    }

    fn between(&self, a: usize, b: usize) -> [f64; 3] {
        let (p, q) = (self.positions[a], self.positions[b]);
        [q[0] - p[0], q[1] - p[1], q[2] - p[2]]
    }

    /// Upper arm, forearm and hand directions; a hand without a tip points as its forearm.
    fn arm_directions(&self, skeleton: &RigSkeleton, arm: &Arm) -> [[f64; 3]; 3] {
        let upper = self.between(arm.upper, arm.lower);
        let lower = self.between(arm.lower, arm.hand);
        let hand = skeleton.joints[arm.hand]
            .tip
            .map_or(lower, |t| self.rotations[arm.hand].rotate(t));
        [upper, lower, hand]
    }
}

/// The nearest signed coordinate axis of a direction.
fn snap(v: [f64; 3]) -> [f64; 3] {
    let k = (0..3)
        .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
        .unwrap_or(1);
    let mut out = [0.0; 3];
    out[k] = if v[k] < 0.0 { -1.0 } else { 1.0 };
    out
}

/// A skeleton's body axes snapped to coordinate axes: columns left, up and forward
/// (`left × up`), from its upper arms, hips and head at rest. Rigs differ by such quarter
/// turns (Z-up exports, VRM 0.x facing −Z), not by small angles, which stay in the motion.
fn body_axes(rest: &RestFrame, bones: &BoneMap) -> crate::motion::Mat3 {
    let left = snap(rest.between(bones.arms[0].upper, bones.arms[1].upper));
    let mut up_dir = rest.between(bones.hips, bones.head);
    let k = left.iter().position(|c| *c != 0.0).unwrap_or(0);
    up_dir[k] = 0.0;
    let up = snap(up_dir);
    let forward = crate::motion::rotation::cross(left, up);
    std::array::from_fn(|r| [left[r], up[r], forward[r]])
}

fn length(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Retargeter {
    /// Plans the retarget of poses on `source` (its canonical joints resolved by `map`) to
    /// `rig`. Fails when the source lacks the joints the rig's parts need.
    pub fn new(source: &Skeleton, map: &JointMap, rig: Arc<Rig>) -> Result<Retargeter> {
        let from = source_bones(source, map)?;
        let source_rig = RigSkeleton::from_skeleton(source);
        from.check(&source_rig, "the database skeleton")?;
        let source_rest = RestFrame::new(&source_rig);
        let target_rest = RestFrame::new(&rig.skeleton);
        let to = &rig.bones;
        let (s, t) = (
            body_axes(&source_rest, &from),
            body_axes(&target_rest, to),
        );
        // F = T · Sᵀ: source axes onto the rig's.
        let f: crate::motion::Mat3 = std::array::from_fn(|r| {
            std::array::from_fn(|c| (0..3).map(|k| t[r][k] * s[c][k]).sum())
        });
        let facing = Quat::from_matrix(&f);
        let mut drives = vec![Drive::Rest; rig.skeleton.joints.len()];
        let direct = |j: usize| Drive::Sample {
            from: j,
            to: j,
            t: 0.0,
            align: Quat::IDENTITY,
        };
        drives[to.hips] = direct(from.hips);
        let mut spine_points = vec![from.hips];
        spine_points.extend(&from.spine);
        for (k, &j) in to.spine.iter().enumerate() {
            let (a, b, t) = chain_sample(&spine_points, k + 1, to.spine.len());
            drives[j] = Drive::Sample {
                from: a,
                to: b,
                t,
                align: Quat::IDENTITY,
            };
        }
        let top = from.spine[from.spine.len() - 1];
        let mut neck_points = vec![top];
        neck_points.extend(&from.neck);
        neck_points.push(from.head);
        let mut neck_targets = to.neck.clone();
        neck_targets.push(to.head);
        for (k, &j) in neck_targets.iter().enumerate() {
            let (a, b, t) = chain_sample(&neck_points, k + 1, neck_targets.len());
            drives[j] = Drive::Sample {
                from: a,
                to: b,
                t,
                align: Quat::IDENTITY,
            };
        }
        for (src, dst) in from.arms.iter().zip(&to.arms) {
            // A source without a shoulder joint: the target's follows the top of the spine.
            if let Some(s) = dst.shoulder {
                drives[s] = direct(src.shoulder.unwrap_or(top));
            }
            let source_dirs = source_rest
                .arm_directions(&source_rig, src)
                .map(|d| facing.rotate(d));
            let target_dirs = target_rest.arm_directions(&rig.skeleton, dst);
            let pairs = [(src.upper, dst.upper), (src.lower, dst.lower), (src.hand, dst.hand)];
            for (k, (s, d)) in pairs.into_iter().enumerate() {
                drives[d] = Drive::Sample {
                    from: s,
                    to: s,
                    t: 0.0,
                    align: swing(target_dirs[k], source_dirs[k]),
                };
            }
        }
        let arm_length = |r: &RestFrame, a: &Arm| {
            length(r.between(a.upper, a.lower)) + length(r.between(a.lower, a.hand))
        };
        let source_arm = arm_length(&source_rest, &from.arms[1]);
        let scale = if source_arm > 1e-9 {
            arm_length(&target_rest, &to.arms[1]) / source_arm
        } else {
            1.0
        };
        let n_source = source.joints.len();
        Ok(Retargeter {
            drives,
            target_rest: target_rest.rotations,
            source_rest_inverse: source_rest.rotations.iter().map(|q| q.conjugate()).collect(),
            source_parents: source.joints.iter().map(|j| j.parent).collect(),
            source_root: from.hips,
            source_root_rest: source_rest.positions[from.hips],
            scale,
            facing,
            facing_inverse: facing.conjugate(),
            deltas: vec![Quat::IDENTITY; n_source],
            targets: vec![Quat::IDENTITY; rig.skeleton.joints.len()],
            rig,
        })
    }

    pub fn rig(&self) -> &Arc<Rig> {
        &self.rig
    }

    /// Joints of the source skeleton a pose must have.
    pub fn source_joints(&self) -> usize {
        self.source_parents.len()
    }

    /// Retargets one pose: `out` (one per rig joint) gets the local rotations; returns the
    /// hips' local translation (its rest offset moved as the source's hips moved from rest,
    /// scaled by the ratio of arm lengths).
    pub fn retarget(&mut self, pose: &Pose, out: &mut [Quat]) -> Result<[f64; 3]> {
        let n = self.source_parents.len();
        if pose.rotations.len() != n || pose.translations.len() != n {
            return Err(Error::mismatch(
                "pose",
                format!(
                    "{} rotations for a source skeleton of {n} joints",
                    pose.rotations.len()
                ),
            ));
        }
        if out.len() != self.targets.len() {
            return Err(Error::Internal(format!(
                "{} rotations out for a rig of {} joints",
                out.len(),
                self.targets.len()
            )));
        }
        for j in 0..n {
            let parent = self.source_parents[j].map_or(Quat::IDENTITY, |p| self.deltas[p]);
            self.deltas[j] = parent * pose.rotations[j];
        }
        // Globals are complete: turn each into its delta from rest.
        let (f, f_inv) = (self.facing, self.facing_inverse);
        for (d, inv) in self.deltas.iter_mut().zip(&self.source_rest_inverse) {
            *d = f * (*d * *inv) * f_inv;
        }
        let joints = &self.rig.skeleton.joints;
        for (i, joint) in joints.iter().enumerate() {
            let parent = joint.parent.map_or(Quat::IDENTITY, |p| self.targets[p]);
            let global = match self.drives[i] {
                Drive::Rest => parent * joint.rest,
                Drive::Sample { from, to, t, align } => {
                    let d = if t <= 0.0 {
                        self.deltas[from]
                    } else if t >= 1.0 {
                        self.deltas[to]
                    } else {
                        self.deltas[from].slerp(self.deltas[to], t)
                    };
                    d * align * self.target_rest[i]
                }
            };
            self.targets[i] = global;
            out[i] = (parent.conjugate() * global).normalize();
        }
        Ok(self.hips_translation(pose))
    }

    fn hips_translation(&self, pose: &Pose) -> [f64; 3] {
        let hips = self.rig.bones.hips;
        let joint = &self.rig.skeleton.joints[hips];
        let moved = pose.translations[self.source_root];
        let rest = self.source_root_rest;
        // The source's root is a root: its translation is in the world.
        let world = self
            .facing
            .rotate(std::array::from_fn(|k| (moved[k] - rest[k]) * self.scale));
        let parent = joint.parent.map_or(Quat::IDENTITY, |p| self.targets[p]);
        let local = parent.conjugate().rotate(world);
        std::array::from_fn(|k| joint.offset[k] + local[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chains_sample_where_their_bones_end() {
        // 4 source bones (points 1..4 after the base 0) onto 2 target bones: the first ends
        // at source point 2, the second at point 4.
        let points = [10, 11, 12, 13, 14];
        assert_eq!(chain_sample(&points, 1, 2), (11, 12, 1.0));
        assert_eq!(chain_sample(&points, 2, 2), (13, 14, 1.0));
        // 2 source bones onto 5: 0.4, 0.8, 1.2, 1.6, 2.0 of the way.
        let points = [0, 1, 2];
        let (a, b, t) = chain_sample(&points, 1, 5);
        assert_eq!((a, b), (0, 1));
        assert!((t - 0.4).abs() < 1e-12);
        let (a, b, t) = chain_sample(&points, 3, 5);
        assert_eq!((a, b), (1, 2));
        assert!((t - 0.2).abs() < 1e-12);
        assert_eq!(chain_sample(&points, 5, 5), (1, 2, 1.0));
        // A chain with no source bones follows its base.
        assert_eq!(chain_sample(&[7], 1, 3), (7, 7, 0.0));
    }

    #[test]
    fn swing_is_exactly_the_identity_for_parallel_directions() {
        assert_eq!(swing([28.0, 0.0, 0.0], [1.0, 0.0, 0.0]), Quat::IDENTITY);
        let q = swing([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let v = q.rotate([1.0, 0.0, 0.0]);
        assert!((v[1] - 1.0).abs() < 1e-12, "{v:?}");
        let q = swing([1.0, 0.0, 0.0], [-1.0, 1e-15, 0.0]);
        assert!((q.rotate([1.0, 0.0, 0.0])[0] + 1.0).abs() < 1e-9);
    }
}

//! The built-in rigs, written for this project: `vrm`, `mixamo`, `ue5` and `smplx`. Each is a
//! T-pose facing +Z with the character's left at +X and Y up (as glTF, BVH and the database
//! have it), arms straight along ±X. Names and local-axis conventions follow each ecosystem;
//! the proportions are a generic adult of about 1.75 m, not those of any published model.
//!
//! - `vrm`: VRM 1.0 humanoid bone names in three-vrm's normalised rig: every rest rotation is
//!   the identity, so a frame's local rotations are what `VRMHumanoid.setNormalizedPose` takes
//!   (metres). It has no `upperChest`: a model with one leaves it at rest.
//! - `mixamo`: `mixamorig:` names, local +Y along each bone as Mixamo's rigs import
//!   (centimetres; proportions approximated).
//! - `ue5`: the UE5 mannequin's names (`pelvis`, `spine_01`…`spine_05`, `clavicle_l`…) with its
//!   axis convention, local +X along each bone on the left and −X on the right
//!   (centimetres; proportions approximated).
//! - `smplx`: the 55 SMPL-X joints in the model's order, identity rest rotations (SMPL's
//!   rest pose is its zero pose; metres; joint locations approximated, no shape).

use super::rig::{Arm, BoneMap, Rig, RigJoint, RigSkeleton};
use crate::motion::rotation::cross;
use crate::motion::Quat;
use crate::{Error, Result};

/// The names of the built-in rigs, beside `database` (the database's own skeleton).
pub const BUILTIN_RIGS: [&str; 4] = ["vrm", "mixamo", "ue5", "smplx"];

/// The local axes of a rig's rest pose.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Axes {
    /// Every joint's frame is the world's (rest rotations are identity).
    World,
    /// Local +Y along the bone (towards its first child or tip).
    YAlongBone,
    /// Local +X along the bone on the left and the middle, −X on the right (`_r` bones).
    XAlongBoneMirrored,
}

/// One joint as the tables below give it: name, parent name, world position at rest in metres.
struct Entry {
    name: String,
    parent: Option<String>,
    at: [f64; 3],
    tip: Option<[f64; 3]>,
    /// On the character's right (the mirrored axes of [`Axes::XAlongBoneMirrored`]).
    right: bool,
}

/// A rig's table, filled joint by joint.
#[derive(Default)]
struct Table {
    entries: Vec<Entry>,
}

/// Upper arm, forearm and hand lengths (m): those of the database's synthetic speaker, so that
/// hands reach where its hands reach.
const UPPER_ARM: f64 = 0.28;
const FOREARM: f64 = 0.26;
const HAND: f64 = 0.18;
const SHOULDER_Y: f64 = 1.39;

impl Table {
    fn add(&mut self, name: &str, parent: Option<&str>, at: [f64; 3]) -> &mut Entry {
        self.entries.push(Entry {
            name: name.to_string(),
            parent: parent.map(str::to_string),
            at,
            tip: None,
            right: false,
        });
        let last = self.entries.len() - 1;
        &mut self.entries[last]
    }

    /// A chain of joints, each the parent of the next, starting below `parent`.
    fn chain(&mut self, parent: &str, joints: &[(&str, [f64; 3])]) {
        let mut up = parent.to_string();
        for (name, at) in joints {
            self.add(name, Some(&up), *at);
            up = name.to_string();
        }
    }

    fn tip(&mut self, name: &str, tip: [f64; 3]) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.name == name) {
            e.tip = Some(tip);
        }
    }

    /// An arm on `side` (+1 left, −1 right): `names` are shoulder, upper arm, forearm, hand.
    fn arm(&mut self, parent: &str, side: f64, names: [&str; 4], clavicle_at: [f64; 3]) {
        let x = |d: f64| side * d;
        let upper = 0.17;
        self.chain(
            parent,
            &[
                (names[0], [x(clavicle_at[0]), clavicle_at[1], clavicle_at[2]]),
                (names[1], [x(upper), SHOULDER_Y, 0.0]),
                (names[2], [x(upper + UPPER_ARM), SHOULDER_Y, 0.0]),
                (names[3], [x(upper + UPPER_ARM + FOREARM), SHOULDER_Y, 0.0]),
            ],
        );
        self.tip(
            names[3],
            [x(upper + UPPER_ARM + FOREARM + HAND), SHOULDER_Y, 0.0],
        );
    }

    /// A leg on `side`: upper leg, lower leg, foot, toes (and a toe-end joint when named).
    fn leg(&mut self, parent: &str, side: f64, names: &[&str]) {
        let x = side * 0.09;
        let at = [
            [x, 0.91, 0.0],
            [x, 0.50, 0.005],
            [x, 0.08, -0.02],
            [x, 0.01, 0.10],
            [x, 0.01, 0.17],
        ];
        let joints: Vec<(&str, [f64; 3])> = names.iter().copied().zip(at).collect();
        self.chain(parent, &joints);
        if names.len() == 4 {
            self.tip(names[3], at[4]);
        }
    }

    fn mark_right(&mut self, is_right: impl Fn(&str) -> bool) {
        for e in &mut self.entries {
            e.right = is_right(&e.name);
        }
    }

    /// The rig skeleton: rest rotations by the axis convention, local offsets and tips in the
    /// parent's and the joint's frames, lengths in units of `metres_per_unit`.
    fn skeleton(&self, axes: Axes, metres_per_unit: f64) -> Result<RigSkeleton> {
        let scale = 1.0 / metres_per_unit;
        let index = |name: &str| self.entries.iter().position(|e| e.name == name);
        let mut globals: Vec<Quat> = Vec::with_capacity(self.entries.len());
        let mut joints = Vec::with_capacity(self.entries.len());
        for (i, e) in self.entries.iter().enumerate() {
            let parent = match &e.parent {
                Some(p) => Some(index(p).filter(|&p| p < i).ok_or_else(|| {
                    Error::Internal(format!("built-in rig: `{}` before its parent `{p}`", e.name))
                })?),
                None => None,
            };
            let child = self
                .entries
                .iter()
                .find(|c| c.parent.as_deref() == Some(e.name.as_str()));
            let end = e.tip.or(child.map(|c| c.at));
            let global = match (axes, end) {
                (Axes::World, _) | (_, None) => Quat::IDENTITY,
                (Axes::YAlongBone, Some(end)) => frame_along(sub(end, e.at), 1, false),
                (Axes::XAlongBoneMirrored, Some(end)) => frame_along(sub(end, e.at), 0, e.right),
            };
            let parent_global = parent.map_or(Quat::IDENTITY, |p| globals[p]);
            let from = parent.map_or([0.0; 3], |p| self.entries[p].at);
            let offset = parent_global.conjugate().rotate(sub(e.at, from));
            joints.push(RigJoint {
                name: e.name.clone(),
                parent,
                offset: offset.map(|v| v * scale),
                rest: (parent_global.conjugate() * global).normalize(),
                tip: e
                    .tip
                    .map(|t| global.conjugate().rotate(sub(t, e.at)).map(|v| v * scale)),
            });
            globals.push(global);
        }
        Ok(RigSkeleton { joints })
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

/// The rotation whose local axis `axis` (0 = X, 1 = Y) points along `direction` (against it
/// when `flip`), with its local Z as near the world's forward (+Z) as that allows, or near
/// the world's up (+Y) for a bone that points forward.
fn frame_along(direction: [f64; 3], axis: usize, flip: bool) -> Quat {
    let mut a = unit(direction);
    if flip {
        a = a.map(|c| -c);
    }
    let reference = if a[2].abs() > 0.7 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let dot = a[0] * reference[0] + a[1] * reference[1] + a[2] * reference[2];
    let z = unit(sub(reference, a.map(|c| c * dot)));
    // Columns X, Y, Z of the rotation matrix.
    let (x, y) = if axis == 0 {
        (a, cross(z, a))
    } else {
        (cross(a, z), a)
    };
    let m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]];
    Quat::from_matrix(&m)
}

/// The bone map by names.
fn bones(
    skeleton: &RigSkeleton,
    hips: &str,
    spine: &[&str],
    neck: &[&str],
    head: &str,
    arms: [[&str; 4]; 2],
) -> Result<BoneMap> {
    let find = |name: &str| {
        skeleton
            .find(name)
            .ok_or_else(|| Error::Internal(format!("built-in rig without `{name}`")))
    };
    let arm = |names: [&str; 4]| -> Result<Arm> {
        Ok(Arm {
            shoulder: Some(find(names[0])?),
            upper: find(names[1])?,
            lower: find(names[2])?,
            hand: find(names[3])?,
        })
    };
    Ok(BoneMap {
        hips: find(hips)?,
        spine: spine.iter().map(|s| find(s)).collect::<Result<_>>()?,
        neck: neck.iter().map(|s| find(s)).collect::<Result<_>>()?,
        head: find(head)?,
        arms: [arm(arms[0])?, arm(arms[1])?],
    })
}

/// A built-in rig by name; `None` for another name.
pub fn builtin(name: &str) -> Option<Result<Rig>> {
    match name {
        "vrm" => Some(vrm()),
        "mixamo" => Some(mixamo()),
        "ue5" => Some(ue5()),
        "smplx" => Some(super::smplx::rig()),
        _ => None,
    }
}

fn vrm() -> Result<Rig> {
    let mut t = Table::default();
    t.add("hips", None, [0.0, 0.95, 0.0]);
    t.chain(
        "hips",
        &[
            ("spine", [0.0, 1.04, 0.0]),
            ("chest", [0.0, 1.20, -0.005]),
            ("neck", [0.0, 1.44, -0.01]),
            ("head", [0.0, 1.54, 0.0]),
        ],
    );
    t.tip("head", [0.0, 1.74, 0.01]);
    for (side, s) in [(1.0, "left"), (-1.0, "right")] {
        let n = |part: &str| format!("{s}{part}");
        let names = ["Shoulder", "UpperArm", "LowerArm", "Hand"].map(n);
        t.arm(
            "chest",
            side,
            [&names[0], &names[1], &names[2], &names[3]],
            [0.03, 1.38, 0.0],
        );
        let legs = ["UpperLeg", "LowerLeg", "Foot", "Toes"].map(n);
        t.leg("hips", side, &[&legs[0], &legs[1], &legs[2], &legs[3]]);
    }
    let skeleton = t.skeleton(Axes::World, 1.0)?;
    let map = bones(
        &skeleton,
        "hips",
        &["spine", "chest"],
        &["neck"],
        "head",
        [
            ["rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand"],
            ["leftShoulder", "leftUpperArm", "leftLowerArm", "leftHand"],
        ],
    )?;
    Rig::new("vrm", skeleton, map, 1.0)
}

fn mixamo() -> Result<Rig> {
    let m = |name: &str| format!("mixamorig:{name}");
    let mut t = Table::default();
    t.add(&m("Hips"), None, [0.0, 0.95, 0.0]);
    t.chain(
        &m("Hips"),
        &[
            (&m("Spine"), [0.0, 1.04, 0.005]),
            (&m("Spine1"), [0.0, 1.16, 0.0]),
            (&m("Spine2"), [0.0, 1.29, -0.005]),
            (&m("Neck"), [0.0, 1.44, -0.01]),
            (&m("Head"), [0.0, 1.54, 0.0]),
            (&m("HeadTop_End"), [0.0, 1.74, 0.01]),
        ],
    );
    for (side, s) in [(1.0, "Left"), (-1.0, "Right")] {
        let n = |part: &str| m(&format!("{s}{part}"));
        let arm = ["Shoulder", "Arm", "ForeArm", "Hand"].map(n);
        t.arm(
            &m("Spine2"),
            side,
            [&arm[0], &arm[1], &arm[2], &arm[3]],
            [0.06, 1.39, 0.0],
        );
        let leg = ["UpLeg", "Leg", "Foot", "ToeBase", "Toe_End"].map(n);
        t.leg(&m("Hips"), side, &[&leg[0], &leg[1], &leg[2], &leg[3], &leg[4]]);
    }
    let skeleton = t.skeleton(Axes::YAlongBone, 0.01)?;
    let arm = |s: &str| ["Shoulder", "Arm", "ForeArm", "Hand"].map(|p| m(&format!("{s}{p}")));
    let (right, left) = (arm("Right"), arm("Left"));
    let map = bones(
        &skeleton,
        &m("Hips"),
        &[&m("Spine"), &m("Spine1"), &m("Spine2")],
        &[&m("Neck")],
        &m("Head"),
        [
            [&right[0], &right[1], &right[2], &right[3]],
            [&left[0], &left[1], &left[2], &left[3]],
        ],
    )?;
    Rig::new("mixamo", skeleton, map, 0.01)
}

fn ue5() -> Result<Rig> {
    let mut t = Table::default();
    t.add("root", None, [0.0, 0.0, 0.0]);
    t.chain(
        "root",
        &[
            ("pelvis", [0.0, 0.95, 0.0]),
            ("spine_01", [0.0, 1.00, 0.003]),
            ("spine_02", [0.0, 1.08, 0.003]),
            ("spine_03", [0.0, 1.17, 0.0]),
            ("spine_04", [0.0, 1.26, -0.003]),
            ("spine_05", [0.0, 1.35, -0.008]),
            ("neck_01", [0.0, 1.44, -0.01]),
            ("neck_02", [0.0, 1.49, -0.005]),
            ("head", [0.0, 1.54, 0.0]),
        ],
    );
    t.tip("head", [0.0, 1.74, 0.01]);
    for (side, s) in [(1.0, "l"), (-1.0, "r")] {
        let n = |part: &str| format!("{part}_{s}");
        let arm = ["clavicle", "upperarm", "lowerarm", "hand"].map(n);
        t.arm(
            "spine_05",
            side,
            [&arm[0], &arm[1], &arm[2], &arm[3]],
            [0.03, 1.40, 0.01],
        );
        let leg = ["thigh", "calf", "foot", "ball"].map(n);
        t.leg("pelvis", side, &[&leg[0], &leg[1], &leg[2], &leg[3]]);
    }
    t.mark_right(|name| name.ends_with("_r"));
    let skeleton = t.skeleton(Axes::XAlongBoneMirrored, 0.01)?;
    let map = bones(
        &skeleton,
        "pelvis",
        &["spine_01", "spine_02", "spine_03", "spine_04", "spine_05"],
        &["neck_01", "neck_02"],
        "head",
        [
            ["clavicle_r", "upperarm_r", "lowerarm_r", "hand_r"],
            ["clavicle_l", "upperarm_l", "lowerarm_l", "hand_l"],
        ],
    )?;
    Rig::new("ue5", skeleton, map, 0.01)
}

/// The SMPL-X table is in [`super::smplx`]; it shares this builder.
pub(super) fn smplx_skeleton(
    joints: &[(&str, Option<&str>, [f64; 3])],
    tips: &[(&str, [f64; 3])],
) -> Result<RigSkeleton> {
    let mut t = Table::default();
    for (name, parent, at) in joints {
        t.add(name, *parent, *at);
    }
    for (name, tip) in tips {
        t.tip(name, *tip);
    }
    t.skeleton(Axes::World, 1.0)
}

pub(super) fn smplx_bones(skeleton: &RigSkeleton) -> Result<BoneMap> {
    bones(
        skeleton,
        "pelvis",
        &["spine1", "spine2", "spine3"],
        &["neck"],
        "head",
        [
            ["right_collar", "right_shoulder", "right_elbow", "right_wrist"],
            ["left_collar", "left_shoulder", "left_elbow", "left_wrist"],
        ],
    )
}

/// The arm layout the tables use, for the SMPL-X table's hands.
pub(super) const ARM_X: [f64; 4] = [
    0.17,
    0.17 + UPPER_ARM,
    0.17 + UPPER_ARM + FOREARM,
    0.17 + UPPER_ARM + FOREARM + HAND,
];
pub(super) const ARM_Y: f64 = SHOULDER_Y;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_rig_builds_and_checks() {
        for name in BUILTIN_RIGS {
            let rig = builtin(name).unwrap().unwrap();
            assert_eq!(rig.name, name);
            rig.skeleton.check(name).unwrap();
        }
        assert!(builtin("nope").is_none());
    }

    #[test]
    fn rest_positions_are_the_tables_whatever_the_axes() {
        // The frame conventions change rest rotations and local offsets, not where joints are.
        for name in ["mixamo", "ue5"] {
            let rig = builtin(name).unwrap().unwrap();
            let (positions, rotations) = rig.skeleton.rest_globals();
            let hand = rig.bones.arms[1].hand;
            let p = positions[hand].map(|v| v * rig.metres_per_unit);
            let want = [ARM_X[2], SHOULDER_Y, 0.0];
            for k in 0..3 {
                assert!((p[k] - want[k]).abs() < 1e-9, "{name}: {p:?}");
            }
            // Bone rolls: the arm's rest rotation is far from the identity.
            assert!(rotations[hand].angle_between(Quat::IDENTITY) > 45.0, "{name}");
        }
    }

    #[test]
    fn ue5_right_bones_point_along_minus_x() {
        let rig = builtin("ue5").unwrap().unwrap();
        let s = &rig.skeleton;
        let lower_r = &s.joints[s.find("lowerarm_r").unwrap()];
        let lower_l = &s.joints[s.find("lowerarm_l").unwrap()];
        assert!((lower_r.offset[0] + 28.0).abs() < 1e-9, "{:?}", lower_r.offset);
        assert!((lower_l.offset[0] - 28.0).abs() < 1e-9, "{:?}", lower_l.offset);
        let mixamo = builtin("mixamo").unwrap().unwrap();
        let m = &mixamo.skeleton;
        let fore = &m.joints[m.find("mixamorig:LeftForeArm").unwrap()];
        assert!((fore.offset[1] - 28.0).abs() < 1e-9, "{:?}", fore.offset);
    }
}

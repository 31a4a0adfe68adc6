//! The `smplx` rig and its AMASS-style arrays.
//!
//! SMPL-X poses are per joint axis-angle vectors of the local rotation from the zero pose, the
//! model's T-pose, in its joint order (22 body joints, jaw, eyes, 15 joints per hand). The
//! joint locations here are approximated for a neutral adult (no shape, `betas` zero); the
//! retarget drives the upper body and leaves legs, jaw, eyes and fingers at rest.
//!
//! AMASS stores its takes in the capture's Z-up world, so the arrays put the model's Y-up frame
//! there with a +90° turn about X (`root_orient` and `trans` carry it), as AMASS's own files do.

use super::builtin::{smplx_bones, smplx_skeleton, ARM_X, ARM_Y};
use super::npz::{Array, Npz};
use super::rig::Rig;
use crate::motion::{Axis, Quat};
use crate::{Error, Result};

/// SMPL-X joints: 22 body, jaw, 2 eyes, 15 + 15 hand joints.
pub const SMPLX_JOINTS: usize = 55;

/// The height (m) the body's pelvis sits at in the model's frame; the template's origin is
/// near its middle, as SMPL-X's is.
const PELVIS_Y: f64 = -0.35;
/// What the generic layout's y becomes: its pelvis (0.95 m) moved to [`PELVIS_Y`].
fn y(at: f64) -> f64 {
    at - 0.95 + PELVIS_Y
}

const FINGERS: [&str; 5] = ["index", "middle", "pinky", "ring", "thumb"];

/// Per finger, where its three joints and its tip sit from the wrist (x towards the fingers).
fn finger_layout(finger: &str) -> [[f64; 3]; 4] {
    let (base, step, z) = match finger {
        "index" => ([0.090, 0.0, 0.025], 0.030, 0.025),
        "middle" => ([0.095, 0.0, 0.005], 0.033, 0.005),
        "ring" => ([0.090, 0.0, -0.016], 0.030, -0.016),
        "pinky" => ([0.082, 0.0, -0.036], 0.022, -0.036),
        _ => ([0.025, -0.012, 0.030], 0.030, 0.045),
    };
    std::array::from_fn(|k| {
        let t = k as f64;
        [base[0] + step * t, base[1], base[2] + (z - base[2]) * t / 3.0]
    })
}

/// The 55 joints: name, parent, rest position (m, model frame).
fn joints() -> Vec<(String, Option<String>, [f64; 3])> {
    let s = |v: &str| Some(v.to_string());
    let mut out: Vec<(String, Option<String>, [f64; 3])> = Vec::with_capacity(SMPLX_JOINTS);
    let mut add = |name: &str, parent: Option<String>, at: [f64; 3]| {
        out.push((name.to_string(), parent, at));
    };
    let (ax, ay) = (ARM_X, y(ARM_Y));
    add("pelvis", None, [0.0, y(0.95), 0.0]);
    add("left_hip", s("pelvis"), [0.09, y(0.91), 0.0]);
    add("right_hip", s("pelvis"), [-0.09, y(0.91), 0.0]);
    add("spine1", s("pelvis"), [0.0, y(1.05), 0.0]);
    add("left_knee", s("left_hip"), [0.09, y(0.50), 0.005]);
    add("right_knee", s("right_hip"), [-0.09, y(0.50), 0.005]);
    add("spine2", s("spine1"), [0.0, y(1.18), 0.0]);
    add("left_ankle", s("left_knee"), [0.09, y(0.08), -0.02]);
    add("right_ankle", s("right_knee"), [-0.09, y(0.08), -0.02]);
    add("spine3", s("spine2"), [0.0, y(1.30), -0.005]);
    add("left_foot", s("left_ankle"), [0.09, y(0.01), 0.10]);
    add("right_foot", s("right_ankle"), [-0.09, y(0.01), 0.10]);
    add("neck", s("spine3"), [0.0, y(1.44), -0.01]);
    add("left_collar", s("spine3"), [0.04, y(1.39), 0.0]);
    add("right_collar", s("spine3"), [-0.04, y(1.39), 0.0]);
    add("head", s("neck"), [0.0, y(1.54), 0.0]);
    add("left_shoulder", s("left_collar"), [ax[0], ay, 0.0]);
    add("right_shoulder", s("right_collar"), [-ax[0], ay, 0.0]);
    add("left_elbow", s("left_shoulder"), [ax[1], ay, 0.0]);
    add("right_elbow", s("right_shoulder"), [-ax[1], ay, 0.0]);
    add("left_wrist", s("left_elbow"), [ax[2], ay, 0.0]);
    add("right_wrist", s("right_elbow"), [-ax[2], ay, 0.0]);
    add("jaw", s("head"), [0.0, y(1.55), 0.05]);
    add("left_eye_smplhf", s("head"), [0.03, y(1.62), 0.08]);
    add("right_eye_smplhf", s("head"), [-0.03, y(1.62), 0.08]);
    for (side, sign) in [("left", 1.0), ("right", -1.0)] {
        let wrist = [sign * ax[2], ay, 0.0];
        for finger in FINGERS {
            let layout = finger_layout(finger);
            let mut parent = format!("{side}_wrist");
            for (k, p) in layout.iter().take(3).enumerate() {
                let name = format!("{side}_{finger}{}", k + 1);
                add(
                    &name,
                    Some(parent.clone()),
                    [wrist[0] + sign * p[0], wrist[1] + p[1], wrist[2] + p[2]],
                );
                parent = name;
            }
        }
    }
    out
}

/// The `smplx` rig.
pub fn rig() -> Result<Rig> {
    let table = joints();
    let refs: Vec<(&str, Option<&str>, [f64; 3])> = table
        .iter()
        .map(|(n, p, at)| (n.as_str(), p.as_deref(), *at))
        .collect();
    let ay = y(ARM_Y);
    let mut tips: Vec<(String, [f64; 3])> = vec![
        ("head".into(), [0.0, y(1.74), 0.01]),
        ("left_wrist".into(), [ARM_X[3], ay, 0.0]),
        ("right_wrist".into(), [-ARM_X[3], ay, 0.0]),
        ("left_foot".into(), [0.09, y(0.01), 0.17]),
        ("right_foot".into(), [-0.09, y(0.01), 0.17]),
    ];
    for (side, sign) in [("left", 1.0), ("right", -1.0)] {
        for finger in FINGERS {
            let tip = finger_layout(finger)[3];
            tips.push((
                format!("{side}_{finger}3"),
                [sign * (ARM_X[2] + tip[0]), ay + tip[1], tip[2]],
            ));
        }
    }
    let tip_refs: Vec<(&str, [f64; 3])> = tips.iter().map(|(n, t)| (n.as_str(), *t)).collect();
    let skeleton = smplx_skeleton(&refs, &tip_refs)?;
    let bones = smplx_bones(&skeleton)?;
    Rig::new("smplx", skeleton, bones, 1.0)
}

/// A rotation as an axis-angle vector (radians), the angle in [0, π].
pub fn axis_angle(q: Quat) -> [f64; 3] {
    let q = q.normalize().canonical();
    let s = (q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
    if s < 1e-12 {
        // Near the identity the vector is twice the vector part.
        return [2.0 * q.x, 2.0 * q.y, 2.0 * q.z];
    }
    let angle = 2.0 * s.atan2(q.w);
    [q.x / s * angle, q.y / s * angle, q.z / s * angle]
}

/// The rotation of an axis-angle vector (radians).
pub fn from_axis_angle(v: [f64; 3]) -> Quat {
    let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    Quat::from_axis_angle(v, angle)
}

/// The turn from the model's Y-up frame to AMASS's Z-up world.
pub fn y_up_to_z_up() -> Quat {
    Quat::about(Axis::X, 90.0)
}

/// One take on the `smplx` rig: per frame its 55 local rotations and the pelvis position in
/// the model's frame (m).
pub struct SmplxTake<'a> {
    pub rotations: &'a [Vec<Quat>],
    pub pelvis: &'a [[f64; 3]],
    pub fps: f64,
}

/// The AMASS-style arrays: `poses` (N × 165), `trans` (N × 3), `betas` (16), `gender`,
/// `mocap_framerate` (and `mocap_frame_rate`, the newer files' name), and the parts of `poses`
/// by their AMASS names (`root_orient`, `pose_body`, `pose_jaw`, `pose_eye`, `pose_hand`).
pub fn amass_arrays(take: &SmplxTake, rig: &Rig) -> Result<Npz> {
    let n = take.rotations.len();
    if take.pelvis.len() != n {
        return Err(Error::Internal(format!(
            "{n} frames of rotations, {} of pelvis positions",
            take.pelvis.len()
        )));
    }
    let rest_pelvis = rig.skeleton.joints[rig.bones.hips].offset;
    let turn = y_up_to_z_up();
    let mut poses = Vec::with_capacity(n * SMPLX_JOINTS * 3);
    let mut trans = Vec::with_capacity(n * 3);
    for (rotations, pelvis) in take.rotations.iter().zip(take.pelvis) {
        if rotations.len() != SMPLX_JOINTS {
            return Err(Error::Internal(format!(
                "{} rotations for the {SMPLX_JOINTS} SMPL-X joints",
                rotations.len()
            )));
        }
        for (j, q) in rotations.iter().enumerate() {
            let q = if j == 0 { turn * *q } else { *q };
            poses.extend(axis_angle(q));
        }
        // The model puts its pelvis at rest_pelvis + trans, unturned.
        let world = turn.rotate(*pelvis);
        trans.extend((0..3).map(|k| world[k] - rest_pelvis[k]));
    }
    let slice = |from: usize, to: usize| -> Vec<f64> {
        poses
            .chunks(SMPLX_JOINTS * 3)
            .flat_map(|f| f[from * 3..to * 3].iter().copied())
            .collect()
    };
    let mut npz = Npz::default();
    npz.push("root_orient", Array::f64(vec![n, 3], slice(0, 1)));
    npz.push("pose_body", Array::f64(vec![n, 63], slice(1, 22)));
    npz.push("pose_jaw", Array::f64(vec![n, 3], slice(22, 23)));
    npz.push("pose_eye", Array::f64(vec![n, 6], slice(23, 25)));
    npz.push("pose_hand", Array::f64(vec![n, 90], slice(25, 55)));
    npz.push("poses", Array::f64(vec![n, SMPLX_JOINTS * 3], poses));
    npz.push("trans", Array::f64(vec![n, 3], trans));
    npz.push("betas", Array::f64(vec![16], vec![0.0; 16]));
    npz.push("num_betas", Array::scalar_i64(16));
    npz.push("gender", Array::text("neutral"));
    npz.push("surface_model_type", Array::text("smplx"));
    npz.push("mocap_framerate", Array::scalar_f64(take.fps));
    npz.push("mocap_frame_rate", Array::scalar_f64(take.fps));
    Ok(npz)
}

/// Per frame the 55 local rotations and the pelvis position (model frame) of AMASS-style
/// `poses` and `trans`, undoing [`amass_arrays`].
pub fn from_amass(poses: &[f64], trans: &[f64], rig: &Rig) -> Result<Vec<(Vec<Quat>, [f64; 3])>> {
    let per = SMPLX_JOINTS * 3;
    if poses.len() % per != 0 || trans.len() * SMPLX_JOINTS != poses.len() {
        return Err(Error::invalid(format!(
            "poses of {} numbers and trans of {}: expected N × {per} and N × 3",
            poses.len(),
            trans.len()
        )));
    }
    let rest_pelvis = rig.skeleton.joints[rig.bones.hips].offset;
    let unturn = y_up_to_z_up().conjugate();
    Ok(poses
        .chunks(per)
        .zip(trans.chunks(3))
        .map(|(p, t)| {
            let rotations: Vec<Quat> = p
                .chunks(3)
                .enumerate()
                .map(|(j, v)| {
                    let q = from_axis_angle([v[0], v[1], v[2]]);
                    if j == 0 {
                        unturn * q
                    } else {
                        q
                    }
                })
                .collect();
            let world = [
                t[0] + rest_pelvis[0],
                t[1] + rest_pelvis[1],
                t[2] + rest_pelvis[2],
            ];
            (rotations, unturn.rotate(world))
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rig_has_the_smplx_joint_order() {
        let rig = rig().unwrap();
        let names: Vec<&str> = rig.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names.len(), SMPLX_JOINTS);
        assert_eq!(&names[..4], ["pelvis", "left_hip", "right_hip", "spine1"]);
        assert_eq!(names[12], "neck");
        assert_eq!(names[15], "head");
        assert_eq!(names[21], "right_wrist");
        assert_eq!(names[22], "jaw");
        assert_eq!(names[25], "left_index1");
        assert_eq!(names[37], "left_thumb1");
        assert_eq!(names[40], "right_index1");
        assert_eq!(names[54], "right_thumb3");
        // The SMPL-X kinematic tree's parents.
        let parents: Vec<i64> = rig
            .skeleton
            .joints
            .iter()
            .map(|j| j.parent.map_or(-1, |p| p as i64))
            .collect();
        assert_eq!(
            &parents[..25],
            [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15]
        );
        assert_eq!(&parents[25..31], [20, 25, 26, 20, 28, 29]);
        assert_eq!(&parents[40..43], [21, 40, 41]);
    }

    #[test]
    fn axis_angle_round_trips() {
        for (axis, degrees) in [
            ([1.0, 0.0, 0.0], 0.0),
            ([0.0, 1.0, 0.0], 1e-9),
            ([1.0, 2.0, -3.0], 37.0),
            ([0.3, -0.2, 0.9], 179.9),
        ] {
            let q = Quat::from_axis_angle(axis, f64::to_radians(degrees));
            let v = axis_angle(q);
            let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            assert!((angle.to_degrees() - degrees).abs() < 1e-9, "{degrees}: {v:?}");
            assert!(from_axis_angle(v).angle_between(q) < 1e-9);
        }
    }
}

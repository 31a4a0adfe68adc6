//! Retargeting from the database skeleton (the synthetic speaker's, BEAT's joints) to every
//! target rig: rests map to rests, known and random poses give the same world directions of
//! upper arms, forearms and hands on every rig, sides stay sides, and the BVH, GLB and SMPL-X
//! files reopen to the same frames.

mod skip;
use qpgesture::corpus::synth::skeleton::skeleton as database_skeleton;
use qpgesture::motion::{bvh, forward, Axis, JointMap, Motion, Pose, Quat, Skeleton};
use qpgesture::retarget::builtin::BUILTIN_RIGS;
use qpgesture::retarget::npz::{Data, Npz};
use qpgesture::retarget::smplx::{from_amass, SMPLX_JOINTS};
use qpgesture::retarget::{Retargeter, Rig, RigSkeleton, Rigs, TargetMotion};
use rand::{Rng, SeedableRng};
use std::path::Path;
use std::sync::Arc;

fn source() -> (Skeleton, JointMap) {
    let s = database_skeleton();
    let map = JointMap::resolve(&s);
    (s, map)
}

fn rigs() -> Rigs {
    Rigs::builtin().expect("built-in rigs")
}

fn builtin_rigs() -> Vec<Arc<Rig>> {
    let r = rigs();
    BUILTIN_RIGS
        .iter()
        .map(|n| r.get(n).expect("rig").expect("a rig, not the database"))
        .collect()
}

fn q(axis: Axis, degrees: f64) -> Quat {
    Quat::about(axis, degrees)
}

/// A pose of the source skeleton: its rest with these joints' local rotations.
fn pose(skeleton: &Skeleton, rotations: &[(&str, Quat)]) -> Pose {
    let mut p = Motion::rest_pose(skeleton);
    for (name, r) in rotations {
        let j = skeleton
            .find(name)
            .unwrap_or_else(|| panic!("no joint {name}"));
        p.rotations[j] = *r;
    }
    p
}

/// The named poses: arms raised, forward, crossed, hands at the chest; each also with the
/// spine bent, the neck turned and the hips facing 30° away.
fn known_poses(s: &Skeleton) -> Vec<(String, Pose)> {
    use Axis::{X, Y, Z};
    let base: Vec<(&str, Vec<(&str, Quat)>)> = vec![
        (
            "raised",
            vec![("LeftArm", q(Z, 90.0)), ("RightArm", q(Z, -90.0))],
        ),
        (
            "forward",
            vec![("LeftArm", q(Y, -90.0)), ("RightArm", q(Y, 90.0))],
        ),
        (
            "crossed",
            vec![
                ("LeftArm", q(Y, -60.0) * q(Z, -20.0)),
                ("LeftForeArm", q(Y, -80.0)),
                ("LeftHand", q(X, 30.0)),
                ("RightArm", q(Y, 60.0) * q(Z, 20.0)),
                ("RightForeArm", q(Y, 80.0)),
                ("RightHand", q(X, 30.0)),
            ],
        ),
        (
            "hands at the chest",
            vec![
                ("LeftArm", q(Z, -70.0)),
                ("LeftForeArm", q(Y, -120.0)),
                ("LeftHand", q(Z, 20.0)),
                ("RightArm", q(Z, 70.0)),
                ("RightForeArm", q(Y, 120.0)),
                ("RightHand", q(Z, -20.0)),
            ],
        ),
    ];
    let bent = [
        ("Hips", q(Y, 30.0)),
        ("Spine1", q(X, 10.0)),
        ("Spine3", q(Z, -8.0)),
        ("Neck", q(Y, 15.0)),
        ("LeftShoulder", q(Z, 12.0)),
    ];
    let mut out = Vec::new();
    for (name, rotations) in base {
        out.push((name.to_string(), pose(s, &rotations)));
        let mut with_spine = rotations.clone();
        with_spine.extend(bent);
        out.push((format!("{name}, spine bent"), pose(s, &with_spine)));
    }
    out
}

/// Deterministic random poses: every joint turned by up to 60° about a random axis.
fn random_poses(s: &Skeleton, count: usize) -> Vec<Pose> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    (0..count)
        .map(|_| {
            let mut p = Motion::rest_pose(s);
            for r in &mut p.rotations {
                let axis = [
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ];
                *r = Quat::from_axis_angle(axis, rng.random_range(0.0..60f64).to_radians());
            }
            p
        })
        .collect()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The angle between two directions in degrees (by atan2, accurate near 0).
fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    let c = qpgesture::motion::rotation::cross(a, b);
    (c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        .sqrt()
        .atan2(dot)
        .to_degrees()
}

/// Per side (right, left) the world directions of upper arm, forearm and hand on the source.
fn source_directions(s: &Skeleton, p: &Pose) -> [[[f64; 3]; 3]; 2] {
    let g = forward(s, p).expect("fk");
    let at = |n: &str| s.find(n).expect("joint");
    ["Right", "Left"].map(|side| {
        let (u, l, h) = (
            at(&format!("{side}Arm")),
            at(&format!("{side}ForeArm")),
            at(&format!("{side}Hand")),
        );
        let tip = s.joints[h].end_site.expect("hand end site");
        [
            sub(g.positions[l], g.positions[u]),
            sub(g.positions[h], g.positions[l]),
            g.rotations[h].rotate(tip),
        ]
    })
}

/// Global positions and rotations of a rig pose (the hips at `hips_t`).
fn rig_fk(rig: &Rig, rotations: &[Quat], hips_t: [f64; 3]) -> (Vec<[f64; 3]>, Vec<Quat>) {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut globals: Vec<Quat> = Vec::new();
    for (i, j) in rig.skeleton.joints.iter().enumerate() {
        let t = if i == rig.bones.hips {
            hips_t
        } else {
            j.offset
        };
        match j.parent {
            Some(p) => {
                let d = globals[p].rotate(t);
                positions.push([
                    positions[p][0] + d[0],
                    positions[p][1] + d[1],
                    positions[p][2] + d[2],
                ]);
                globals.push(globals[p] * rotations[i]);
            }
            None => {
                positions.push(t);
                globals.push(rotations[i]);
            }
        }
    }
    (positions, globals)
}

/// The same directions on a rig; a hand without a tip points along the forearm's rest
/// direction carried in its own frame.
fn rig_directions(rig: &Rig, rotations: &[Quat], hips_t: [f64; 3]) -> [[[f64; 3]; 3]; 2] {
    let (positions, globals) = rig_fk(rig, rotations, hips_t);
    let (rest_p, rest_r) = rig.skeleton.rest_globals();
    [0, 1].map(|side| {
        let arm = rig.bones.arms[side];
        let hand_axis = rig.skeleton.joints[arm.hand].tip.unwrap_or_else(|| {
            rest_r[arm.hand]
                .conjugate()
                .rotate(sub(rest_p[arm.hand], rest_p[arm.lower]))
        });
        [
            sub(positions[arm.lower], positions[arm.upper]),
            sub(positions[arm.hand], positions[arm.lower]),
            globals[arm.hand].rotate(hand_axis),
        ]
    })
}

fn retarget(r: &mut Retargeter, p: &Pose) -> (Vec<Quat>, [f64; 3]) {
    let mut out = vec![Quat::IDENTITY; r.rig().skeleton.joints.len()];
    let t = r.retarget(p, &mut out).expect("retarget");
    (out, t)
}

/// Every direction of the rig's pose within `tolerance` degrees of the source's.
fn check_directions(
    rig: &Rig,
    r: &mut Retargeter,
    s: &Skeleton,
    what: &str,
    p: &Pose,
    tolerance: f64,
) {
    check_turned(rig, r, s, what, p, tolerance, Quat::IDENTITY)
}

/// The same for a rig whose world is the source's turned by `turn` (a rig facing −Z).
fn check_turned(
    rig: &Rig,
    r: &mut Retargeter,
    s: &Skeleton,
    what: &str,
    p: &Pose,
    tolerance: f64,
    turn: Quat,
) {
    let (out, t) = retarget(r, p);
    let want = source_directions(s, p).map(|side| side.map(|d| turn.rotate(d)));
    let got = rig_directions(rig, &out, t);
    for side in 0..2 {
        for (k, bone) in ["upper arm", "forearm", "hand"].iter().enumerate() {
            let a = angle(want[side][k], got[side][k]);
            assert!(
                a <= tolerance,
                "{}: {what}: the {} {bone} is {a:.4}° off",
                rig.name,
                ["right", "left"][side]
            );
        }
    }
}

#[test]
fn each_targets_rest_pose_comes_from_the_database_rest_exactly() {
    let (s, map) = source();
    for rig in builtin_rigs() {
        let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
        let (out, hips) = retarget(&mut r, &Motion::rest_pose(&s));
        for (j, got) in rig.skeleton.joints.iter().zip(&out) {
            let a = got.angle_between(j.rest);
            assert!(a < 1e-9, "{}: {} is {a}° from its rest", rig.name, j.name);
        }
        let rest = rig.skeleton.joints[rig.bones.hips].offset;
        assert!(
            (0..3).all(|k| (hips[k] - rest[k]).abs() < 1e-9),
            "{}: {hips:?}",
            rig.name
        );
    }
}

#[test]
fn known_poses_give_the_same_directions_on_every_target() {
    let (s, map) = source();
    for rig in builtin_rigs() {
        let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
        for (name, p) in known_poses(&s) {
            check_directions(&rig, &mut r, &s, &name, &p, 5.0);
            // The retarget is exact, not merely within the 5° asked for.
            check_directions(&rig, &mut r, &s, &name, &p, 1e-6);
        }
        for (i, p) in random_poses(&s, 50).iter().enumerate() {
            check_directions(&rig, &mut r, &s, &format!("random pose {i}"), p, 1e-6);
        }
    }
}

#[test]
fn left_stays_left_and_right_stays_right() {
    let (s, map) = source();
    // Only the left arm raised.
    let p = pose(&s, &[("LeftArm", q(Axis::Z, 90.0))]);
    for rig in builtin_rigs() {
        let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
        let (out, t) = retarget(&mut r, &p);
        let (positions, _) = rig_fk(&rig, &out, t);
        let [right, left] = rig.bones.arms;
        let name = |j: usize| rig.skeleton.joints[j].name.to_ascii_lowercase();
        assert!(
            name(left.hand).contains("left") || name(left.hand).ends_with("_l"),
            "{}",
            name(left.hand)
        );
        let (lh, rh) = (positions[left.hand], positions[right.hand]);
        assert!(
            lh[1] > rh[1] + 0.3 / rig.metres_per_unit,
            "{}: the left hand is raised",
            rig.name
        );
        // The character's left is +X on every rig (all face +Z).
        assert!(lh[0] > 0.0 && rh[0] < 0.0, "{}: {lh:?} {rh:?}", rig.name);
    }
}

#[test]
fn spine_and_neck_chains_end_where_the_sources_end() {
    let (s, map) = source();
    let p = known_poses(&s).remove(1).1;
    let g = forward(&s, &p).expect("fk");
    for rig in builtin_rigs() {
        let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
        let (out, t) = retarget(&mut r, &p);
        let (_, globals) = rig_fk(&rig, &out, t);
        let (_, rest) = rig.skeleton.rest_globals();
        let delta = |j: usize| globals[j] * rest[j].conjugate();
        let top = *rig.bones.spine.last().expect("spine");
        for (target, source) in [
            (top, "Spine3"),
            (rig.bones.head, "Head"),
            (rig.bones.hips, "Hips"),
        ] {
            let want = g.rotations[s.find(source).expect("joint")];
            let a = delta(target).angle_between(want);
            assert!(
                a < 1e-9,
                "{}: {} turns {a}° off {source}",
                rig.name,
                rig.skeleton.joints[target].name
            );
        }
    }
}

/// The Mixamo-named BVH of an A-pose rig (arms 45° down), identity rests, centimetres.
fn a_pose_bvh() -> String {
    let (c, s45) = (
        std::f64::consts::FRAC_1_SQRT_2,
        -std::f64::consts::FRAC_1_SQRT_2,
    );
    let mut text = String::from("HIERARCHY\nROOT mixamorig:Hips\n{\nOFFSET 0 95 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    text += "JOINT mixamorig:Spine\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "JOINT mixamorig:Spine1\n{\nOFFSET 0 15 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "JOINT mixamorig:Neck\n{\nOFFSET 0 24 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "JOINT mixamorig:Head\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 20 0\n}\n}\n}\n";
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        let arm = |len: f64| format!("{} {} 0", x * len * c, len * s45);
        text += &format!("JOINT mixamorig:{side}Shoulder\n{{\nOFFSET {} 20 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n", x * 3.0);
        text += &format!("JOINT mixamorig:{side}Arm\n{{\nOFFSET {} 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n", x * 12.0);
        text += &format!("JOINT mixamorig:{side}ForeArm\n{{\nOFFSET {}\nCHANNELS 3 Zrotation Xrotation Yrotation\n", arm(30.0));
        text += &format!(
            "JOINT mixamorig:{side}Hand\n{{\nOFFSET {}\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
            arm(25.0)
        );
        text += &format!("End Site\n{{\nOFFSET {}\n}}\n}}\n}}\n}}\n}}\n", arm(15.0));
    }
    text += "}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.0166667\n";
    text += &vec!["0"; 6 + 3 * 12].join(" ");
    text.push('\n');
    text
}

#[test]
fn an_a_pose_custom_rig_from_bvh_is_lined_up_with_the_t_pose_database() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("apose.bvh");
    std::fs::write(&path, a_pose_bvh()).expect("write");
    let mut rigs = rigs();
    rigs.register("apose", &path)
        .expect("register the A-pose rig");
    let rig = rigs.get("apose").expect("get").expect("rig");
    assert_eq!(rig.metres_per_unit, 0.01, "a BVH 1.5 m tall in centimetres");
    assert_eq!((rig.bones.spine.len(), rig.bones.neck.len()), (2, 1));
    let (s, map) = source();
    let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
    // The database's rest (a T-pose) puts this rig's arms out straight, not at its A-pose rest.
    check_directions(&rig, &mut r, &s, "rest", &Motion::rest_pose(&s), 1e-6);
    for (name, p) in known_poses(&s) {
        check_directions(&rig, &mut r, &s, &name, &p, 1e-6);
    }
}

/// The GLB of a rig's rest skeleton (no animation).
fn rest_glb(rig: &Rig, skeleton: &RigSkeleton) -> Vec<u8> {
    qpgesture::retarget::gltf::glb(&qpgesture::retarget::gltf::RigAnimation {
        skeleton,
        hips: rig.bones.hips,
        rotations: &[],
        hips_translations: &[],
        fps: 60.0,
        metres_per_unit: rig.metres_per_unit,
    })
    .expect("glb")
}

/// A GLB's JSON chunk replaced (the binary chunk kept).
fn with_json(glb: &[u8], edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let len = u32::from_le_bytes(glb[12..16].try_into().expect("4 bytes")) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).expect("json");
    edit(&mut doc);
    let mut json = serde_json::to_vec(&doc).expect("json");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = &glb[20 + len..];
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(bin);
    out
}

#[test]
fn a_glb_rig_facing_minus_z_with_a_json_map_and_short_chains() {
    let builtin = rigs().get("ue5").expect("get").expect("ue5");
    // The whole rig turned to face −Z (as VRM 0.x models do), by its root's rest rotation.
    let mut skeleton = builtin.skeleton.clone();
    skeleton.joints[0].rest = q(Axis::Y, 180.0) * skeleton.joints[0].rest;
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("ue5_back.glb"),
        rest_glb(&builtin, &skeleton),
    )
    .expect("glb");
    let map = serde_json::json!({
        "skeleton": "ue5_back.glb",
        "bones": {
            "hips": "pelvis", "spine": ["spine_02", "spine_05"], "head": "head",
            "leftUpperArm": "upperarm_l", "leftLowerArm": "lowerarm_l", "leftHand": "hand_l",
            "rightUpperArm": "upperarm_r", "rightLowerArm": "lowerarm_r", "rightHand": "hand_r"
        }
    });
    std::fs::write(dir.path().join("ue5_back.json"), map.to_string()).expect("json");
    let mut rigs = rigs();
    rigs.register("back", &dir.path().join("ue5_back.json"))
        .expect("register");
    let rig = rigs.get("back").expect("get").expect("rig");
    assert!(rig.bones.neck.is_empty() && rig.bones.arms[0].shoulder.is_none());
    let (s, map) = source();
    let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
    // The glTF's float rest pose: at the database's rest every joint is at its rest, to f32.
    let (out, _) = retarget(&mut r, &Motion::rest_pose(&s));
    for (j, got) in rig.skeleton.joints.iter().zip(&out) {
        assert!(got.angle_between(j.rest) < 1e-3, "{} off its rest", j.name);
    }
    for (name, p) in known_poses(&s) {
        check_turned(&rig, &mut r, &s, &name, &p, 1e-3, q(Axis::Y, 180.0));
    }
    // Facing −Z: the character's left hand is at −X.
    let (out, t) = retarget(&mut r, &Motion::rest_pose(&s));
    let (positions, _) = rig_fk(&rig, &out, t);
    assert!(positions[rig.bones.arms[1].hand][0] < 0.0);
    // A map naming a joint the file lacks is refused, naming it.
    let bad = serde_json::json!({"skeleton": "ue5_back.glb", "bones": {"hips": "Pelvis"}});
    std::fs::write(dir.path().join("bad.json"), bad.to_string()).expect("json");
    let e = rigs
        .register("bad", &dir.path().join("bad.json"))
        .unwrap_err();
    assert!(e.to_string().contains("\"Pelvis\""), "{e}");
}

#[test]
fn a_vrm_file_maps_itself_through_its_humanoid_extension() {
    let builtin = rigs().get("vrm").expect("get").expect("vrm");
    let glb = rest_glb(&builtin, &builtin.skeleton);
    // VRM 1.0's humanoid: bone name → node (joint i is node i + 1, under the Armature node).
    let vrm = with_json(&glb, |doc| {
        let mut bones = serde_json::Map::new();
        for (i, j) in builtin.skeleton.joints.iter().enumerate() {
            bones.insert(j.name.clone(), serde_json::json!({"node": i + 1}));
        }
        doc["extensionsUsed"] = serde_json::json!(["VRMC_vrm"]);
        doc["extensions"] = serde_json::json!({"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": bones}}});
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("avatar.vrm");
    std::fs::write(&path, vrm).expect("vrm");
    let mut rigs = rigs();
    rigs.register("avatar", &path).expect("register the VRM");
    let rig = rigs.get("avatar").expect("get").expect("rig");
    let names: Vec<&str> = rig
        .bones
        .spine
        .iter()
        .map(|&j| rig.skeleton.joints[j].name.as_str())
        .collect();
    assert_eq!(names, ["spine", "chest"]);
    let (s, map) = source();
    let mut r = Retargeter::new(&s, &map, rig.clone()).expect("plan");
    for (name, p) in known_poses(&s) {
        check_directions(&rig, &mut r, &s, &name, &p, 1e-3);
    }
    // Its local rotations are the built-in vrm target's (the normalised rig's), to f32.
    let mut builtin_r = Retargeter::new(&s, &map, builtin.clone()).expect("plan");
    for (_, p) in known_poses(&s) {
        let (a, _) = retarget(&mut r, &p);
        let (b, _) = retarget(&mut builtin_r, &p);
        for (i, j) in builtin.skeleton.joints.iter().enumerate() {
            let k = rig.skeleton.find(&j.name).expect("same joint");
            assert!(a[k].angle_between(b[i]) < 1e-3, "{}", j.name);
        }
    }
    std::fs::write(&path, &glb).expect("a GLB without the extension");
    assert!(rigs.register("plain", &path).is_err());
}

/// A few frames of known poses as a source motion.
fn source_motion() -> Motion {
    let (s, _) = source();
    let mut frames: Vec<Pose> = known_poses(&s).into_iter().map(|(_, p)| p).collect();
    frames.extend(random_poses(&s, 8));
    for (i, f) in frames.iter_mut().enumerate() {
        f.translations[0] = [i as f64 * 0.5, 1.0 - i as f64 * 0.1, 2.0];
    }
    Motion {
        skeleton: s,
        fps: 60.0,
        frames,
    }
}

#[test]
fn bvh_outputs_reopen_to_the_same_frames() {
    let motion = source_motion();
    let map = JointMap::resolve(&motion.skeleton);
    for rig in builtin_rigs() {
        let take = TargetMotion::new(&motion, &map, Some(rig.clone())).expect("take");
        let text = bvh::to_string(&take.to_bvh_motion());
        let (again, warnings) = bvh::parse(&text, Path::new("out.bvh")).expect("reopen");
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(again.skeleton.joints.len(), rig.skeleton.joints.len());
        assert_eq!(again.frames.len(), motion.frames.len());
        let hips_name = &rig.skeleton.joints[rig.bones.hips].name;
        for (f, frame) in again.frames.iter().enumerate() {
            for (k, j) in again.skeleton.joints.iter().enumerate() {
                let i = rig.skeleton.find(&j.name).expect("a rig joint");
                let a = frame.rotations[k].angle_between(take.rotations[f][i]);
                assert!(a < 1e-4, "{}: frame {f} {}: {a}°", rig.name, j.name);
            }
            let h = again.skeleton.find(hips_name).expect("hips");
            let want = take.hips_translations[f];
            assert!((0..3).all(|c| (frame.translations[h][c] - want[c]).abs() < 1e-5));
        }
    }
}

/// The f32 values of an accessor of a GLB.
fn accessor_values(doc: &gltf::Document, blob: &[u8], index: usize) -> Vec<f32> {
    let a = doc.accessors().nth(index).expect("accessor");
    let view = a.view().expect("view");
    let start = view.offset() + a.offset();
    blob[start..start + view.length()]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[test]
fn glb_outputs_are_valid_gltf_and_reopen_to_the_same_frames() {
    let motion = source_motion();
    let map = JointMap::resolve(&motion.skeleton);
    let mut targets: Vec<Option<Arc<Rig>>> = builtin_rigs().into_iter().map(Some).collect();
    targets.push(None);
    for rig in targets {
        let take = TargetMotion::new(&motion, &map, rig.clone()).expect("take");
        let bytes = take.to_glb().expect("glb");
        // The gltf crate validates the document as it reads it.
        let file =
            gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", take.target));
        let blob = file.blob.as_deref().expect("a BIN chunk");
        let doc = &file.document;
        assert_eq!(doc.nodes().count(), take.skeleton.joints.len() + 1);
        assert_eq!(
            doc.skins().next().expect("skin").joints().count(),
            take.skeleton.joints.len()
        );
        let animation = doc.animations().next().expect("an animation");
        let mut rotations = 0;
        for channel in animation.channels() {
            let node = channel.target().node();
            let joint = node.index() - 1;
            assert_eq!(node.name(), Some(take.skeleton.joints[joint].name.as_str()));
            let times = accessor_values(doc, blob, channel.sampler().input().index());
            assert_eq!(times.len(), motion.frames.len());
            assert!((times[1] - 1.0 / 60.0).abs() < 1e-6);
            let values = accessor_values(doc, blob, channel.sampler().output().index());
            match channel.target().property() {
                gltf::animation::Property::Rotation => {
                    rotations += 1;
                    for (f, v) in values.chunks_exact(4).enumerate() {
                        let got = Quat::new(v[3] as f64, v[0] as f64, v[1] as f64, v[2] as f64);
                        let a = got.angle_between(take.rotations[f][joint]);
                        assert!(a < 1e-3, "{}: frame {f} joint {joint}: {a}°", take.target);
                    }
                }
                gltf::animation::Property::Translation => {
                    assert_eq!(joint, take.hips);
                    for (f, v) in values.chunks_exact(3).enumerate() {
                        let want = take.hips_translations[f];
                        assert!((0..3).all(|c| (v[c] as f64 - want[c]).abs() < 1e-4));
                    }
                }
                other => panic!("an unexpected channel {other:?}"),
            }
        }
        assert_eq!(rotations, take.skeleton.joints.len());
    }
}

#[test]
fn smplx_npz_round_trips_through_its_own_forward_kinematics() {
    let motion = source_motion();
    let map = JointMap::resolve(&motion.skeleton);
    let rig = rigs().get("smplx").expect("get").expect("smplx");
    let take = TargetMotion::new(&motion, &map, Some(rig.clone())).expect("take");
    let npz = Npz::from_bytes(&take.to_npz().expect("npz")).expect("reopen");
    let n = motion.frames.len();
    let shape = |name: &str| {
        npz.get(name)
            .unwrap_or_else(|| panic!("no {name}"))
            .shape
            .clone()
    };
    assert_eq!(shape("poses"), [n, SMPLX_JOINTS * 3]);
    assert_eq!(shape("trans"), [n, 3]);
    assert_eq!(shape("betas"), [16]);
    assert_eq!(shape("root_orient"), [n, 3]);
    assert_eq!(shape("pose_body"), [n, 63]);
    assert_eq!(shape("pose_hand"), [n, 90]);
    assert_eq!(
        npz.get("gender").map(|a| &a.data),
        Some(&Data::Text("neutral".into()))
    );
    assert_eq!(
        npz.get("mocap_framerate").and_then(|a| a.as_f64()),
        Some(&[60.0][..])
    );
    let poses = npz.get("poses").and_then(|a| a.as_f64()).expect("f8 poses");
    let trans = npz.get("trans").and_then(|a| a.as_f64()).expect("f8 trans");
    // pose_body is poses' joints 1..22.
    let body = npz.get("pose_body").and_then(|a| a.as_f64()).expect("f8");
    assert_eq!(&body[..63], &poses[3..66]);
    let frames = from_amass(poses, trans, &rig).expect("from the arrays");
    let (s, _) = source();
    for (f, (rotations, pelvis)) in frames.iter().enumerate() {
        for (j, r) in rotations.iter().enumerate() {
            assert!(
                r.angle_between(take.rotations[f][j]) < 1e-9,
                "frame {f} joint {j}"
            );
        }
        assert!((0..3).all(|k| (pelvis[k] - take.hips_translations[f][k]).abs() < 1e-9));
        // Its own forward kinematics puts the arms where the source's are.
        let want = source_directions(&s, &motion.frames[f]);
        let got = rig_directions(&rig, rotations, *pelvis);
        for side in 0..2 {
            for k in 0..3 {
                assert!(angle(want[side][k], got[side][k]) < 1e-6, "frame {f}");
            }
        }
        // The legs, jaw, eyes and fingers stay at rest (zero vectors).
        for j in [1, 2, 4, 5, 7, 8, 10, 11, 22, 23, 24, 30, 45] {
            let v = &poses[(f * SMPLX_JOINTS + j) * 3..][..3];
            assert!(v.iter().all(|x| x.abs() < 1e-12), "joint {j}: {v:?}");
        }
    }
    // Only the smplx rig writes .npz.
    let vrm = TargetMotion::new(&motion, &map, rigs().get("vrm").expect("get")).expect("take");
    assert!(vrm.to_npz().is_err());
}

#[test]
#[ignore = "needs the Python environment made by scripts/setup.sh"]
fn numpy_reads_the_npz() {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/.venv/bin/python");
    if !python.exists() {
        skip::skip(format_args!(
            "{} is absent (made by scripts/setup.sh)",
            python.display()
        ));
        return;
    }
    let motion = source_motion();
    let map = JointMap::resolve(&motion.skeleton);
    let take = TargetMotion::new(&motion, &map, rigs().get("smplx").expect("get")).expect("take");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("take.npz");
    take.write(&path).expect("write");
    let script = "import sys, numpy as np\nd = np.load(sys.argv[1])\n\
        print(d['poses'].shape, d['trans'].shape, d['betas'].shape, str(d['gender']), float(d['mocap_framerate']))";
    let out = std::process::Command::new(python)
        .args(["-c", script])
        .arg(&path)
        .output()
        .expect("python");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        text.trim(),
        format!(
            "({}, 165) ({}, 3) (16,) neutral 60.0",
            motion.frames.len(),
            motion.frames.len()
        )
    );
}

#[test]
fn a_database_without_arms_cannot_be_retargeted() {
    let (mut s, _) = source();
    s.joints.truncate(9); // hips, spine, neck and head only
    let map = JointMap::resolve(&s);
    let rig = rigs().get("vrm").expect("get").expect("vrm");
    let e = Retargeter::new(&s, &map, rig).unwrap_err();
    assert!(e.to_string().contains("RightArm"), "{e}");
}

//! Custom rigs from files: a VRM model (its humanoid extension names the bones), a BVH or
//! glTF/GLB skeleton whose bone names the canonical naming schemes recognise (Mixamo, Unreal,
//! Unity, Biped, CMU, SMPL…), or a JSON file that names a skeleton file and maps its bones:
//!
//! ```json
//! {"skeleton": "avatar.glb",
//!  "bones": {"hips": "Pelvis", "spine": ["Spine", "Chest"], "neck": ["Neck"], "head": "Head",
//!            "leftShoulder": "L_Clavicle", "leftUpperArm": "L_UpperArm",
//!            "leftLowerArm": "L_Forearm", "leftHand": "L_Hand", "right…": "…"}}
//! ```
//!
//! `spine` lists 1 to 5 bones from the hips up, `neck` 0 to 3; shoulders are optional. A
//! glTF's rest pose is its nodes' transforms; the skeleton is its first skin's joints and
//! every node above them, so that local rotations are those of the file's own nodes.

use super::gltf::{read_json, skin_skeleton};
use super::rig::{Arm, BoneMap, Rig, RigSkeleton};
use super::solver::source_bones;
use crate::motion::{bvh, JointMap, Skeleton};
use crate::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Loads the rig `name` from `path` (`.vrm`, `.glb`, `.gltf`, `.bvh` or a `.json` bone map).
pub fn load(name: &str, path: &Path) -> Result<Rig> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let rig = match ext.as_str() {
        "json" => from_json(name, path)?,
        "vrm" => {
            let doc = read_json(&read(path)?, path)?;
            let (skeleton, index_of) = skin_skeleton(&doc, path)?;
            let bones = vrm_bones(&doc, &skeleton, &index_of, path)?;
            Rig::new(name, skeleton, bones, 1.0)?
        }
        "glb" | "gltf" | "bvh" => {
            let (skeleton, metres) = skeleton_file(path)?;
            let bones = bones_by_names(&skeleton, path)?;
            Rig::new(name, skeleton, bones, metres)?
        }
        _ => {
            return Err(Error::invalid(format!(
                "rig {name}: {}: expected a .vrm, .glb, .gltf, .bvh or .json file",
                path.display()
            )))
        }
    };
    Ok(rig)
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// A BVH or glTF skeleton and its metres per unit (a BVH taller than 5 units is taken to be
/// in centimetres).
fn skeleton_file(path: &Path) -> Result<(RigSkeleton, f64)> {
    let is_bvh = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
    if is_bvh {
        let (motion, _) = bvh::read(path)?;
        let skeleton = RigSkeleton::from_skeleton(&motion.skeleton);
        let (positions, _) = skeleton.rest_globals();
        let (lo, hi) = positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[1]), hi.max(p[1]))
            });
        let metres = if hi - lo > 5.0 { 0.01 } else { 1.0 };
        Ok((skeleton, metres))
    } else {
        let doc = read_json(&read(path)?, path)?;
        Ok((skin_skeleton(&doc, path)?.0, 1.0))
    }
}

/// The parts found by the canonical joint names.
fn bones_by_names(skeleton: &RigSkeleton, path: &Path) -> Result<BoneMap> {
    let plain = Skeleton {
        joints: skeleton
            .joints
            .iter()
            .map(|j| crate::motion::Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset,
                channels: Vec::new(),
                end_site: j.tip,
            })
            .collect(),
    };
    let map = JointMap::resolve(&plain);
    source_bones(&plain, &map).map_err(|e| {
        Error::invalid(format!(
            "{}: its bone names do not say which bone is which ({e}); name them in a JSON bone map",
            path.display()
        ))
    })
}

/// The bones a VRM's humanoid extension names (VRM 1.0 `VRMC_vrm` or VRM 0.x `VRM`).
fn vrm_bones(
    doc: &Value,
    skeleton: &RigSkeleton,
    index_of: &[Option<usize>],
    path: &Path,
) -> Result<BoneMap> {
    let mut named: Vec<(String, usize)> = Vec::new();
    if let Some(bones) = doc
        .pointer("/extensions/VRMC_vrm/humanoid/humanBones")
        .and_then(Value::as_object)
    {
        for (bone, v) in bones {
            if let Some(n) = v.get("node").and_then(Value::as_u64) {
                named.push((bone.clone(), n as usize));
            }
        }
    } else if let Some(bones) = doc
        .pointer("/extensions/VRM/humanoid/humanBones")
        .and_then(Value::as_array)
    {
        for b in bones {
            if let (Some(bone), Some(n)) = (
                b.get("bone").and_then(Value::as_str),
                b.get("node").and_then(Value::as_u64),
            ) {
                named.push((bone.to_string(), n as usize));
            }
        }
    } else {
        return Err(Error::invalid(format!(
            "{}: no VRM humanoid (VRMC_vrm or VRM extension)",
            path.display()
        )));
    }
    let joint = |bone: &str| -> Option<usize> {
        let (_, n) = named.iter().find(|(b, _)| b == bone)?;
        index_of.get(*n).copied().flatten()
    };
    let names = |bone: &str| joint(bone).map(|j| skeleton.joints[j].name.clone());
    let mut map = serde_json::Map::new();
    let put = |map: &mut serde_json::Map<String, Value>, key: &str, v: Value| {
        map.insert(key.to_string(), v);
    };
    for bone in ["hips", "head"] {
        if let Some(n) = names(bone) {
            put(&mut map, bone, Value::String(n));
        }
    }
    let spine: Vec<Value> = ["spine", "chest", "upperChest"]
        .iter()
        .filter_map(|b| names(b).map(Value::String))
        .collect();
    put(&mut map, "spine", Value::Array(spine));
    let neck: Vec<Value> = names("neck").map(Value::String).into_iter().collect();
    put(&mut map, "neck", Value::Array(neck));
    for side in ["left", "right"] {
        for part in ["Shoulder", "UpperArm", "LowerArm", "Hand"] {
            let key = format!("{side}{part}");
            if let Some(n) = names(&key) {
                put(&mut map, &key, Value::String(n));
            }
        }
    }
    bone_map(&Value::Object(map), skeleton, path)
}

/// A JSON bone map (the module's example) over the skeleton it names.
fn from_json(name: &str, path: &Path) -> Result<Rig> {
    let doc: Value = serde_json::from_slice(&read(path)?)
        .map_err(|e| Error::invalid(format!("{}: not JSON: {e}", path.display())))?;
    let file = doc
        .get("skeleton")
        .and_then(Value::as_str)
        .ok_or_else(|| {
            Error::invalid(format!(
                "{}: no \"skeleton\" (the BVH, glTF or VRM file of the rig)",
                path.display()
            ))
        })?;
    let skeleton_path = path.parent().unwrap_or(Path::new(".")).join(file);
    let (skeleton, metres) = skeleton_file(&skeleton_path)?;
    let metres = doc
        .get("metresPerUnit")
        .and_then(Value::as_f64)
        .unwrap_or(metres);
    let bones = doc.get("bones").ok_or_else(|| {
        Error::invalid(format!("{}: no \"bones\" map", path.display()))
    })?;
    let map = bone_map(bones, &skeleton, path)?;
    Rig::new(name, skeleton, map, metres)
}

/// `{"hips": NAME, "spine": [NAMES], "neck": [NAMES], "head": NAME, "leftUpperArm": NAME…}`
/// over `skeleton`.
fn bone_map(bones: &Value, skeleton: &RigSkeleton, path: &Path) -> Result<BoneMap> {
    let bad = |m: String| Error::invalid(format!("{}: {m}", path.display()));
    let Value::Object(fields) = bones else {
        return Err(bad("\"bones\" must be an object".into()));
    };
    const KEYS: [&str; 12] = [
        "hips", "spine", "neck", "head", "leftShoulder", "leftUpperArm", "leftLowerArm",
        "leftHand", "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",
    ];
    if let Some(k) = fields.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(bad(format!("unknown bone {k:?} (expected {})", KEYS.join(", "))));
    }
    let find = |name: &str| {
        skeleton
            .find(name)
            .ok_or_else(|| bad(format!("no joint named {name:?} in the skeleton")))
    };
    let one = |key: &str| -> Result<Option<usize>> {
        match fields.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => find(s).map(Some),
            Some(_) => Err(bad(format!("{key:?} must be a joint name"))),
        }
    };
    let need = |key: &str| one(key)?.ok_or_else(|| bad(format!("no {key:?} bone")));
    let list = |key: &str| -> Result<Vec<usize>> {
        match fields.get(key) {
            None | Some(Value::Null) => Ok(Vec::new()),
            Some(Value::String(s)) => Ok(vec![find(s)?]),
            Some(Value::Array(a)) => a
                .iter()
                .map(|v| {
                    v.as_str()
                        .ok_or_else(|| bad(format!("{key:?} must list joint names")))
                        .and_then(find)
                })
                .collect(),
            Some(_) => Err(bad(format!("{key:?} must be a joint name or a list of them"))),
        }
    };
    let arm = |side: &str| -> Result<Arm> {
        Ok(Arm {
            shoulder: one(&format!("{side}Shoulder"))?,
            upper: need(&format!("{side}UpperArm"))?,
            lower: need(&format!("{side}LowerArm"))?,
            hand: need(&format!("{side}Hand"))?,
        })
    };
    Ok(BoneMap {
        hips: need("hips")?,
        spine: list("spine")?,
        neck: list("neck")?,
        head: need("head")?,
        arms: [arm("right")?, arm("left")?],
    })
}

//! glTF 2.0: writing a rig's animation as a binary glTF (`.glb`), and reading a rig's rest
//! skeleton from a glTF, GLB or VRM file's skin.
//!
//! The written file has one node per rig joint (name, rest translation and rotation) under an
//! `Armature` node that scales the rig's units to metres, a skin listing the joints (so that
//! Blender makes an armature of them; there is no mesh), and one animation: per joint a
//! rotation channel, and the hips' translation, sampled at the motion's frame rate.

use super::rig::{RigJoint, RigSkeleton};
use crate::motion::{Mat3, Quat};
use crate::{Error, Result};
use serde_json::{json, Value};
use std::path::Path;

/// One rig's animation: per frame its local rotations and the hips' local translation.
pub struct RigAnimation<'a> {
    pub skeleton: &'a RigSkeleton,
    pub hips: usize,
    pub rotations: &'a [Vec<Quat>],
    pub hips_translations: &'a [[f64; 3]],
    pub fps: f64,
    pub metres_per_unit: f64,
}

/// The binary buffer as it is filled: each accessor's bytes, 4-byte aligned.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Adds `values` as one accessor of `kind` (SCALAR, VEC3, VEC4, MAT4); returns its index.
    fn accessor(&mut self, values: &[f32], kind: &str, width: usize, bounds: bool) -> usize {
        let offset = self.bin.len();
        for v in values {
            self.bin.extend_from_slice(&v.to_le_bytes());
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": offset, "byteLength": values.len() * 4
        }));
        let mut accessor = json!({
            "bufferView": self.views.len() - 1,
            "componentType": 5126,
            "count": values.len() / width,
            "type": kind,
        });
        if bounds {
            let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            accessor["min"] = json!([lo]);
            accessor["max"] = json!([hi]);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }
}

/// `[x, y, z, w]`, as glTF orders a quaternion.
fn xyzw(q: Quat) -> [f32; 4] {
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

/// The inverse of a joint's rest world matrix (rotation `r`, world position `p`, uniform
/// scale `s`), column-major.
fn inverse_bind(r: Quat, p: [f64; 3], s: f64) -> [f32; 16] {
    let m = r.to_matrix();
    // [s·R | p] maps x to s·R·x + p; its inverse is [Rᵀ/s | −Rᵀ·p/s].
    let mut out = [0f32; 16];
    for c in 0..3 {
        for row in 0..3 {
            out[c * 4 + row] = (m[c][row] / s) as f32;
        }
    }
    for row in 0..3 {
        let t: f64 = (0..3).map(|k| m[k][row] * p[k]).sum();
        out[12 + row] = (-t / s) as f32;
    }
    out[15] = 1.0;
    out
}

/// The GLB bytes of an animation.
pub fn glb(anim: &RigAnimation) -> Result<Vec<u8>> {
    let joints = &anim.skeleton.joints;
    let frames = anim.rotations.len();
    if anim.hips_translations.len() != frames || anim.rotations.iter().any(|r| r.len() != joints.len())
    {
        return Err(Error::Internal(
            "an animation whose frames do not fit its rig".into(),
        ));
    }
    let mut b = Builder::default();
    let (positions, rotations) = anim.skeleton.rest_globals();
    let s = anim.metres_per_unit;
    let ibm: Vec<f32> = positions
        .iter()
        .zip(&rotations)
        .flat_map(|(p, r)| inverse_bind(*r, p.map(|v| v * s), s))
        .collect();
    let ibm = b.accessor(&ibm, "MAT4", 16, false);
    let mut nodes = vec![json!({
        "name": "Armature",
        "scale": [s, s, s],
        "children": joints.iter().enumerate()
            .filter(|(_, j)| j.parent.is_none()).map(|(i, _)| i + 1).collect::<Vec<_>>(),
    })];
    for (i, j) in joints.iter().enumerate() {
        let children: Vec<usize> = joints
            .iter()
            .enumerate()
            .filter(|(_, c)| c.parent == Some(i))
            .map(|(k, _)| k + 1)
            .collect();
        let mut node = json!({
            "name": j.name,
            "translation": j.offset,
            "rotation": xyzw(j.rest.normalize()),
        });
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        nodes.push(node);
    }
    let mut root = json!({
        "asset": {"version": "2.0", "generator": concat!("qpgesture ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "skins": [{
            "name": "Armature",
            "joints": (1..=joints.len()).collect::<Vec<_>>(),
            "inverseBindMatrices": ibm,
        }],
    });
    if frames > 0 {
        root["animations"] = json!([animation(&mut b, anim)]);
    }
    root["accessors"] = json!(b.accessors);
    root["bufferViews"] = json!(b.views);
    root["buffers"] = json!([{"byteLength": b.bin.len()}]);
    let text = serde_json::to_vec(&root)
        .map_err(|e| Error::Internal(format!("glTF JSON: {e}")))?;
    Ok(container(text, b.bin))
}

/// The animation's samplers and channels; rotations kept on one hemisphere from frame to
/// frame so that interpolation takes the short way.
fn animation(b: &mut Builder, anim: &RigAnimation) -> Value {
    let frames = anim.rotations.len();
    let times: Vec<f32> = (0..frames).map(|f| (f as f64 / anim.fps) as f32).collect();
    let input = b.accessor(&times, "SCALAR", 1, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for j in 0..anim.skeleton.joints.len() {
        let mut previous = Quat::IDENTITY;
        let mut values = Vec::with_capacity(frames * 4);
        for (f, frame) in anim.rotations.iter().enumerate() {
            let mut q = frame[j];
            if f > 0 && q.dot(previous) < 0.0 {
                q = -q;
            }
            previous = q;
            values.extend(xyzw(q));
        }
        let output = b.accessor(&values, "VEC4", 4, false);
        samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
        channels.push(json!({
            "sampler": samplers.len() - 1,
            "target": {"node": j + 1, "path": "rotation"},
        }));
    }
    let values: Vec<f32> = anim
        .hips_translations
        .iter()
        .flat_map(|t| t.map(|v| v as f32))
        .collect();
    let output = b.accessor(&values, "VEC3", 3, false);
    samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
    channels.push(json!({
        "sampler": samplers.len() - 1,
        "target": {"node": anim.hips + 1, "path": "translation"},
    }));
    json!({"name": "gesture", "samplers": samplers, "channels": channels})
}

/// The GLB container: header, JSON chunk (space-padded), BIN chunk (zero-padded).
fn container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// The JSON of a `.gltf` file, or of a `.glb` / `.vrm` container's first chunk.
pub fn read_json(bytes: &[u8], path: &Path) -> Result<Value> {
    let bad = |m: &str| Error::invalid(format!("{}: {m}", path.display()));
    let text = if bytes.starts_with(b"glTF") {
        let word = |at: usize| {
            bytes
                .get(at..at + 4)
                .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize)
        };
        let len = word(12).ok_or_else(|| bad("a GLB cut short"))?;
        if bytes.get(16..20) != Some(b"JSON") {
            return Err(bad("a GLB whose first chunk is not JSON"));
        }
        bytes.get(20..20 + len).ok_or_else(|| bad("a GLB cut short"))?
    } else {
        bytes
    };
    serde_json::from_slice(text).map_err(|e| bad(&format!("not glTF JSON: {e}")))
}

/// A node's local transform: rotation, translation and scale (from TRS or a matrix).
fn node_transform(node: &Value) -> (Quat, [f64; 3], [f64; 3]) {
    let numbers = |key: &str| -> Option<Vec<f64>> {
        node.get(key)?
            .as_array()?
            .iter()
            .map(Value::as_f64)
            .collect()
    };
    if let Some(m) = numbers("matrix").filter(|m| m.len() == 16) {
        // Column-major; columns 0–2 hold the scaled axes.
        let col = |c: usize| [m[c * 4], m[c * 4 + 1], m[c * 4 + 2]];
        let scale = [0, 1, 2].map(|c| {
            let v = col(c);
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12)
        });
        let r: Mat3 = std::array::from_fn(|row| std::array::from_fn(|c| col(c)[row] / scale[c]));
        return (
            Quat::from_matrix_nearest(&r),
            [m[12], m[13], m[14]],
            scale,
        );
    }
    let r = numbers("rotation")
        .filter(|r| r.len() == 4)
        .map_or(Quat::IDENTITY, |r| Quat::new(r[3], r[0], r[1], r[2]).normalize());
    let t = numbers("translation")
        .filter(|t| t.len() == 3)
        .map_or([0.0; 3], |t| [t[0], t[1], t[2]]);
    let s = numbers("scale")
        .filter(|s| s.len() == 3)
        .map_or([1.0; 3], |s| [s[0], s[1], s[2]]);
    (r, t, s)
}

/// The rest skeleton of a glTF document's first skin: its joints and every node above them,
/// parents first, with world positions (in the file's metres) and rotations; scale is applied
/// to positions and dropped from rotations. Also gives each node's rig joint index.
pub fn skin_skeleton(doc: &Value, path: &Path) -> Result<(RigSkeleton, Vec<Option<usize>>)> {
    let bad = |m: &str| Error::invalid(format!("{}: {m}", path.display()));
    let nodes = doc
        .get("nodes")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("no nodes"))?;
    let skin_joints: Vec<usize> = doc
        .pointer("/skins/0/joints")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("no skin: a rig must have a skinned skeleton"))?
        .iter()
        .map(|j| j.as_u64().map(|j| j as usize).filter(|j| *j < nodes.len()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("a skin joint that is not a node"))?;
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n.get("children").and_then(Value::as_array).into_iter().flatten() {
            let c = c
                .as_u64()
                .map(|c| c as usize)
                .filter(|c| *c < nodes.len())
                .ok_or_else(|| bad("a child that is not a node"))?;
            if parent[c].replace(i).is_some() {
                return Err(bad("a node with two parents"));
            }
        }
    }
    // The joints and every node above them.
    let mut keep = vec![false; nodes.len()];
    for &j in &skin_joints {
        let mut at = Some(j);
        let mut steps = 0;
        while let Some(n) = at {
            keep[n] = true;
            at = parent[n];
            steps += 1;
            if steps > nodes.len() {
                return Err(bad("the node hierarchy has a cycle"));
            }
        }
    }
    // Parents first: depth-first from the roots.
    let mut order = Vec::new();
    let mut stack: Vec<usize> = (0..nodes.len())
        .rev()
        .filter(|&i| keep[i] && parent[i].is_none())
        .collect();
    while let Some(n) = stack.pop() {
        order.push(n);
        let children = nodes[n].get("children").and_then(Value::as_array);
        let kids: Vec<usize> = children
            .into_iter()
            .flatten()
            .filter_map(|c| c.as_u64().map(|c| c as usize))
            .filter(|&c| keep[c])
            .collect();
        stack.extend(kids.into_iter().rev());
    }
    let mut index_of: Vec<Option<usize>> = vec![None; nodes.len()];
    let mut world_r: Vec<Quat> = Vec::with_capacity(order.len());
    let mut world_p: Vec<[f64; 3]> = Vec::with_capacity(order.len());
    let mut world_s: Vec<[f64; 3]> = Vec::with_capacity(order.len());
    let mut joints = Vec::with_capacity(order.len());
    for (k, &n) in order.iter().enumerate() {
        let (r, t, s) = node_transform(&nodes[n]);
        let p = parent[n].and_then(|p| index_of[p]);
        let (gr, gp, gs) = match p {
            Some(p) => {
                let (pr, pp, ps): (Quat, [f64; 3], [f64; 3]) = (world_r[p], world_p[p], world_s[p]);
                let scaled = [t[0] * ps[0], t[1] * ps[1], t[2] * ps[2]];
                let d = pr.rotate(scaled);
                (
                    (pr * r).normalize(),
                    [pp[0] + d[0], pp[1] + d[1], pp[2] + d[2]],
                    [ps[0] * s[0], ps[1] * s[1], ps[2] * s[2]],
                )
            }
            None => (r, t, s),
        };
        let name = nodes[n]
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("node{n}"), str::to_string);
        let (offset, rest) = match p {
            Some(p) => {
                let pp: [f64; 3] = world_p[p];
                let d = [gp[0] - pp[0], gp[1] - pp[1], gp[2] - pp[2]];
                (world_r[p].conjugate().rotate(d), r)
            }
            None => (gp, gr),
        };
        joints.push(RigJoint {
            name,
            parent: p,
            offset,
            rest,
            tip: None,
        });
        index_of[n] = Some(k);
        world_r.push(gr);
        world_p.push(gp);
        world_s.push(gs);
    }
    Ok((RigSkeleton { joints }, index_of))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_glb_container_reads_back_as_its_json() {
        let bytes = container(br#"{"asset":{"version":"2.0"}}"#.to_vec(), vec![1, 2, 3]);
        assert_eq!(bytes.len() % 4, 0);
        let doc = read_json(&bytes, Path::new("x.glb")).unwrap();
        assert_eq!(doc["asset"]["version"], "2.0");
        assert!(read_json(b"glTF\x02\x00\x00\x00", Path::new("x.glb")).is_err());
        assert!(read_json(b"{nope", Path::new("x.gltf")).is_err());
    }

    #[test]
    fn inverse_bind_undoes_the_rest_matrix() {
        let r = Quat::from_axis_angle([0.3, 1.0, -0.2], 0.7);
        let (p, s) = ([1.0, 2.0, 3.0], 0.01);
        let inv = inverse_bind(r, p, s);
        // inv · (s·R·x + p) == x for x = (1, 0, 0).
        let rx = r.rotate([1.0, 0.0, 0.0]);
        let world = [s * rx[0] + p[0], s * rx[1] + p[1], s * rx[2] + p[2]];
        let back: Vec<f64> = (0..3)
            .map(|row| {
                (0..3).map(|c| inv[c * 4 + row] as f64 * world[c]).sum::<f64>()
                    + inv[12 + row] as f64
            })
            .collect();
        assert!((back[0] - 1.0).abs() < 1e-3 && back[1].abs() < 1e-3, "{back:?}");
    }
}

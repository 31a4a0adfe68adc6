"""GLB (glTF 2.0 binary) from a stream: a node per joint of the header's skeleton (offsets in
metres: centimetres are scaled when the rest pose spans more than 5 units) and one animation with a
rotation channel per joint, sampled at the stream's frame rate. Blender and three.js open it."""

from __future__ import annotations

import json
import struct


def _units(joints) -> float:
    reach = max((sum(v * v for v in j.offset) ** 0.5 for j in joints), default=0.0)
    return 0.01 if reach > 5 else 1.0


def to_glb(header, frames) -> bytes:
    joints = list(header.joints)
    scale = _units(joints)
    n, count = len(joints), len(frames)
    times = struct.pack(f"<{count}f", *(i / header.fps for i in range(count)))
    nodes = []
    for j in joints:
        node = {"name": j.name, "translation": [v * scale for v in j.offset]}
        nodes.append(node)
    for i, j in enumerate(joints):
        if j.parent >= 0:
            nodes[j.parent].setdefault("children", []).append(i)
    roots = [i for i, j in enumerate(joints) if j.parent < 0]
    blobs, views, accessors = [times], [], []
    views.append({"buffer": 0, "byteOffset": 0, "byteLength": len(times)})
    accessors.append({
        "bufferView": 0, "componentType": 5126, "count": count, "type": "SCALAR",
        "min": [0.0], "max": [(count - 1) / header.fps if count else 0.0],
    })
    offset = len(times)
    samplers, channels = [], []
    for i in range(n):
        values = []
        for f in frames:
            w, x, y, z = f[i * 4 : i * 4 + 4]
            values += [x, y, z, w]
        blob = struct.pack(f"<{len(values)}f", *values)
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob)})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": count, "type": "VEC4"})
        blobs.append(blob)
        offset += len(blob)
        samplers.append({"input": 0, "output": len(accessors) - 1, "interpolation": "LINEAR"})
        channels.append({"sampler": i, "target": {"node": i, "path": "rotation"}})
    doc = {
        "asset": {"version": "2.0", "generator": "qpgesture-client"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "animations": [{"name": "qpgesture", "samplers": samplers, "channels": channels}],
        "buffers": [{"byteLength": offset}],
        "bufferViews": views,
        "accessors": accessors,
    }
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary = b"".join(blobs)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (
        struct.pack("<III", 0x46546C67, 2, total)
        + struct.pack("<II", len(text), 0x4E4F534A) + text
        + struct.pack("<II", len(binary), 0x004E4942) + binary
    )


def read_glb_animation(data: bytes) -> tuple[list[str], list[list[float]]]:
    """A GLB's node names and, per frame, its animation's rotations as (w, x, y, z) per node."""
    magic, version, _ = struct.unpack_from("<III", data)
    if magic != 0x46546C67 or version != 2:
        raise ValueError("not a glTF 2.0 binary")
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + json_len])
    at = 20 + json_len
    binary = data[at + 8 : at + 8 + struct.unpack_from("<I", data, at)[0]]
    names = [nd.get("name", "") for nd in doc["nodes"]]
    animation = doc["animations"][0]
    count = doc["accessors"][animation["samplers"][0]["input"]]["count"]
    frames = [[1.0, 0.0, 0.0, 0.0] * len(names) for _ in range(count)]
    for ch in animation["channels"]:
        acc = doc["accessors"][animation["samplers"][ch["sampler"]]["output"]]
        view = doc["bufferViews"][acc["bufferView"]]
        values = struct.unpack_from(f"<{acc['count'] * 4}f", binary, view.get("byteOffset", 0))
        node = ch["target"]["node"]
        for i in range(count):
            x, y, z, w = values[i * 4 : i * 4 + 4]
            frames[i][node * 4 : node * 4 + 4] = [w, x, y, z]
    return names, frames

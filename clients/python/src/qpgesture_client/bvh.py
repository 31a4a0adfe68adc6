"""BVH from a stream: the header's one-frame skeleton BVH gives the hierarchy and each joint's
channels, the quaternion frames (w, x, y, z per joint, local) the rotations, written as Euler
angles in each joint's channel order (R = R_a R_b R_c for channels `a b c`, degrees). The root's
position stays at its rest value: a stream carries rotations only."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _matrix(q):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def quat_to_euler(q, order: str) -> list[float]:
    """Degrees in listed order such that R_a(α) R_b(β) R_c(γ) is the rotation `q` (w, x, y, z)."""
    a, b, c = (_AXES[ch] for ch in order)
    m = _matrix(q)
    s = 1.0 if (b + 3 - a) % 3 == 1 else -1.0
    if a == c:
        k = 3 - a - b
        sin_b = math.hypot(m[a][b], m[a][k])
        beta = math.atan2(sin_b, m[a][a])
        if sin_b > 1e-9:
            angles = [math.atan2(m[b][a], -s * m[k][a]), beta, math.atan2(m[a][b], s * m[a][k])]
        else:
            angles = [math.atan2(s * m[k][b], m[b][b]), beta, 0.0]
    else:
        cos_b = math.hypot(m[a][a], m[a][b])
        beta = math.atan2(s * m[a][c], cos_b)
        if cos_b > 1e-9:
            angles = [math.atan2(-s * m[b][c], m[c][c]), beta, math.atan2(-s * m[a][b], m[a][a])]
        else:
            angles = [math.atan2(s * m[c][b], m[b][b]), beta, 0.0]
    return [math.degrees(r) for r in angles]


@dataclass
class BvhJoint:
    name: str
    parent: int
    index: int
    offset: list[float] = field(default_factory=list)
    channels: list[str] = field(default_factory=list)
    end_site: list[float] | None = None


def parse_skeleton(text: str) -> tuple[str, list[BvhJoint], list[float]]:
    """The hierarchy text (up to MOTION), its joints in file order, the first frame's values."""
    match = re.search(r"^\s*MOTION\s*$", text, re.M)
    if not match:
        raise ValueError("the skeleton BVH has no MOTION section")
    hierarchy = text[: match.start()].rstrip() + "\n"
    joints: list[BvhJoint] = []
    stack: list[BvhJoint | None] = []
    name, in_end = None, False
    for line in hierarchy.splitlines():
        words = line.split()
        if not words:
            continue
        head = words[0]
        current = next((j for j in reversed(stack) if j is not None), None)
        if head in ("ROOT", "JOINT"):
            name = " ".join(words[1:])
        elif head == "End":
            in_end = True
        elif head == "{":
            if in_end:
                stack.append(None)
            else:
                joints.append(BvhJoint(name or "", current.index if current else -1, len(joints)))
                stack.append(joints[-1])
        elif head == "}":
            if stack.pop() is None:
                in_end = False
        elif head == "OFFSET" and current is not None:
            values = [float(v) for v in words[1:4]]
            if in_end:
                current.end_site = values
            else:
                current.offset = values
        elif head == "CHANNELS" and current is not None:
            current.channels = words[2:]
    lines = [ln.strip() for ln in text[match.end() :].splitlines() if ln.strip()]
    first = [float(v) for v in lines[2].split()] if len(lines) > 2 else []
    return hierarchy, joints, first


def to_bvh(header, frames) -> str:
    """`header`: the stream's StreamHeader; `frames`: per frame, 4 numbers per header joint."""
    hierarchy, joints, first = parse_skeleton(header.skeleton_bvh)
    index = {j.name: i for i, j in enumerate(header.joints)}
    plan, k = [], 0
    for joint in joints:
        if joint.name not in index:
            raise ValueError(f"joint {joint.name} of the skeleton BVH is not in the header")
        rest = [first[k + i] if k + i < len(first) else 0.0 for i in range(len(joint.channels))]
        k += len(joint.channels)
        order = "".join(c[0].upper() for c in joint.channels if c.endswith("rotation"))
        plan.append((joint, index[joint.name], order, rest))
    out = [hierarchy.rstrip("\n"), "MOTION", f"Frames: {len(frames)}", f"Frame Time: {1 / header.fps:.6f}"]
    for frame in frames:
        values = []
        for joint, q, order, rest in plan:
            euler = quat_to_euler(frame[q * 4 : q * 4 + 4], order) if len(order) == 3 else []
            r = 0
            for c, channel in enumerate(joint.channels):
                if channel.endswith("rotation"):
                    v = euler[r] if r < len(euler) else 0.0
                    r += 1
                else:
                    v = rest[c]
                values.append(f"{0.0 if abs(v) < 5e-7 else v:.6f}")
        out.append(" ".join(values))
    return "\n".join(out) + "\n"

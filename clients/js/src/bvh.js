// BVH from a stream: the header's one-frame skeleton BVH gives the hierarchy and each joint's
// channels; the stream's quaternion frames (w, x, y, z per joint, local) give the rotations,
// written as Euler angles in each joint's channel order (R = R_a R_b R_c for `a b c`, degrees).

const AXES = { X: 0, Y: 1, Z: 2 };

function matrix([w, x, y, z]) {
  const n = Math.hypot(w, x, y, z) || 1;
  [w, x, y, z] = [w / n, x / n, y / n, z / n];
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ];
}

const parity = (i, j) => ((j + 3 - i) % 3 === 1 ? 1 : -1);

/** Degrees in listed order for `order` (such as "ZXY") so that R_a R_b R_c is the rotation. */
export function quatToEuler(q, order) {
  const [a, b, c] = [...order].map((axis) => AXES[axis]);
  const m = matrix(q);
  const s = parity(a, b);
  let angles;
  if (a === c) {
    const k = 3 - a - b;
    const sinB = Math.hypot(m[a][b], m[a][k]);
    const beta = Math.atan2(sinB, m[a][a]);
    angles = sinB > 1e-9
      ? [Math.atan2(m[b][a], -s * m[k][a]), beta, Math.atan2(m[a][b], s * m[a][k])]
      : [Math.atan2(s * m[k][b], m[b][b]), beta, 0];
  } else {
    const cosB = Math.hypot(m[a][a], m[a][b]);
    const beta = Math.atan2(s * m[a][c], cosB);
    angles = cosB > 1e-9
      ? [Math.atan2(-s * m[b][c], m[c][c]), beta, Math.atan2(-s * m[a][b], m[a][a])]
      : [Math.atan2(s * m[c][b], m[b][b]), beta, 0];
  }
  return angles.map((r) => (r * 180) / Math.PI);
}

/**
 * The hierarchy of a BVH text: the text up to MOTION, the joints in file order with their
 * channels (`Xposition`, `Zrotation`, ...) and end sites, and the first frame's values.
 */
export function parseSkeletonBvh(text) {
  const motion = text.search(/^\s*MOTION\s*$/m);
  if (motion < 0) throw new Error('the skeleton BVH has no MOTION section');
  const hierarchy = text.slice(0, motion).replace(/\s+$/, '') + '\n';
  const joints = [];
  const stack = [];
  let pendingName = null;
  let inEndSite = false;
  for (const raw of hierarchy.split('\n')) {
    const words = raw.trim().split(/\s+/);
    if (words[0] === 'ROOT' || words[0] === 'JOINT') pendingName = words.slice(1).join(' ');
    else if (words[0] === 'End') inEndSite = true;
    else if (words[0] === '{') {
      if (inEndSite) stack.push(null);
      else {
        const parent = stack.filter((j) => j !== null).at(-1);
        const joint = { name: pendingName, parent: parent ? parent.index : -1, index: joints.length, offset: null, channels: [], endSite: null };
        joints.push(joint);
        stack.push(joint);
      }
    } else if (words[0] === '}') {
      const top = stack.pop();
      if (top === null) inEndSite = false;
    } else if (words[0] === 'OFFSET') {
      const offset = words.slice(1, 4).map(Number);
      const current = stack.filter((j) => j !== null).at(-1);
      if (inEndSite) current.endSite = offset;
      else current.offset = offset;
    } else if (words[0] === 'CHANNELS') {
      stack.at(-1).channels = words.slice(2);
    }
  }
  const lines = text.slice(motion).split('\n').map((l) => l.trim()).filter(Boolean);
  const firstFrame = (lines[3] ?? '').split(/\s+/).filter(Boolean).map(Number);
  return { hierarchy, joints, firstFrame };
}

function number(v) {
  const r = Math.abs(v) < 5e-7 ? 0 : v;
  return r.toFixed(6);
}

/**
 * A BVH file of the stream: `header` the stream's header message (its `joints` and
 * `skeletonBvh`), `frames` quaternion frames from frame 0. Positions (the root's) stay at the
 * skeleton's rest values, as the stream carries rotations only.
 */
export function toBvh(header, frames) {
  const skeleton = parseSkeletonBvh(header.skeletonBvh);
  const byName = new Map(header.joints.map((j, i) => [j.name, i]));
  const rest = [];
  let k = 0;
  const plan = skeleton.joints.map((joint) => {
    const quatIndex = byName.get(joint.name);
    if (quatIndex === undefined) throw new Error(`joint ${joint.name} of the skeleton BVH is not in the header`);
    const values = joint.channels.map(() => skeleton.firstFrame[k++] ?? 0);
    rest.push(values);
    const order = joint.channels.filter((c) => c.endsWith('rotation')).map((c) => c[0].toUpperCase()).join('');
    return { joint, quatIndex, order };
  });
  const out = [skeleton.hierarchy.replace(/\n$/, ''), 'MOTION', `Frames: ${frames.length}`, `Frame Time: ${(1 / header.fps).toFixed(6)}`];
  for (const frame of frames) {
    const values = [];
    plan.forEach(({ joint, quatIndex, order }, j) => {
      const q = frame.slice(quatIndex * 4, quatIndex * 4 + 4);
      const euler = order.length === 3 ? quatToEuler(q, order) : [];
      let r = 0;
      joint.channels.forEach((channel, c) => {
        values.push(number(channel.endsWith('rotation') ? euler[r++] ?? 0 : rest[j][c]));
      });
    });
    out.push(values.join(' '));
  }
  return out.join('\n') + '\n';
}

//! Left/right mirroring for augmentation: reflection across the sagittal (YZ) plane.
//!
//! With `M = diag(-1, 1, 1)` a rotation `R` becomes `M R M`: its axis `a` goes to `M a` and,
//! as a reflection reverses handedness, its angle changes sign, so the quaternion
//! `(w, x, y, z)` becomes `(w, x, −y, −z)`. Translations become `M t`. Each left joint takes
//! its right partner's mirrored rotation and vice versa. This is exact for a skeleton whose
//! rest pose is symmetric (offsets of partners mirror each other), as BEAT's and ZEGGS' are;
//! [`MirrorMap::asymmetry`] measures how far a skeleton is from that.

use super::rotation::Quat;
use super::skeleton::Skeleton;
use super::{Motion, Pose};

pub fn mirror_rotation(q: Quat) -> Quat {
    Quat::new(q.w, q.x, -q.y, -q.z)
}

pub fn mirror_vector(v: [f64; 3]) -> [f64; 3] {
    [-v[0], v[1], v[2]]
}

/// Each joint's left/right partner (itself for a joint on the midline).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MirrorMap {
    partners: Vec<usize>,
}

impl MirrorMap {
    /// Pairs joints by name: `Left`/`Right` (any case) anywhere, `L`/`R` (or `l`/`r`) as a
    /// prefix before a capital or separator, or as a separated part (`Bip01 L Hand`,
    /// `hand_l`, `hand.L`). A joint pairs only with a joint that exists and is unpaired.
    pub fn new(skeleton: &Skeleton) -> MirrorMap {
        let n = skeleton.joints.len();
        let mut partners: Vec<usize> = (0..n).collect();
        let mut paired = vec![false; n];
        for j in 0..n {
            if paired[j] {
                continue;
            }
            let found = counterparts(&skeleton.joints[j].name)
                .into_iter()
                .filter_map(|name| skeleton.find(&name))
                .find(|&k| k != j && !paired[k]);
            if let Some(k) = found {
                partners[j] = k;
                partners[k] = j;
                paired[j] = true;
                paired[k] = true;
            }
        }
        MirrorMap { partners }
    }

    pub fn partner(&self, joint: usize) -> usize {
        self.partners.get(joint).copied().unwrap_or(joint)
    }

    /// The left/right pairs, each once, lower index first.
    pub fn pairs(&self) -> Vec<(usize, usize)> {
        self.partners
            .iter()
            .enumerate()
            .filter(|(j, k)| j < *k)
            .map(|(j, k)| (j, *k))
            .collect()
    }

    /// The largest distance between a joint's offset and its partner's mirrored offset (0 for
    /// a perfectly symmetric skeleton), in the skeleton's units.
    pub fn asymmetry(&self, skeleton: &Skeleton) -> f64 {
        skeleton
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let other = mirror_vector(skeleton.joints[self.partner(j)].offset);
                (0..3)
                    .map(|k| (joint.offset[k] - other[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max)
    }
}

/// The names a joint's partner might have, most specific first.
fn counterparts(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (a, b) in [
        ("Left", "Right"),
        ("left", "right"),
        ("LEFT", "RIGHT"),
        ("Right", "Left"),
        ("right", "left"),
        ("RIGHT", "LEFT"),
    ] {
        if name.contains(a) {
            out.push(name.replace(a, b));
        }
    }
    // The part after a namespace (`mixamorig:`) keeps its prefix.
    let (namespace, local) = match name.rfind(':') {
        Some(i) => name.split_at(i + 1),
        None => ("", name),
    };
    let swap = |c: char| match c {
        'L' => Some('R'),
        'R' => Some('L'),
        'l' => Some('r'),
        'r' => Some('l'),
        _ => None,
    };
    let is_separator = |c: char| matches!(c, '_' | '.' | '-' | ' ');
    let chars: Vec<char> = local.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        let Some(s) = swap(c) else { continue };
        let before_ok = i == 0 || is_separator(chars[i - 1]);
        let after = chars.get(i + 1).copied();
        let after_ok = match after {
            None => i > 0, // a trailing `_l`, not a one-letter name
            Some(a) => is_separator(a) || (i == 0 && a.is_ascii_uppercase()),
        };
        if before_ok && after_ok {
            let mut swapped = chars.clone();
            swapped[i] = s;
            out.push(format!("{namespace}{}", swapped.iter().collect::<String>()));
        }
    }
    out
}

/// One pose mirrored. Joints with position channels get mirrored translations; the others
/// keep their offsets, as [`Pose`] requires.
pub fn mirror_pose(skeleton: &Skeleton, map: &MirrorMap, pose: &Pose) -> Pose {
    let n = pose.rotations.len().min(pose.translations.len());
    let mut out = pose.clone();
    for j in 0..n {
        let k = map.partner(j);
        if k >= n {
            continue;
        }
        out.rotations[j] = mirror_rotation(pose.rotations[k]);
        if skeleton
            .joints
            .get(j)
            .is_some_and(|joint| joint.has_position())
        {
            out.translations[j] = mirror_vector(pose.translations[k]);
        }
    }
    out
}

pub fn mirror(motion: &Motion) -> Motion {
    let map = MirrorMap::new(&motion.skeleton);
    Motion {
        skeleton: motion.skeleton.clone(),
        fps: motion.fps,
        frames: motion
            .frames
            .iter()
            .map(|p| mirror_pose(&motion.skeleton, &map, p))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::rotation::{Axis, EulerOrder};
    use crate::motion::skeleton::{Channel, Joint};

    fn skeleton(names: &[(&str, [f64; 3])]) -> Skeleton {
        Skeleton {
            joints: names
                .iter()
                .enumerate()
                .map(|(i, (n, offset))| Joint {
                    name: n.to_string(),
                    parent: if i == 0 { None } else { Some(0) },
                    offset: *offset,
                    channels: if i == 0 {
                        vec![
                            Channel::Position(Axis::X),
                            Channel::Position(Axis::Y),
                            Channel::Position(Axis::Z),
                            Channel::Rotation(Axis::Z),
                            Channel::Rotation(Axis::X),
                            Channel::Rotation(Axis::Y),
                        ]
                    } else {
                        vec![Channel::Rotation(Axis::Z)]
                    },
                    end_site: None,
                })
                .collect(),
        }
    }

    fn names(s: &Skeleton, map: &MirrorMap) -> Vec<(String, String)> {
        map.pairs()
            .into_iter()
            .map(|(a, b)| (s.joints[a].name.clone(), s.joints[b].name.clone()))
            .collect()
    }

    #[test]
    fn pairs_by_every_naming_pattern() {
        let z = [0.0; 3];
        let s = skeleton(&[
            ("Hips", z),
            ("LeftArm", z),
            ("RightArm", z),
            ("mixamorig:LeftHand", z),
            ("mixamorig:RightHand", z),
            ("l_shoulder", z),
            ("r_shoulder", z),
            ("Bip01 L Clavicle", z),
            ("Bip01 R Clavicle", z),
            ("hand_l", z),
            ("hand_r", z),
            ("Thigh.L", z),
            ("Thigh.R", z),
            ("lShldr", z),
            ("rShldr", z),
            ("LowerBack", z),
            ("Root", z),
        ]);
        let map = MirrorMap::new(&s);
        let pairs = names(&s, &map);
        assert_eq!(pairs.len(), 7, "{pairs:?}");
        for (a, b) in &pairs {
            assert_eq!(
                a.to_lowercase().replace("left", "right").replace('l', "r"),
                b.to_lowercase().replace('l', "r")
            );
        }
        assert_eq!(map.partner(15), 15);
        assert_eq!(map.partner(16), 16);
        assert_eq!(map.partner(0), 0);
    }

    #[test]
    fn mirrored_rotation_is_m_r_m() {
        let q = Quat::from_euler(EulerOrder::ZXY, [25.0, -40.0, 70.0]);
        let mq = mirror_rotation(q);
        let v = [0.3, -0.7, 1.1];
        // M R M v == R' v
        let lhs = mirror_vector(q.rotate(mirror_vector(v)));
        let rhs = mq.rotate(v);
        for k in 0..3 {
            assert!((lhs[k] - rhs[k]).abs() < 1e-12);
        }
        // A turn to the left about +Y becomes a turn to the right.
        let yaw = mirror_rotation(Quat::about(Axis::Y, 30.0));
        assert!(yaw.angle_between(Quat::about(Axis::Y, -30.0)) < 1e-9);
        // Rotation about X (nodding) is unchanged.
        let nod = Quat::about(Axis::X, 30.0);
        assert_eq!(mirror_rotation(nod), nod);
    }

    #[test]
    fn mirror_swaps_sides_and_twice_is_identity() {
        let s = skeleton(&[
            ("Hips", [0.0, 90.0, 0.0]),
            ("LeftArm", [10.0, 40.0, 0.0]),
            ("RightArm", [-10.0, 40.0, 0.0]),
            ("Head", [0.0, 60.0, 0.0]),
        ]);
        let map = MirrorMap::new(&s);
        assert_eq!(map.asymmetry(&s), 0.0);
        let left = Quat::about(Axis::Z, 80.0);
        let pose = Pose {
            translations: vec![
                [5.0, 91.0, 2.0],
                [10.0, 40.0, 0.0],
                [-10.0, 40.0, 0.0],
                [0.0, 60.0, 0.0],
            ],
            rotations: vec![
                Quat::about(Axis::Y, 20.0),
                left,
                Quat::IDENTITY,
                Quat::about(Axis::X, 5.0),
            ],
        };
        let motion = Motion {
            skeleton: s.clone(),
            fps: 30.0,
            frames: vec![pose.clone()],
        };
        let once = mirror(&motion);
        let m = &once.frames[0];
        assert_eq!(m.translations[0], [-5.0, 91.0, 2.0]);
        assert_eq!(m.translations[1], [10.0, 40.0, 0.0]); // offsets, not swapped
        assert!(m.rotations[2].angle_between(Quat::about(Axis::Z, -80.0)) < 1e-9);
        assert_eq!(m.rotations[1], Quat::IDENTITY);
        assert!(m.rotations[0].angle_between(Quat::about(Axis::Y, -20.0)) < 1e-9);
        let twice = mirror(&once);
        assert_eq!(twice.frames, motion.frames);
    }

    #[test]
    fn asymmetry_is_measured() {
        let s = skeleton(&[
            ("Hips", [0.0, 90.0, 0.0]),
            ("LeftArm", [10.0, 40.0, 0.0]),
            ("RightArm", [-9.0, 40.0, 0.0]),
        ]);
        assert!((MirrorMap::new(&s).asymmetry(&s) - 1.0).abs() < 1e-12);
    }
}

//! The 15 canonical upper-body joints and their resolution in other naming schemes.
//!
//! Names are compared normalised: namespace (`mixamorig:`) and rig prefixes (`Bip01`, `DEF`…)
//! dropped, lower case, separators (`_ - . space`) removed. Several naming schemes are tried
//! whole and the one that finds most joints wins (ties go to the earlier, BEAT first), because
//! the same word means different joints in different rigs: SMPL's and H-Anim's `shoulder` is
//! BEAT's `Arm`, CMU's `Spine` is BEAT's `Spine1`. Overrides name a joint exactly, or declare a
//! joint absent from the rig (held at identity by the features).

use super::skeleton::Skeleton;
use crate::{Error, Result};

/// The canonical joints, in feature order (docs/FORMATS.md).
pub const CANONICAL_JOINTS: [&str; 15] = [
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

/// Per canonical joint, the canonical joint its feature rotation is relative to (`None`: the
/// heading-free root frame).
pub const CANONICAL_PARENTS: [Option<usize>; 15] = [
    None,
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(3),
    Some(7),
    Some(8),
    Some(9),
    Some(3),
    Some(11),
    Some(12),
    Some(13),
];

/// How one canonical joint resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resolved {
    /// The skeleton joint at this index.
    Joint(usize),
    /// Declared absent by an override: the rig has no such joint; its rotation is identity.
    Absent,
    /// Not found.
    Missing,
}

/// The 15 canonical joints resolved in one skeleton.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointMap {
    entries: [Resolved; 15],
    scheme: &'static str,
}

/// One naming scheme, in normalised names. Spine and head aliases are listed per joint; arm
/// aliases once with `<s>` standing for the side word.
struct Scheme {
    name: &'static str,
    center: [&'static [&'static str]; 7],
    arm: [&'static [&'static str]; 4],
}

const SIDE_WORDS: [[&str; 2]; 2] = [["right", "r"], ["left", "l"]];

const SCHEMES: &[Scheme] = &[
    Scheme {
        name: "beat",
        center: [
            &["spine"],
            &["spine1"],
            &["spine2"],
            &["spine3"],
            &["neck"],
            &["neck1"],
            &["head"],
        ],
        arm: [
            &["<s>shoulder", "shoulder<s>"],
            &["<s>arm", "arm<s>"],
            &["<s>forearm", "forearm<s>"],
            &["<s>hand", "hand<s>"],
        ],
    },
    Scheme {
        name: "unreal",
        center: [
            &["spine01"],
            &["spine02"],
            &["spine03"],
            &["spine04"],
            &["neck01", "neck"],
            &["neck02"],
            &["head"],
        ],
        arm: [
            &["clavicle<s>", "<s>clavicle"],
            &["upperarm<s>", "<s>upperarm"],
            &["lowerarm<s>", "<s>lowerarm"],
            &["hand<s>", "<s>hand"],
        ],
    },
    Scheme {
        name: "unity-humanoid",
        center: [
            &["spine"],
            &["chest"],
            &["upperchest"],
            &[],
            &["neck"],
            &[],
            &["head"],
        ],
        arm: [
            &["<s>shoulder", "<s>collar", "<s>clavicle"],
            &["<s>upperarm"],
            &["<s>lowerarm"],
            &["<s>hand"],
        ],
    },
    Scheme {
        name: "biped",
        center: [
            &["spine"],
            &["spine1"],
            &["spine2"],
            &["spine3"],
            &["neck"],
            &["neck1"],
            &["head"],
        ],
        arm: [
            &["<s>clavicle"],
            &["<s>upperarm"],
            &["<s>forearm"],
            &["<s>hand"],
        ],
    },
    Scheme {
        name: "cmu",
        center: [
            &["lowerback"],
            &["spine"],
            &["spine1"],
            &[],
            &["neck"],
            &["neck1"],
            &["head"],
        ],
        arm: [
            &["<s>shoulder", "<s>collar"],
            &["<s>arm", "<s>humerus"],
            &["<s>forearm", "<s>radius"],
            &["<s>hand", "<s>wrist"],
        ],
    },
    Scheme {
        name: "smpl",
        center: [
            &["spine1"],
            &["spine2"],
            &["spine3"],
            &[],
            &["neck"],
            &[],
            &["head"],
        ],
        arm: [
            &["<s>collar"],
            &["<s>shoulder"],
            &["<s>elbow"],
            &["<s>wrist"],
        ],
    },
    Scheme {
        name: "h-anim",
        center: [
            &["vl1", "vt12"],
            &["vt6"],
            &["vt1"],
            &[],
            &["vc4"],
            &["vc1"],
            &["skullbase", "head"],
        ],
        arm: [
            &["<s>sternoclavicular", "<s>clavicle"],
            &["<s>shoulder"],
            &["<s>elbow"],
            &["<s>wrist"],
        ],
    },
    Scheme {
        name: "daz",
        center: [
            &["abdomenlower", "abdomen"],
            &["abdomenupper", "abdomen2"],
            &["chestlower", "chest"],
            &["chestupper"],
            &["necklower", "neck"],
            &["neckupper"],
            &["head"],
        ],
        arm: [
            &["<s>collar"],
            &["<s>shldrbend", "<s>shldr"],
            &["<s>forearmbend", "<s>forearm"],
            &["<s>hand"],
        ],
    },
];

/// Leading name parts that rigs put before the joint name.
const RIG_PREFIXES: &[&str] = &[
    "mixamorig",
    "mixamorig1",
    "bip01",
    "bip001",
    "bip",
    "character",
    "character1",
    "def",
    "drv",
    "jnt",
    "j",
    "b",
    "bn",
];

/// A joint name in the form the alias tables use: `mixamorig:LeftArm` → `leftarm`,
/// `Bip01 R UpperArm` → `rupperarm`, `upperarm_r` → `upperarmr`.
pub fn normalize_name(name: &str) -> String {
    let name = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
    let is_separator = |c: char| matches!(c, '_' | '-' | '.' | ' ' | '|');
    let mut parts: Vec<&str> = name.split(is_separator).filter(|p| !p.is_empty()).collect();
    while parts.len() > 1 && RIG_PREFIXES.contains(&parts[0]) {
        parts.remove(0);
    }
    parts.concat()
}

impl JointMap {
    /// Resolves the canonical joints by name, trying every scheme.
    pub fn resolve(skeleton: &Skeleton) -> JointMap {
        let normalized: Vec<String> = skeleton
            .joints
            .iter()
            .map(|j| normalize_name(&j.name))
            .collect();
        let mut best: Option<JointMap> = None;
        for scheme in SCHEMES {
            let map = resolve_scheme(scheme, skeleton, &normalized);
            if best
                .as_ref()
                .is_none_or(|b| map.found_count() > b.found_count())
            {
                best = Some(map);
            }
        }
        best.unwrap_or(JointMap {
            entries: [Resolved::Missing; 15],
            scheme: "none",
        })
    }

    /// [`resolve`](Self::resolve), then the overrides: canonical name → skeleton joint name
    /// (exact, else normalised), or an empty name for "this rig has no such joint".
    pub fn with_overrides<K, V>(
        skeleton: &Skeleton,
        overrides: impl IntoIterator<Item = (K, V)>,
    ) -> Result<JointMap>
    where
        K: AsRef<str>,
        V: AsRef<str>,
    {
        let mut map = JointMap::resolve(skeleton);
        for (canonical, joint) in overrides {
            let (canonical, joint) = (canonical.as_ref(), joint.as_ref().trim());
            let slot = CANONICAL_JOINTS
                .iter()
                .position(|c| c.eq_ignore_ascii_case(canonical))
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "joint map: `{canonical}` is not a canonical joint (one of {})",
                        CANONICAL_JOINTS.join(", ")
                    ))
                })?;
            map.entries[slot] = if joint.is_empty() {
                Resolved::Absent
            } else {
                let wanted = normalize_name(joint);
                let index = skeleton
                    .find(joint)
                    .or_else(|| {
                        skeleton
                            .joints
                            .iter()
                            .position(|j| normalize_name(&j.name) == wanted)
                    })
                    .ok_or_else(|| {
                        Error::invalid(format!(
                            "joint map: {canonical} → `{joint}`, but the skeleton has no such joint"
                        ))
                    })?;
                Resolved::Joint(index)
            };
            map.scheme = "custom";
        }
        Ok(map)
    }

    /// The scheme that resolved the names (`beat`, `unreal`, …, `custom` after overrides).
    pub fn scheme(&self) -> &'static str {
        self.scheme
    }

    pub fn entries(&self) -> &[Resolved; 15] {
        &self.entries
    }

    /// The skeleton joint of canonical joint `slot` (0..15), if found.
    pub fn index(&self, slot: usize) -> Option<usize> {
        match self.entries.get(slot) {
            Some(Resolved::Joint(i)) => Some(*i),
            _ => None,
        }
    }

    /// Canonical name and skeleton joint name of every joint found.
    pub fn found<'s>(&self, skeleton: &'s Skeleton) -> Vec<(&'static str, &'s str)> {
        (0..15)
            .filter_map(|slot| {
                let joint = skeleton.joints.get(self.index(slot)?)?;
                Some((CANONICAL_JOINTS[slot], joint.name.as_str()))
            })
            .collect()
    }

    /// The canonical joints neither found nor declared absent.
    pub fn missing(&self) -> Vec<&'static str> {
        (0..15)
            .filter(|&slot| self.entries[slot] == Resolved::Missing)
            .map(|slot| CANONICAL_JOINTS[slot])
            .collect()
    }

    /// Joints declared absent by an override.
    pub fn absent(&self) -> Vec<&'static str> {
        (0..15)
            .filter(|&slot| self.entries[slot] == Resolved::Absent)
            .map(|slot| CANONICAL_JOINTS[slot])
            .collect()
    }

    pub fn is_complete(&self) -> bool {
        !self.entries.contains(&Resolved::Missing)
    }

    /// Ok when every canonical joint is found or declared absent and every index fits
    /// `skeleton`; otherwise a [`Error::Mismatch`] naming the missing joints.
    pub fn check(&self, skeleton: &Skeleton) -> Result<()> {
        let missing = self.missing();
        if !missing.is_empty() {
            return Err(Error::mismatch(
                "skeleton",
                format!(
                    "canonical joints not found: {} (give a joint map)",
                    missing.join(", ")
                ),
            ));
        }
        if (0..15).any(|s| self.index(s).is_some_and(|i| i >= skeleton.joints.len())) {
            return Err(Error::mismatch(
                "joint map",
                "made for another skeleton (index out of range)",
            ));
        }
        Ok(())
    }

    fn found_count(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| matches!(e, Resolved::Joint(_)))
            .count()
    }
}

fn resolve_scheme(scheme: &Scheme, skeleton: &Skeleton, normalized: &[String]) -> JointMap {
    let mut entries = [Resolved::Missing; 15];
    let mut used = vec![false; skeleton.joints.len()];
    let mut take = |slot: usize, candidates: &[String]| {
        // An exact canonical name wins over aliases.
        let exact = skeleton.find(CANONICAL_JOINTS[slot]).filter(|i| !used[*i]);
        let alias = || {
            candidates
                .iter()
                .find_map(|c| (0..normalized.len()).find(|&i| normalized[i] == *c && !used[i]))
        };
        let hit = if scheme.name == "beat" {
            exact.or_else(alias)
        } else {
            alias()
        };
        if let Some(i) = hit {
            used[i] = true;
            entries[slot] = Resolved::Joint(i);
        }
    };
    for (slot, aliases) in scheme.center.iter().enumerate() {
        let candidates: Vec<String> = aliases.iter().map(|a| a.to_string()).collect();
        take(slot, &candidates);
    }
    for (side, words) in SIDE_WORDS.iter().enumerate() {
        for (k, patterns) in scheme.arm.iter().enumerate() {
            let candidates: Vec<String> = patterns
                .iter()
                .flat_map(|p| words.iter().map(move |w| p.replace("<s>", w)))
                .collect();
            take(7 + 4 * side + k, &candidates);
        }
    }
    JointMap {
        entries,
        scheme: scheme.name,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::Joint;

    /// A chain-shaped skeleton with these names (the shape does not matter to name resolution).
    fn skeleton(names: &[&str]) -> Skeleton {
        Skeleton {
            joints: names
                .iter()
                .enumerate()
                .map(|(i, n)| Joint {
                    name: n.to_string(),
                    parent: i.checked_sub(1),
                    offset: [0.0; 3],
                    channels: Vec::new(),
                    end_site: None,
                })
                .collect(),
        }
    }

    fn names_of(map: &JointMap, s: &Skeleton) -> Vec<String> {
        (0..15)
            .map(|slot| {
                map.index(slot)
                    .map_or("-".into(), |i| s.joints[i].name.clone())
            })
            .collect()
    }

    #[test]
    fn beat_names_resolve_exactly() {
        let mut names = vec!["Hips"];
        names.extend(CANONICAL_JOINTS);
        names.extend(["RightHandThumb1", "LeftUpLeg", "RightUpLeg"]);
        let s = skeleton(&names);
        let map = JointMap::resolve(&s);
        assert_eq!(map.scheme(), "beat");
        assert!(map.is_complete() && map.check(&s).is_ok());
        assert_eq!(names_of(&map, &s), CANONICAL_JOINTS);
        assert_eq!(map.found(&s).len(), 15);
        assert!(map.missing().is_empty());
    }

    #[test]
    fn mixamo_names_resolve_and_report_missing() {
        let s = skeleton(&[
            "mixamorig:Hips",
            "mixamorig:Spine",
            "mixamorig:Spine1",
            "mixamorig:Spine2",
            "mixamorig:Neck",
            "mixamorig:Head",
            "mixamorig:RightShoulder",
            "mixamorig:RightArm",
            "mixamorig:RightForeArm",
            "mixamorig:RightHand",
            "mixamorig:LeftShoulder",
            "mixamorig:LeftArm",
            "mixamorig:LeftForeArm",
            "mixamorig:LeftHand",
        ]);
        let map = JointMap::resolve(&s);
        assert_eq!(map.missing(), ["Spine3", "Neck1"]);
        assert_eq!(map.found(&s)[0], ("Spine", "mixamorig:Spine"));
        assert_eq!(map.found(&s)[8], ("RightHand", "mixamorig:RightHand"));
        let err = map.check(&s).unwrap_err();
        assert!(err.to_string().contains("Spine3, Neck1"), "{err}");
        let map = JointMap::with_overrides(&s, [("Spine3", ""), ("neck1", "")]).unwrap();
        assert!(map.check(&s).is_ok());
        assert_eq!(map.absent(), ["Spine3", "Neck1"]);
        assert_eq!(map.scheme(), "custom");
    }

    #[test]
    fn unreal_names_resolve() {
        let s = skeleton(&[
            "pelvis",
            "spine_01",
            "spine_02",
            "spine_03",
            "neck_01",
            "head",
            "clavicle_l",
            "upperarm_l",
            "lowerarm_l",
            "hand_l",
            "clavicle_r",
            "upperarm_r",
            "lowerarm_r",
            "hand_r",
        ]);
        let map = JointMap::resolve(&s);
        assert_eq!(map.scheme(), "unreal");
        let n = names_of(&map, &s);
        assert_eq!(
            &n[..7],
            ["spine_01", "spine_02", "spine_03", "-", "neck_01", "-", "head"]
        );
        assert_eq!(
            &n[7..11],
            ["clavicle_r", "upperarm_r", "lowerarm_r", "hand_r"]
        );
        assert_eq!(
            &n[11..],
            ["clavicle_l", "upperarm_l", "lowerarm_l", "hand_l"]
        );
    }

    #[test]
    fn smpl_shoulder_is_the_upper_arm() {
        let s = skeleton(&[
            "pelvis",
            "spine1",
            "spine2",
            "spine3",
            "neck",
            "head",
            "left_collar",
            "left_shoulder",
            "left_elbow",
            "left_wrist",
            "right_collar",
            "right_shoulder",
            "right_elbow",
            "right_wrist",
        ]);
        let map = JointMap::resolve(&s);
        assert_eq!(map.scheme(), "smpl");
        let n = names_of(&map, &s);
        assert_eq!(&n[..3], ["spine1", "spine2", "spine3"]);
        assert_eq!(
            &n[11..],
            ["left_collar", "left_shoulder", "left_elbow", "left_wrist"]
        );
    }

    #[test]
    fn cmu_spine_shifts_by_one() {
        let s = skeleton(&[
            "Hips",
            "LowerBack",
            "Spine",
            "Spine1",
            "Neck",
            "Neck1",
            "Head",
            "LeftShoulder",
            "LeftArm",
            "LeftForeArm",
            "LeftHand",
            "RightShoulder",
            "RightArm",
            "RightForeArm",
            "RightHand",
        ]);
        let map = JointMap::resolve(&s);
        assert_eq!(map.scheme(), "cmu");
        assert_eq!(
            &names_of(&map, &s)[..4],
            ["LowerBack", "Spine", "Spine1", "-"]
        );
    }

    #[test]
    fn l_r_prefixes_biped_and_case() {
        let s = skeleton(&[
            "Bip01 Pelvis",
            "Bip01 Spine",
            "Bip01 Spine1",
            "Bip01 Spine2",
            "Bip01 Spine3",
            "Bip01 Neck",
            "Bip01 Neck1",
            "Bip01 Head",
            "Bip01 L Clavicle",
            "Bip01 L UpperArm",
            "Bip01 L Forearm",
            "Bip01 L Hand",
            "Bip01 R Clavicle",
            "Bip01 R UpperArm",
            "Bip01 R Forearm",
            "Bip01 R Hand",
        ]);
        let map = JointMap::resolve(&s);
        assert!(map.is_complete(), "{:?}", map.missing());
        assert_eq!(map.found(&s)[7], ("RightShoulder", "Bip01 R Clavicle"));
        let s = skeleton(&[
            "SPINE",
            "spine1",
            "Spine_2",
            "spine-3",
            "NECK",
            "neck1",
            "head",
            "r_shoulder",
            "r_arm",
            "r_forearm",
            "r_hand",
            "l_shoulder",
            "l_arm",
            "l_forearm",
            "l_hand",
        ]);
        let map = JointMap::resolve(&s);
        assert!(map.is_complete(), "{:?}", map.missing());
        assert_eq!(map.found(&s)[11], ("LeftShoulder", "l_shoulder"));
    }

    #[test]
    fn overrides_name_joints_and_reject_unknowns() {
        let s = skeleton(&["root", "torso", "chest_a", "chest_b", "chest_c", "neck"]);
        let map =
            JointMap::with_overrides(&s, [("Spine", "torso"), ("Spine1", "CHEST_A")]).unwrap();
        assert_eq!(
            map.found(&s)[..2],
            [("Spine", "torso"), ("Spine1", "chest_a")]
        );
        assert!(JointMap::with_overrides(&s, [("Pelvis", "root")]).is_err());
        assert!(JointMap::with_overrides(&s, [("Spine", "nothing")]).is_err());
    }

    #[test]
    fn normalisation() {
        assert_eq!(normalize_name("mixamorig:LeftArm"), "leftarm");
        assert_eq!(normalize_name("Bip01 R UpperArm"), "rupperarm");
        assert_eq!(normalize_name("upperarm_r"), "upperarmr");
        assert_eq!(normalize_name("DEF-spine.003"), "spine003");
        assert_eq!(normalize_name("j"), "j");
    }
}

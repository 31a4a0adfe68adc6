//! One take read for the database: 60 fps features and velocity (and the mirrored copy's), the
//! audio tokens folded into symbols, the log-mel frames when asked, the words.

use crate::audio_features::{mel_frames, MelConfig};
use crate::corpus::usable::{read_usable, UsableTake};
use crate::corpus::{TakeFiles, Word};
use crate::models::AudioQuantizer;
use crate::motion::{features, mirror, resample, rotational_velocity, Frame, JointMap};
use crate::motion::{Motion, Skeleton};
use crate::{Error, Result};
use std::path::Path;

/// One variant of a take: the original or its mirror image.
pub struct Variant {
    pub mirrored: bool,
    pub motion: Motion,
    /// Unstandardised features.
    pub features: Vec<Frame>,
    /// Raw rotational velocity.
    pub velocity: Vec<Frame>,
}

pub struct Take {
    pub name: String,
    pub variants: Vec<Variant>,
    /// One folded symbol per audio token (shared by both variants).
    pub symbols: Vec<u32>,
    /// The audio's log-mel frames (shared by both variants), when the build adds audio features.
    pub mel: Option<Vec<f32>>,
    pub words: Vec<Word>,
}

/// Reads one take, refusing it (naming its problems) when `corpus check` would find it unusable,
/// as the export does.
pub fn read(
    dir: &Path,
    files: &TakeFiles,
    audio: &AudioQuantizer,
    mel: Option<&MelConfig>,
    with_mirror: bool,
) -> Result<Take> {
    let UsableTake {
        motion,
        samples,
        words,
    } = read_usable(dir, files)?;
    let at60 = resample(&motion, 60.0);
    let mut variants = vec![variant(at60, false)?];
    if with_mirror {
        let m = mirror(&variants[0].motion);
        variants.push(variant(m, true)?);
    }
    let tokens = audio.quantize(&samples)?;
    if tokens.is_empty() {
        return Err(Error::invalid(format!(
            "take {}: audio shorter than one token window",
            files.name
        )));
    }
    let symbols = tokens
        .iter()
        .map(|t| {
            let s = audio.symbol(t)?;
            u32::try_from(s)
                .map_err(|_| Error::mismatch("audio_quantizer", "folded symbols exceed u32"))
        })
        .collect::<Result<Vec<u32>>>()?;
    let mel = mel.map(|config| mel_frames(config, &samples)).transpose()?;
    if mel.as_ref().is_some_and(Vec::is_empty) {
        return Err(Error::invalid(format!(
            "take {}: audio shorter than one log-mel frame",
            files.name
        )));
    }
    Ok(Take {
        name: files.name.clone(),
        variants,
        symbols,
        mel,
        words,
    })
}

fn variant(motion: Motion, mirrored: bool) -> Result<Variant> {
    let map = JointMap::resolve(&motion.skeleton);
    map.check(&motion.skeleton)?;
    let features = features(&motion, &map)?;
    let velocity = rotational_velocity(&features, 60.0);
    Ok(Variant {
        mirrored,
        motion,
        features,
        velocity,
    })
}

/// Same joints (names and parents) in the same order.
pub fn same_skeleton(a: &Skeleton, b: &Skeleton) -> bool {
    a.joints.len() == b.joints.len()
        && a.joints
            .iter()
            .zip(&b.joints)
            .all(|(x, y)| x.name == y.name && x.parent == y.parent)
}

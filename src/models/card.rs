//! Model cards (docs/FORMATS.md, "Model cards"): the JSON schema and loading with validation.
//!
//! [`ModelCard::load`] checks everything that can be checked without ONNX Runtime: the card
//! version, the role, the `.onnx` file beside the card and its sha256, the role's `params`
//! (present, typed and consistent, see [`super::params`]) and the inputs and outputs the role
//! needs (names, dtypes, ranks and fixed axes, see [`super::contract`]). What the ONNX graph
//! itself declares is compared with the card when a session is built ([`super::session`]).

use super::contract;
use super::params::Params;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The `card_version` this code reads.
pub const CARD_VERSION: u64 = 1;

/// What a model is for; each role has its own inputs, outputs and `params`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    AudioQuantizer,
    TextEncoder,
    VqvaeEncoder,
    VqvaeDecoder,
    PhaseEncoder,
    /// The evaluation's motion autoencoder (encoder half) for FGD in feature space; not part of
    /// a model set: serving and `build-db` never need it.
    MotionEncoder,
}

impl Role {
    /// The five roles of the method, which a model set (`ModelSet`, the default layout) needs.
    /// [`Role::MotionEncoder`] is not among them.
    pub const ALL: [Role; 5] = [
        Role::AudioQuantizer,
        Role::TextEncoder,
        Role::VqvaeEncoder,
        Role::VqvaeDecoder,
        Role::PhaseEncoder,
    ];

    /// The name in cards, which is also the default layout's file stem.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::AudioQuantizer => "audio_quantizer",
            Role::TextEncoder => "text_encoder",
            Role::VqvaeEncoder => "vqvae_encoder",
            Role::VqvaeDecoder => "vqvae_decoder",
            Role::PhaseEncoder => "phase_encoder",
            Role::MotionEncoder => "motion_encoder",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Element types a card may name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DType {
    Float32,
    Int64,
}

impl fmt::Display for DType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DType::Float32 => "float32",
            DType::Int64 => "int64",
        })
    }
}

/// One axis of a shape: an integer for a fixed axis, a string for a dynamic one.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Dim {
    Fixed(u64),
    Dynamic(String),
}

impl Dim {
    pub fn fixed(&self) -> Option<u64> {
        match self {
            Dim::Fixed(n) => Some(*n),
            Dim::Dynamic(_) => None,
        }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dim::Fixed(n) => write!(f, "{n}"),
            Dim::Dynamic(s) => write!(f, "\"{s}\""),
        }
    }
}

/// An `inputs` or `outputs` entry.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TensorSpec {
    pub name: String,
    pub dtype: DType,
    pub shape: Vec<Dim>,
}

/// A stored array of the probe: flat row-major `data`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProbeArray {
    pub dtype: DType,
    pub shape: Vec<usize>,
    pub data: Vec<serde_json::Number>,
}

/// The probe: a small input and the output ONNX Runtime gave at export.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Probe {
    pub inputs: BTreeMap<String, ProbeArray>,
    pub outputs: BTreeMap<String, ProbeArray>,
    pub atol: f64,
    pub rtol: f64,
}

/// The card as written in JSON. `params` stays raw here; [`ModelCard::params`] is the typed form.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Card {
    pub card_version: u64,
    pub name: String,
    pub role: Role,
    pub version: String,
    pub file: String,
    pub sha256: String,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    pub params: serde_json::Value,
    #[serde(default)]
    pub training: serde_json::Value,
    pub probe: Probe,
}

impl Card {
    pub fn input(&self, name: &str) -> Option<&TensorSpec> {
        self.inputs.iter().find(|s| s.name == name)
    }

    pub fn output(&self, name: &str) -> Option<&TensorSpec> {
        self.outputs.iter().find(|s| s.name == name)
    }
}

/// A card that passed [`ModelCard::load`], with its typed params and the model's path.
#[derive(Debug, Clone)]
pub struct ModelCard {
    /// The card file.
    pub path: PathBuf,
    /// The `.onnx` file the card describes (its `file`, beside the card).
    pub onnx: PathBuf,
    pub card: Card,
    pub params: Params,
}

impl ModelCard {
    /// Read and validate the card at `path` (see the module documentation).
    pub fn load(path: impl AsRef<Path>) -> Result<ModelCard> {
        let path = path.as_ref();
        let what = label(path);
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, e.line(), format!("not a JSON card: {e}")))?;
        match value
            .get("card_version")
            .and_then(serde_json::Value::as_u64)
        {
            Some(CARD_VERSION) => {}
            Some(v) => {
                return Err(Error::mismatch(
                    what,
                    format!("card_version {v}, this build reads {CARD_VERSION}"),
                ))
            }
            None => return Err(Error::mismatch(what, "card has no integer `card_version`")),
        }
        let card: Card = serde_json::from_value(value)
            .map_err(|e| Error::mismatch(&what, format!("card does not follow FORMATS.md: {e}")))?;
        let params = Params::parse(&what, card.role, &card.params)?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        params.check_files(&what, dir)?;
        contract::check_card(&what, &card, &params)?;

        let onnx = dir.join(&card.file);
        if !onnx.is_file() {
            return Err(Error::NotFound(format!(
                "{what}: model file {} (the card's `file`) does not exist",
                onnx.display()
            )));
        }
        let digest = sha256_file(&onnx)?;
        if !digest.eq_ignore_ascii_case(&card.sha256) {
            return Err(Error::mismatch(
                what,
                format!(
                    "sha256 of {} is {digest}, the card says {}",
                    onnx.display(),
                    card.sha256
                ),
            ));
        }
        Ok(ModelCard {
            path: path.to_path_buf(),
            onnx,
            card,
            params,
        })
    }

    /// The short name used in messages: the card's file stem (`vqvae_encoder`).
    pub fn label(&self) -> String {
        label(&self.path)
    }

    pub fn role(&self) -> Role {
        self.card.role
    }

    /// The directory the card is in (the tokenizer and the model are beside it).
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or_else(|| Path::new("."))
    }
}

pub(crate) fn label(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Lower-case hex sha256 of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut hasher = Sha256::new();
    std::io::copy(
        &mut std::io::BufReader::with_capacity(1 << 16, file),
        &mut hasher,
    )
    .map_err(|e| Error::io(path, e))?;
    Ok(hex::encode(hasher.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dims_and_roles_parse_as_in_formats() {
        let spec: TensorSpec =
            serde_json::from_str(r#"{"name": "w", "dtype": "float32", "shape": [1, "N"]}"#)
                .unwrap();
        assert_eq!(spec.shape, vec![Dim::Fixed(1), Dim::Dynamic("N".into())]);
        let role: Role = serde_json::from_str(r#""vqvae_decoder""#).unwrap();
        assert_eq!(role, Role::VqvaeDecoder);
        assert!(serde_json::from_str::<Role>(r#""vocoder""#).is_err());
        for r in Role::ALL.into_iter().chain([Role::MotionEncoder]) {
            let back: Role = serde_json::from_value(serde_json::json!(r.as_str())).unwrap();
            assert_eq!(back, r);
        }
    }
}

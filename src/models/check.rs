//! `qpgesture models check`: every card in a directory loaded, its probe re-run and compared;
//! for a text encoder also the reference sentences against sentence-transformers' embeddings.

use super::card::{sha256_file, Role};
use super::probe::{run_probe, ProbeReport};
use super::runtime::SessionConfig;
use super::session::Model;
use super::set::missing;
use super::text::{cosine, TextEncoder};
use crate::{Error, ErrorKind, Result};
use std::path::{Path, PathBuf};

/// The text encoder's embeddings must match the stored ones at least this well.
pub const MIN_REFERENCE_COSINE: f64 = 0.9999;

#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceCheck {
    pub sentences: usize,
    /// Lowest cosine over the sentences (1 when there are none).
    pub min_cosine: f64,
    /// The sentence with the lowest cosine.
    pub worst: Option<String>,
}

impl ReferenceCheck {
    pub fn ok(&self) -> bool {
        self.min_cosine > MIN_REFERENCE_COSINE
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The model loaded and its probe ran.
    Checked {
        probe: ProbeReport,
        reference: Option<ReferenceCheck>,
    },
    /// The card or the model was refused, or the probe could not run.
    Refused(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct ModelCheck {
    pub card: PathBuf,
    /// From the card when it could be read.
    pub name: Option<String>,
    pub role: Option<Role>,
    /// sha256 of the model file (first 12 hex digits) when it could be read.
    pub sha256: Option<String>,
    pub outcome: Outcome,
}

impl ModelCheck {
    pub fn ok(&self) -> bool {
        match &self.outcome {
            Outcome::Checked { probe, reference } => {
                probe.ok() && reference.as_ref().is_none_or(ReferenceCheck::ok)
            }
            Outcome::Refused(_) => false,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct DirCheck {
    pub dir: PathBuf,
    pub models: Vec<ModelCheck>,
    /// Files of the default layout that are absent, when the directory holds some of them.
    pub missing: Vec<(Role, Vec<String>)>,
}

impl DirCheck {
    pub fn ok(&self) -> bool {
        self.missing.is_empty() && !self.models.is_empty() && self.models.iter().all(ModelCheck::ok)
    }
}

/// Check every card (a `.json` with a `card_version`) in `dir`, in file-name order. Errors only
/// for an unreadable directory or an ONNX Runtime that cannot be loaded; everything about a
/// single model goes in its [`ModelCheck`].
pub fn check_dir(dir: &Path, config: &SessionConfig) -> Result<DirCheck> {
    if !dir.is_dir() {
        return Err(Error::NotFound(format!(
            "{}: no such models directory",
            dir.display()
        )));
    }
    let mut cards = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in entries {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        if path.extension().is_some_and(|e| e == "json") && is_card(&path) {
            cards.push(path);
        }
    }
    cards.sort();
    let mut models = Vec::new();
    for card in cards {
        models.push(check_model(&card, config)?);
    }
    let absent = missing(dir);
    let missing = if absent.len() == Role::ALL.len() && !models.is_empty() {
        Vec::new() // a directory of other cards, not of the default layout
    } else {
        absent
    };
    Ok(DirCheck {
        dir: dir.to_path_buf(),
        models,
        missing,
    })
}

fn is_card(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v.get("card_version").is_some())
}

/// Check one card. `Err` only when ONNX Runtime itself is unavailable.
pub fn check_model(card: &Path, config: &SessionConfig) -> Result<ModelCheck> {
    let raw: Option<serde_json::Value> = std::fs::read_to_string(card)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let field = |k: &str| {
        raw.as_ref()
            .and_then(|v| v.get(k))
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    let role = field("role").and_then(|r| serde_json::from_value(serde_json::json!(r)).ok());
    let loaded = Model::load(card, config);
    // A loaded card's sha256 is its model file's (the card load verified it): hash only once.
    let sha256 = match &loaded {
        Ok(model) => Some(model.card().card.sha256.to_ascii_lowercase()),
        Err(_) => field("file")
            .and_then(|f| sha256_file(&card.parent().unwrap_or(Path::new(".")).join(f)).ok()),
    }
    .map(|h| h[..12].to_string());
    let outcome = match loaded.and_then(probe_model) {
        Ok(outcome) => outcome,
        Err(e) if e.kind() == ErrorKind::Unavailable => return Err(e),
        Err(e) => Outcome::Refused(e.to_string()),
    };
    Ok(ModelCheck {
        card: card.to_path_buf(),
        name: field("name"),
        role,
        sha256,
        outcome,
    })
}

fn probe_model(model: Model) -> Result<Outcome> {
    let probe = run_probe(&model)?;
    let reference = if model.card().role() == Role::TextEncoder {
        Some(reference_check(&TextEncoder::from_model(model)?)?)
    } else {
        None
    };
    Ok(Outcome::Checked { probe, reference })
}

/// Embed the card's reference sentences and compare with the stored embeddings.
pub fn reference_check(text: &TextEncoder) -> Result<ReferenceCheck> {
    let r = &text.params().reference;
    let sentences: Vec<&str> = r.sentences.iter().map(String::as_str).collect();
    let got = text.embed(&sentences)?;
    let mut min_cosine = 1.0f64;
    let mut worst = None;
    for ((g, w), s) in got.iter().zip(&r.embeddings).zip(&r.sentences) {
        let c = cosine(g, w);
        let c = if c.is_nan() { f64::NEG_INFINITY } else { c };
        if worst.is_none() || c < min_cosine {
            min_cosine = c;
            worst = Some(s.clone());
        }
    }
    Ok(ReferenceCheck {
        sentences: sentences.len(),
        min_cosine,
        worst,
    })
}

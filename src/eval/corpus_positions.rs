//! `qpgesture corpus positions`: the eval positions of every take of a corpus in one
//! safetensors file (docs/FORMATS.md, "Positions file"), from which the motion autoencoder of
//! FGD-feature is trained.
//!
//! Takes are found and refused as `corpus export` does (a take `corpus check` calls unusable
//! stops the run, naming it). Tensor `positions/<take>`: float32 `[T, 15, 3]`, the take's
//! [`super::positions`] at the requested rate. Header metadata: `format`, `fps`, `units`,
//! `joints` (JSON list), `takes` (JSON list of `{name, frames, source_fps}`) and
//! `corpus_sha256` (as the export's).

use super::positions::{in_file, positions};
use crate::corpus::check::progress;
use crate::corpus::export::corpus_sha256;
use crate::corpus::export::tensors::{write, Tensor};
use crate::corpus::usable::{discover_usable, read_usable};
use crate::motion::CANONICAL_JOINTS;
use crate::{Error, Result};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The `format` metadata value.
pub const FORMAT: &str = "qpgesture-positions/1";

#[derive(Debug, Clone, Serialize)]
struct TakeMeta {
    name: String,
    frames: usize,
    source_fps: f64,
}

/// What a positions export wrote.
#[derive(Debug, Clone, Serialize)]
pub struct PositionsSummary {
    pub out: PathBuf,
    pub takes: usize,
    pub frames: usize,
    pub fps: f64,
}

impl fmt::Display for PositionsSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {}: {} takes, {} frames ({:.1} min at {} fps) of 15 joint positions in cm",
            self.out.display(),
            self.takes,
            self.frames,
            self.frames as f64 / self.fps / 60.0,
            self.fps
        )
    }
}

/// Writes the positions of the corpus in `dir` at `fps` to `out`.
pub fn export_positions(dir: &Path, out: &Path, fps: f64) -> Result<PositionsSummary> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::invalid(format!(
            "--fps {fps} is not a positive number"
        )));
    }
    let takes = discover_usable(dir)?;
    let bar = progress(takes.len(), "positions");
    let mut tensors = Vec::new();
    let mut metas = Vec::new();
    let mut frames = 0;
    for files in &takes {
        bar.set_message(files.name.clone());
        let take = read_usable(dir, files)?;
        let m = positions(&take.motion, fps).map_err(|e| in_file(e, &files.bvh))?;
        let data = m.flat_f32();
        frames += m.len();
        metas.push(TakeMeta {
            name: files.name.clone(),
            frames: m.len(),
            source_fps: take.motion.fps,
        });
        tensors.push(Tensor::f32(vec![m.len(), 15, 3], data)?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let metadata = HashMap::from([
        ("format".to_string(), FORMAT.to_string()),
        ("fps".to_string(), format!("{fps}")),
        ("units".to_string(), "cm".to_string()),
        ("joints".to_string(), to_json(&CANONICAL_JOINTS)?),
        ("takes".to_string(), to_json(&metas)?),
        ("corpus_sha256".to_string(), corpus_sha256(&takes)?),
    ]);
    let names: Vec<String> = metas
        .iter()
        .map(|m| format!("positions/{}", m.name))
        .collect();
    let named: Vec<(&str, Tensor)> = names.iter().map(String::as_str).zip(tensors).collect();
    write(out, &named, metadata)?;
    Ok(PositionsSummary {
        out: out.to_path_buf(),
        takes: metas.len(),
        frames,
        fps,
    })
}

fn to_json(value: &impl Serialize) -> Result<String> {
    serde_json::to_string(value).map_err(|e| Error::Internal(format!("metadata: {e}")))
}

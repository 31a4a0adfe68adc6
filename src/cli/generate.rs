//! `qpgesture generate`: a WAV (and its words) to a BVH, over a database.

use super::controls::ControlArgs;
use crate::corpus::{read_wav, read_words};
use crate::database::{default, Database};
use crate::engine::{self, OfflineConfig, Speech, StepJson};
use crate::matching::matcher::Modality;
use crate::models::{default_dir, ModelSet, SessionConfig};
use crate::motion::{bvh, JointMap};
use crate::retarget::{OutputKind, Rigs, TargetMotion};
use crate::{Error, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// The speech: a WAV file (any rate, channels mixed down).
    #[arg(long)]
    pub audio: PathBuf,
    /// Its words: a TextGrid, a TSV (start, end, word) or a JSON transcript. Without it, steps
    /// match on audio only.
    #[arg(long)]
    pub words: Option<PathBuf>,
    /// The motion database [default: the default database, models/default/synthetic.qpgdb, or
    /// QPGESTURE_DB].
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// The models the database was built with [default: models/default, or QPGESTURE_MODELS].
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The file to write, at 60 fps, as long as the audio: `.bvh`, `.glb` (a binary glTF with
    /// the skeleton and its animation) or `.npz` (SMPL-X poses, AMASS-style; with
    /// `--target smplx`), on the target's skeleton.
    #[arg(long)]
    pub out: PathBuf,
    /// The rig to retarget to: database (its own skeleton), vrm, mixamo, ue5, smplx, or a
    /// `--rig` name.
    #[arg(long, env = "QPGESTURE_TARGET", default_value = crate::retarget::DATABASE_TARGET)]
    pub target: String,
    /// A custom rig, `NAME=FILE` (as `serve --rig`); repeatable (environment: comma-separated).
    #[arg(long = "rig", env = "QPGESTURE_RIGS", value_delimiter = ',')]
    pub rigs: Vec<String>,
    /// Also write per step the codes, the winning modality and the ranks and distances.
    #[arg(long)]
    pub codes: Option<PathBuf>,
    #[command(flatten)]
    pub controls: ControlArgs,
    /// Codes of look-ahead the decoder waits for before a step's frames are final.
    #[arg(long, default_value_t = engine::DEFAULT_LOOKAHEAD_CODES)]
    pub lookahead_codes: usize,
    /// Threads inside each model session.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Embed sentences as a server with `--text-batch` above 0 does (batch-invariant: padded
    /// to 8 tokens, a lone sentence as a batch of two), to reproduce its codes exactly.
    #[arg(long)]
    pub batch_invariant_text: bool,
}

#[derive(Serialize)]
struct CodesFile<'a> {
    audio: String,
    words: Option<String>,
    database: String,
    seed: u64,
    fps: f64,
    frames: usize,
    seconds: f64,
    winners: &'a BTreeMap<&'static str, usize>,
    steps: Vec<StepJson>,
}

pub fn run(args: GenerateArgs) -> Result<ExitCode> {
    let started = Instant::now();
    let db_path = args.db.clone().unwrap_or_else(default::default_path);
    if !db_path.exists() {
        return Err(Error::NotFound(match &args.db {
            Some(p) => format!("{}: no such database", p.display()),
            None => format!(
                "no default database at {} (made by {})",
                db_path.display(),
                default::PRODUCER
            ),
        }));
    }
    let db = Database::open(&db_path)?;
    let config = SessionConfig {
        intra_threads: args.threads.max(1),
        ..SessionConfig::default()
    };
    let mut models = ModelSet::load(args.models.clone().unwrap_or_else(default_dir), &config)?;
    if args.batch_invariant_text {
        models.text = models.text.batch_invariant();
    }
    let kind = OutputKind::of(&args.out)?;
    let mut rigs = Rigs::builtin()?;
    rigs.register_all(&args.rigs)?;
    let rig = rigs.get(&args.target)?;
    let (samples, info) = read_wav(&args.audio)?;
    let words = match &args.words {
        Some(path) => read_words(path)?,
        None => Vec::new(),
    };
    let speech = Speech {
        samples,
        seconds: info.duration(),
        words,
    };
    let offline = OfflineConfig {
        controls: args.controls.to_controls(&db)?,
        lookahead_codes: args.lookahead_codes,
        chunk_samples: None,
    };
    let loaded = started.elapsed().as_secs_f64();
    let generation = engine::generate(&db, &models, &speech, &offline)?;
    let motion = engine::motion_of(&db, &generation.frames)?;
    match (&rig, kind) {
        // The database's own skeleton as a BVH: exactly as without targets.
        (None, OutputKind::Bvh) => write_with_dirs(&args.out, |p| bvh::write(&motion, p))?,
        _ => {
            let map = JointMap::resolve(&motion.skeleton);
            let take = TargetMotion::new(&motion, &map, rig.clone())?;
            write_with_dirs(&args.out, |p| take.write(p).map(|_| ()))?;
        }
    }

    let mut winners: BTreeMap<&'static str, usize> = BTreeMap::new();
    for s in &generation.steps {
        *winners.entry(s.choice.winner.as_str()).or_default() += 1;
    }
    if let Some(path) = &args.codes {
        let file = CodesFile {
            audio: args.audio.display().to_string(),
            words: args.words.as_ref().map(|p| p.display().to_string()),
            database: db_path.display().to_string(),
            seed: offline.controls.seed,
            fps: motion.fps,
            frames: motion.frames.len(),
            seconds: speech.seconds,
            winners: &winners,
            steps: generation.steps.iter().map(StepJson::from).collect(),
        };
        let json = serde_json::to_string_pretty(&file)
            .map_err(|e| Error::Internal(format!("codes JSON: {e}")))?;
        write_with_dirs(path, |p| {
            std::fs::write(p, &json).map_err(|e| Error::io(p, e))
        })?;
    }
    let summary: Vec<String> = winners.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!(
        "wrote {}{}: {} frames ({:.2} s at {} fps), {} steps (won by: {}); loaded in {:.1} s, generated in {:.1} s",
        args.out.display(),
        rig.as_ref().map_or_else(String::new, |r| format!(" (on {})", r.name)),
        motion.frames.len(),
        motion.frames.len() as f64 / motion.fps,
        motion.fps,
        generation.steps.len(),
        summary.join(", "),
        loaded,
        started.elapsed().as_secs_f64() - loaded,
    );
    if generation
        .steps
        .iter()
        .all(|s| s.choice.winner == Modality::Random)
    {
        println!("(mismatched baseline: every step is a random database segment)");
    }
    Ok(ExitCode::SUCCESS)
}

/// Creates the parent directory of `path`, then writes it.
fn write_with_dirs(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    write(path)
}

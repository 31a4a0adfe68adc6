//! `qpgesture models check [DIR]`: load each model of a directory and re-run the probe of its card.

use crate::engine;
use crate::models::check::{check_dir, DirCheck, ModelCheck, Outcome};
use crate::models::set::producer;
use crate::models::{default_dir, GraphOptimization, SessionConfig, VqvaeDecoder, VqvaeEncoder};
use crate::motion::bvh;
use crate::Error;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ModelsArgs {
    #[command(subcommand)]
    pub command: ModelsCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum ModelsCommand {
    /// Load every model card in DIR, run the probe input stored in it and compare with the probe
    /// output stored at export; exits non-zero when any model fails.
    Check {
        /// Models directory (default: QPGESTURE_MODELS, else the repository's models/default).
        dir: Option<PathBuf>,
        /// ONNX Runtime threads inside an operator.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Encode BVH takes with the gesture VQ-VAE and decode their codes back (chunk by chunk, as
    /// a stream is decoded): the motion every generated take is made of, at its most faithful.
    /// Compare the output with the input with `qpgesture eval`.
    Reconstruct(ReconstructArgs),
}

#[derive(Debug, clap::Args)]
pub struct ReconstructArgs {
    /// The BVH takes (any rate; resampled to 60 fps).
    #[arg(required = true)]
    pub takes: Vec<PathBuf>,
    /// The folder to write `NAME.bvh` (60 fps, the take's skeleton) and `NAME.codes.json`
    /// (`{"take", "codes"}`: the take's code ids, not `generate`'s per-step file) into.
    #[arg(long)]
    pub out: PathBuf,
    /// Models directory (default: QPGESTURE_MODELS, else the repository's models/default).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Codes of look-ahead the decoder waits for, as in `generate`.
    #[arg(long, default_value_t = crate::engine::DEFAULT_LOOKAHEAD_CODES)]
    pub lookahead_codes: usize,
}

pub fn run(args: ModelsArgs) -> crate::Result<ExitCode> {
    match args.command {
        ModelsCommand::Check { dir, threads } => {
            let dir = dir.unwrap_or_else(default_dir);
            let config = SessionConfig {
                intra_threads: threads,
                optimization: GraphOptimization::All,
                replicas: 1,
            };
            let report = check_dir(&dir, &config)?;
            print!("{}", render(&report));
            Ok(if report.ok() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        ModelsCommand::Reconstruct(args) => reconstruct(args),
    }
}

fn reconstruct(args: ReconstructArgs) -> crate::Result<ExitCode> {
    let dir = args.models.unwrap_or_else(default_dir);
    let config = SessionConfig::default();
    let encoder = VqvaeEncoder::load(dir.join("vqvae_encoder.json"), &config)?;
    let decoder = VqvaeDecoder::load(dir.join("vqvae_decoder.json"), &config)?;
    let mut named = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for take in &args.takes {
        let name = take
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .ok_or_else(|| Error::invalid(format!("{}: not a file name", take.display())))?;
        if !seen.insert(name.clone()) {
            return Err(Error::invalid(format!(
                "{}: a second take named {name} (the outputs are named after the takes)",
                take.display()
            )));
        }
        named.push((take, name));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    for (take, name) in named {
        let (motion, _) = bvh::read(take)?;
        let r = engine::reconstruct(&encoder, &decoder, &motion, args.lookahead_codes)
            .map_err(|e| e.context(take.display()))?;
        let bvh_path = args.out.join(format!("{name}.bvh"));
        bvh::write(&r.motion, &bvh_path)?;
        let codes_path = args.out.join(format!("{name}.codes.json"));
        let json = serde_json::json!({ "take": take.display().to_string(), "codes": r.codes });
        std::fs::write(&codes_path, json.to_string()).map_err(|e| Error::io(&codes_path, e))?;
        println!(
            "wrote {}: {} frames, {} codes ({} distinct)",
            bvh_path.display(),
            r.motion.frames.len(),
            r.codes.len(),
            r.codes
                .iter()
                .collect::<std::collections::BTreeSet<_>>()
                .len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The report as printed: one line per model, then what is missing, then a verdict.
pub fn render(report: &DirCheck) -> String {
    let mut out = format!("models in {}\n", report.dir.display());
    for m in &report.models {
        out.push_str(&line(m));
        out.push('\n');
    }
    for (role, files) in &report.missing {
        out.push_str(&format!(
            "  missing  {role}: {} (made by {})\n",
            files.join(", "),
            producer(*role)
        ));
    }
    let failed = report.models.iter().filter(|m| !m.ok()).count();
    out.push_str(&if report.models.is_empty() {
        "FAIL: no model cards found\n".to_string()
    } else if report.ok() {
        format!("ok: {} models\n", report.models.len())
    } else {
        let mut why = Vec::new();
        if failed > 0 {
            why.push(format!("{failed} of {} models failed", report.models.len()));
        }
        if !report.missing.is_empty() {
            why.push(format!("{} missing", report.missing.len()));
        }
        format!("FAIL: {}\n", why.join(", "))
    });
    out
}

fn line(m: &ModelCheck) -> String {
    let file = m
        .card
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let head = format!(
        "  {:<5} {file:<22} {:<24} {:<16} sha256 {:<12}",
        if m.ok() { "ok" } else { "FAIL" },
        m.name.as_deref().unwrap_or("?"),
        m.role.map(|r| r.as_str()).unwrap_or("?"),
        m.sha256.as_deref().unwrap_or("?"),
    );
    let tail = match &m.outcome {
        Outcome::Refused(e) => format!("refused: {e}"),
        Outcome::Checked { probe, reference } => {
            let e = probe.max_abs_error();
            let mut s = if e == 0.0 {
                "probe exact".to_string()
            } else {
                format!("probe max |error| {e:.1e}")
            };
            for o in probe.outputs.iter().filter(|o| !o.ok) {
                s.push_str(&format!(
                    "; `{}`: {}",
                    o.name,
                    o.problem.as_deref().unwrap_or("differs")
                ));
            }
            if let Some(r) = reference {
                s.push_str(&format!(
                    "; {} reference sentences, min cosine {:.6}",
                    r.sentences, r.min_cosine
                ));
                if !r.ok() {
                    s.push_str(&format!(
                        " (needs > {}; worst: {:?})",
                        crate::models::check::MIN_REFERENCE_COSINE,
                        r.worst.as_deref().unwrap_or("")
                    ));
                }
            }
            s
        }
    };
    format!("{head}  {tail}")
}

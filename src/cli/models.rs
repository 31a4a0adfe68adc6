//! `qpgesture models check [DIR]`: load each model of a directory and re-run the probe of its card.

use crate::models::check::{check_dir, DirCheck, ModelCheck, Outcome};
use crate::models::set::producer;
use crate::models::{default_dir, GraphOptimization, SessionConfig};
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
    }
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

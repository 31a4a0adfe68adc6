//! `qpgesture corpus check DIR [--json]`, `qpgesture corpus export DIR --out FILE
//! [--no-mirror]` and `qpgesture corpus positions DIR --out FILE [--fps 30]`.

use crate::corpus::check::{check, CorpusReport, TakeReport};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CorpusArgs {
    #[command(subcommand)]
    command: CorpusCommand,
}

#[derive(Debug, clap::Subcommand)]
enum CorpusCommand {
    /// Report per take the motion, audio and word durations, the source fps, the canonical
    /// joints found or missing and every problem. Exits 2 when a take is unusable.
    Check {
        /// The corpus folder: NAME.bvh + NAME.wav [+ NAME.TextGrid | NAME.tsv | NAME.json].
        dir: PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write the training tensors (docs/FORMATS.md) of a corpus to one safetensors file.
    Export {
        /// The corpus folder.
        dir: PathBuf,
        /// The safetensors file to write.
        #[arg(long)]
        out: PathBuf,
        /// Leave out the left/right mirrored copies of the takes.
        #[arg(long)]
        no_mirror: bool,
    },
    /// Write the eval positions (15 canonical joints, cm, root-relative, heading-free) of every
    /// take to one safetensors file (docs/FORMATS.md, "Positions file"), for training the
    /// motion encoder of `qpgesture eval`.
    Positions {
        /// The corpus folder.
        dir: PathBuf,
        /// The safetensors file to write.
        #[arg(long)]
        out: PathBuf,
        /// The rate of the positions.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
    },
}

pub fn run(args: CorpusArgs) -> crate::Result<ExitCode> {
    match args.command {
        CorpusCommand::Check { dir, json } => {
            let report = check(&dir)?;
            if json {
                let text = serde_json::to_string_pretty(&report)
                    .map_err(|e| crate::Error::Internal(format!("report to JSON: {e}")))?;
                emit(&(text + "\n"))?;
            } else {
                emit(&render(&report))?;
            }
            Ok(if report.usable {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(2)
            })
        }
        CorpusCommand::Export {
            dir,
            out,
            no_mirror,
        } => {
            let options = crate::corpus::export::ExportOptions { mirror: !no_mirror };
            let summary = crate::corpus::export::export(&dir, &out, &options)?;
            emit(&format!("{summary}\n"))?;
            Ok(ExitCode::SUCCESS)
        }
        CorpusCommand::Positions { dir, out, fps } => {
            let summary = crate::eval::corpus_positions::export_positions(&dir, &out, fps)?;
            emit(&format!("{summary}\n"))?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Writes to stdout; a closed pipe (`… | head`) is not an error.
pub(super) fn emit(text: &str) -> crate::Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(crate::Error::io("stdout", e)),
        _ => Ok(()),
    }
}

/// The human-readable report.
fn render(report: &CorpusReport) -> String {
    let mut s = String::new();
    for take in &report.takes {
        render_take(&mut s, take);
    }
    for p in &report.problems {
        let _ = writeln!(s, "{p}");
    }
    let unusable = report.takes.len() - report.usable_takes();
    let _ = writeln!(
        s,
        "summary: {} takes, {} usable, {unusable} unusable, {} warnings: corpus {}",
        report.takes.len(),
        report.usable_takes(),
        report.warnings(),
        if report.usable {
            "usable"
        } else {
            "NOT usable"
        }
    );
    s
}

fn render_take(s: &mut String, take: &TakeReport) {
    let state = if take.usable { "usable" } else { "UNUSABLE" };
    let _ = writeln!(s, "{}: {state}", take.name);
    let file = |p: &PathBuf| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    match &take.motion {
        Some(m) => {
            let _ = writeln!(
                s,
                "  motion  {:.2} s, {} frames at {} fps ({})",
                m.duration,
                m.frames,
                m.source_fps,
                file(&m.file)
            );
            let n = m.joints_found.len() + m.joints_missing.len();
            let _ = write!(
                s,
                "  joints  {}/{n} canonical joints found",
                m.joints_found.len()
            );
            if !m.joints_missing.is_empty() {
                let _ = write!(s, "; missing: {}", m.joints_missing.join(", "));
            }
            s.push('\n');
        }
        None => s.push_str("  motion  unreadable\n"),
    }
    match &take.audio {
        Some(a) => {
            let channels = if a.channels == 1 {
                "channel"
            } else {
                "channels"
            };
            let _ = writeln!(
                s,
                "  audio   {:.2} s, {} Hz, {} {channels}, {} ({})",
                a.duration,
                a.sample_rate,
                a.channels,
                a.encoding,
                file(&a.file)
            );
        }
        None => s.push_str("  audio   unreadable\n"),
    }
    match &take.words {
        Some(w) => {
            let _ = writeln!(
                s,
                "  words   {:.2} s (last word end), {} words ({})",
                w.duration,
                w.count,
                file(&w.file)
            );
        }
        None => s.push_str("  words   none\n"),
    }
    for p in &take.problems {
        let _ = writeln!(s, "  {p}");
    }
}

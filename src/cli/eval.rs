//! `qpgesture eval --natural A.bvh... --generated B.bvh... [--fps 60] [--encoder F]
//! [--step-seconds S] [--json OUT] [--plots DIR]`: the motion metrics of `crate::eval`.
//!
//! With `--audio W.wav...` (one per generated file, in order) and, for the synthetic speaker,
//! `--rules R.rules.json...` and `--codes C.json... --db DB --corpus DIR`, the speech metrics of
//! `crate::eval::speech` go into the report's `speech` part: per generated file and pooled, and
//! for the natural files too when there are as many of them as audio files (the same speech).

use crate::eval::plots::write_plot_data;
use crate::eval::render::render;
use crate::eval::smoothness::STEP_SECONDS;
use crate::eval::speech::pooled::{pool, SpeechSet};
use crate::eval::speech::{self, SpeechInputs};
use crate::eval::{evaluate, EvalOptions, EvalReport};
use crate::eval::{gesture_speed, EvalMotion};
use crate::models::default_dir;
use crate::{Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Natural (reference) BVH files; pooled for the distribution metrics.
    #[arg(long, num_args = 1.., required = true)]
    pub natural: Vec<PathBuf>,
    /// Generated BVH files; pooled for the distribution metrics.
    #[arg(long, num_args = 1.., required = true)]
    pub generated: Vec<PathBuf>,
    /// The evaluation rate: every file is resampled to it (FGD-feature uses the encoder's).
    #[arg(long, default_value_t = 60.0)]
    pub fps: f64,
    /// The motion encoder for FGD-feature: `X.onnx` with its card `X.json` beside it (or the
    /// card) [default: models/default/motion_encoder.onnx]. Missing: FGD-feature is skipped.
    #[arg(long)]
    pub encoder: Option<PathBuf>,
    /// Step length (seconds) of the join-smoothness grid, steps from frame 0.
    #[arg(long, default_value_t = STEP_SECONDS)]
    pub step_seconds: f64,
    /// The WAV each generated file was made for, in the order of --generated (beat alignment).
    #[arg(long, num_args = 1..)]
    pub audio: Vec<PathBuf>,
    /// The synthetic speaker's NAME.rules.json of each generated file's speech, in order (audio
    /// appropriateness; with --codes, --db and --corpus also text appropriateness).
    #[arg(long, num_args = 1..)]
    pub rules: Vec<PathBuf>,
    /// The codes JSON (`generate --codes`) of each generated file, in order.
    #[arg(long, num_args = 1..)]
    pub codes: Vec<PathBuf>,
    /// The database the codes index.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// The folder of the database's source takes (their NAME.rules.json).
    #[arg(long)]
    pub corpus: Option<PathBuf>,
    /// Write every number as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the data for plots (speed histograms, CSV and JSON) into this folder.
    #[arg(long)]
    pub plots: Option<PathBuf>,
}

pub fn run(args: EvalArgs) -> Result<ExitCode> {
    let options = EvalOptions {
        fps: args.fps,
        encoder: Some(
            args.encoder
                .clone()
                .unwrap_or_else(|| default_dir().join("motion_encoder.onnx")),
        ),
        step_seconds: args.step_seconds,
    };
    let mut report: EvalReport = evaluate(&args.natural, &args.generated, &options)?;
    let speech = speech_metrics(&args, &report)?;
    if let Some(s) = &speech {
        report.speech = Some(
            serde_json::to_value(s)
                .map_err(|e| Error::Internal(format!("speech metrics to JSON: {e}")))?,
        );
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Error::Internal(format!("report to JSON: {e}")))?;
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        std::fs::write(path, text + "\n").map_err(|e| Error::io(path, e))?;
    }
    if let Some(dir) = &args.plots {
        write_plot_data(
            dir,
            &report.speed_histograms.natural,
            &report.speed_histograms.generated,
        )?;
    }
    let mut text = render(&report);
    if let Some(s) = &speech {
        text += &s.describe();
    }
    super::corpus::emit(&text)?;
    Ok(ExitCode::SUCCESS)
}

#[derive(Debug, serde::Serialize)]
struct Speech {
    generated: SpeechSet,
    #[serde(skip_serializing_if = "Option::is_none")]
    natural: Option<SpeechSet>,
}

impl Speech {
    fn describe(&self) -> String {
        let mut s = String::from("\nSpeech metrics, per generated file:\n");
        for (i, f) in self.generated.files.iter().enumerate() {
            s += &format!("file {}:\n{}", i + 1, f.describe());
        }
        s += "\nSpeech metrics, pooled:\n";
        if let Some(n) = &self.natural {
            s += &n.describe_pooled("natural");
        }
        s += &self.generated.describe_pooled("generated");
        s
    }
}

/// The speech metrics when any speech input is given; each list must have one entry per
/// generated file.
fn speech_metrics(args: &EvalArgs, report: &EvalReport) -> Result<Option<Speech>> {
    let generated = &report.motions.generated;
    if args.audio.is_empty() && args.rules.is_empty() && args.codes.is_empty() {
        if args.db.is_some() || args.corpus.is_some() {
            return Err(Error::invalid(
                "--db and --corpus are for text appropriateness, which also needs --rules and --codes",
            ));
        }
        return Ok(None);
    }
    for (flag, list) in [
        ("--audio", &args.audio),
        ("--rules", &args.rules),
        ("--codes", &args.codes),
    ] {
        if !list.is_empty() && list.len() != generated.len() {
            return Err(Error::invalid(format!(
                "{flag} gives {} files for {} generated files: one per generated file, in order",
                list.len(),
                generated.len()
            )));
        }
    }
    let side = |motions: &[EvalMotion], codes: bool| -> Result<SpeechSet> {
        let files = motions
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let speed = gesture_speed(m);
                speech::evaluate(&SpeechInputs {
                    speed: &speed,
                    fps: m.fps,
                    audio: args.audio.get(i).map(PathBuf::as_path),
                    rules: args.rules.get(i).map(PathBuf::as_path),
                    codes: if codes {
                        args.codes.get(i).map(PathBuf::as_path)
                    } else {
                        None
                    },
                    database: if codes { args.db.as_deref() } else { None },
                    corpus: if codes { args.corpus.as_deref() } else { None },
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(pool(files))
    };
    let natural = &report.motions.natural;
    let paired = natural.len() == generated.len();
    Ok(Some(Speech {
        generated: side(generated, true)?,
        natural: if paired {
            Some(side(natural, false)?)
        } else {
            None
        },
    }))
}

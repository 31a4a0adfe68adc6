//! `qpgesture eval --natural A.bvh... --generated B.bvh... [--fps 60] [--encoder F]
//! [--step-seconds S] [--json OUT] [--plots DIR]`: the motion metrics of `crate::eval`.
//!
//! Speech-dependent metrics (`--audio`, `--rules`, `--codes`, …) are wired in by their own
//! module (`crate::eval::speech`) into [`EvalReport::speech`] between `evaluate` and output:
//! see `run`.

use crate::eval::plots::write_plot_data;
use crate::eval::render::render;
use crate::eval::smoothness::STEP_SECONDS;
use crate::eval::{evaluate, EvalOptions, EvalReport};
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
    let report: EvalReport = evaluate(&args.natural, &args.generated, &options)?;
    // The speech metrics go here: `report.speech = Some(...)` from the generated files'
    // `report.motions.generated` (`crate::eval::gesture_speed`) and the audio/rules/codes.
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
    super::corpus::emit(&render(&report))?;
    Ok(ExitCode::SUCCESS)
}

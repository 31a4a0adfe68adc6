//! `qpgesture synth-corpus`: a thin adapter over [`crate::corpus::synth`].

use crate::corpus::synth::{self, SynthOptions};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Output directory (created; must be empty or hold an earlier synthetic corpus).
    #[arg(long)]
    pub out: PathBuf,
    /// Total speech-and-motion minutes, split into equal takes.
    #[arg(long, default_value_t = 20.0)]
    pub minutes: f64,
    /// Seed: the same seed gives byte-identical files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of takes (default: one per `--take-seconds`).
    #[arg(long, conflicts_with = "take_seconds")]
    pub takes: Option<usize>,
    /// Take length in seconds [default: 60].
    #[arg(long)]
    pub take_seconds: Option<f64>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
}

pub fn run(args: SynthArgs) -> crate::Result<ExitCode> {
    let opts = SynthOptions {
        out: args.out,
        minutes: args.minutes,
        seed: args.seed,
        takes: args.takes,
        take_seconds: args.take_seconds,
        jobs: args.jobs,
    };
    let bar = ProgressBar::new(0);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} takes {elapsed} ({eta} left)")
    {
        bar.set_style(style);
    }
    let manifest = synth::generate(&opts, &bar)?;
    bar.finish_and_clear();
    let beats: usize = manifest.takes.iter().map(|t| t.beats).sum();
    let keywords: usize = manifest.takes.iter().map(|t| t.keywords).sum();
    let skipped: usize = manifest.takes.iter().map(|t| t.skipped_keywords).sum();
    println!(
        "{}: {} takes, {:.1} min, {beats} beats, {keywords} keyword gestures ({skipped} keywords without one), sha256 {}",
        opts.out.display(),
        manifest.takes.len(),
        manifest.duration_seconds / 60.0,
        manifest.sha256
    );
    Ok(ExitCode::SUCCESS)
}

//! `qpgesture build-db` and `qpgesture db info`: thin adapters over [`crate::database`].

use crate::audio_features::AudioFeatureSettings;
use crate::database::{
    self, BuildOptions, BuildSummary, Database, Settings, WindowAnchor, DEFAULT_SAMPLES_PER_CODE,
    DEFAULT_TEXT_RADIUS_CODES, DEFAULT_WINDOW_SAMPLES, MAX_TEXT_RADIUS_CODES,
};
use crate::models::{default_dir, ModelSet, SessionConfig};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct BuildDbArgs {
    /// The corpus folder (NAME.bvh + NAME.wav + optional transcript per take).
    #[arg(long)]
    pub corpus: PathBuf,
    /// The models directory [default: models/default, or QPGESTURE_MODELS].
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The database file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Add the left/right mirror image of every take.
    #[arg(long)]
    pub mirror: bool,
    /// Add per-position log-mel audio features, for the cosine audio ablation. They cost
    /// 24 bands × the window's times × 4 bytes: 1,536 bytes per position with the default 16,
    /// about 166 MB per 4 hours of takes (twice that with --mirror).
    #[arg(long)]
    pub audio_features: bool,
    /// Audio tokens in each position's window, centred on the code centre (9 with one per code:
    /// the code centres ±4 codes). Above 16 the matcher compares windows one by one, several
    /// times slower than its sliding pass.
    #[arg(long, default_value_t = DEFAULT_WINDOW_SAMPLES as u8, value_parser = clap::value_parser!(u8).range(1..=64))]
    pub audio_window: u8,
    /// Audio tokens per code in the window: 1 samples every code, 2 every half code.
    #[arg(long, default_value_t = DEFAULT_SAMPLES_PER_CODE as u8, value_parser = clap::value_parser!(u8).range(1..=8))]
    pub audio_samples_per_code: u8,
    /// What the audio window is centred on. `--audio-window 11 --audio-samples-per-code 1
    /// --audio-window-anchor first-frame` is the authors' window: the code starts from 5 codes
    /// before the code to 5 after.
    #[arg(long, value_enum, default_value_t = AnchorArg::CodeCentre)]
    pub audio_window_anchor: AnchorArg,
    /// Seconds either side of a code's centre whose words make its text context (the paper's
    /// 0.5; 0 to 4.27).
    #[arg(long, default_value_t = DEFAULT_TEXT_RADIUS_CODES * 8.0 / 60.0, value_parser = text_seconds)]
    pub text_context_seconds: f64,
    /// Threads inside each model session.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Phase-encoder and text-encoder calls run side by side on this many threads, each with
    /// its own sessions (0: one per core). The database is the same, bit for bit, for any
    /// value; each job holds its own copy of the models in memory (about 100 MB).
    #[arg(long, env = "QPGESTURE_BUILD_JOBS", default_value_t = 0)]
    pub jobs: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AnchorArg {
    /// The code centre (this project's layouts).
    CodeCentre,
    /// The code's first frame (the authors' code).
    FirstFrame,
}

fn text_seconds(text: &str) -> Result<f64, String> {
    let seconds: f64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    let codes = Settings::text_radius_codes_of(seconds);
    if codes.is_finite() && (0.0..=MAX_TEXT_RADIUS_CODES).contains(&codes) {
        Ok(seconds)
    } else {
        Err(format!(
            "{seconds} s: a text context reaches 0 to {:.2} s either side",
            MAX_TEXT_RADIUS_CODES * 8.0 / 60.0
        ))
    }
}

#[derive(Debug, clap::Args)]
pub struct DbArgs {
    #[command(subcommand)]
    pub command: DbCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum DbCommand {
    /// Print a database's takes, clips, duration, code usage, settings, model hashes and sizes.
    Info {
        /// The database file.
        file: PathBuf,
    },
}

pub fn run_build(args: BuildDbArgs) -> crate::Result<ExitCode> {
    let dir = args.models.unwrap_or_else(default_dir);
    let jobs = match args.jobs {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    let config = SessionConfig {
        intra_threads: args.threads.max(1),
        replicas: jobs,
        ..SessionConfig::default()
    };
    let models = ModelSet::load(&dir, &config)?;
    let options = BuildOptions {
        settings: Settings {
            mirror: args.mirror,
            audio_window_samples: usize::from(args.audio_window),
            audio_samples_per_code: usize::from(args.audio_samples_per_code),
            audio_window_anchor: match args.audio_window_anchor {
                AnchorArg::CodeCentre => WindowAnchor::CodeCentre,
                AnchorArg::FirstFrame => WindowAnchor::FirstFrame,
            },
            text_radius_codes: Settings::text_radius_codes_of(args.text_context_seconds),
            audio_features: args.audio_features.then(AudioFeatureSettings::default),
            ..Settings::default()
        },
        jobs,
    };
    let bar = ProgressBar::new(0);
    if let Ok(style) =
        ProgressStyle::with_template("building {bar:30} {pos}/{len} takes {msg} {elapsed}")
    {
        bar.set_style(style);
    }
    let start = Instant::now();
    let contents = database::build(&args.corpus, &models, &options, &bar)?;
    bar.set_message("writing");
    database::write(&contents, &args.out)?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let s = BuildSummary::of(&contents);
    let bytes = std::fs::metadata(&args.out)
        .map(|m| m.len())
        .unwrap_or_default();
    println!(
        "wrote {}: {} takes{}, {} clips, {} positions ({:.1} s of motion), {} sentences, {} codes used; {:.2} MB; built in {:.1} s ({:.2} s of corpus per second)",
        args.out.display(),
        s.takes,
        if s.mirrored { " + mirrored copies" } else { "" },
        s.clips,
        s.positions,
        s.seconds,
        s.sentences,
        s.codes_used,
        bytes as f64 / 1e6,
        seconds,
        s.seconds / seconds.max(1e-9)
    );
    Ok(ExitCode::SUCCESS)
}

pub fn run_db(args: DbArgs) -> crate::Result<ExitCode> {
    match args.command {
        DbCommand::Info { file } => {
            let db = Database::open(&file)?;
            print!("{}", database::info::describe(&db));
            Ok(ExitCode::SUCCESS)
        }
    }
}

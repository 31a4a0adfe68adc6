//! `qpgesture loadtest`: a thin adapter over [`crate::loadtest`].

use crate::corpus::{read_wav, read_words};
use crate::loadtest::{self, LoadConfig};
use crate::server::proto::FrameFormat;
use crate::{Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Frames {
    None,
    Quaternions,
    Matrices,
}

#[derive(Debug, Clone, clap::Args)]
pub struct LoadtestArgs {
    /// The server's gRPC address, `http://HOST:PORT` (a bare `HOST:PORT` is taken as http).
    #[arg(long)]
    pub grpc: String,
    /// Concurrent streams.
    #[arg(long, default_value_t = 10)]
    pub streams: usize,
    /// Seconds of audio per stream: the WAV looped or cut to this.
    #[arg(long, default_value_t = 20.0)]
    pub seconds: f64,
    /// The WAV each stream plays (any rate and channels; sent as 16 kHz 16-bit mono).
    #[arg(long)]
    pub audio: PathBuf,
    /// Its words (TextGrid, TSV or JSON), sent as their start passes. Without it: audio only.
    #[arg(long)]
    pub words: Option<PathBuf>,
    /// Send each word this many seconds before its start passes (0: as it passes, like a live
    /// transcriber; at most the server's word lead, 30 s by default).
    #[arg(long, default_value_t = 0.0)]
    pub words_ahead: f64,
    /// The word wait each stream asks for, in ms [default: the server's, 300].
    #[arg(long)]
    pub word_wait_ms: Option<u32>,
    /// Stream starts are spread evenly over this many seconds.
    #[arg(long, default_value_t = 1.0)]
    pub ramp: f64,
    /// The frames each stream asks for.
    #[arg(long, value_enum, default_value_t = Frames::Quaternions)]
    pub frames: Frames,
    /// The database by name [default: the server's].
    #[arg(long, default_value = "")]
    pub db: String,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: LoadtestArgs) -> Result<ExitCode> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(Error::invalid("--seconds must be a positive number"));
    }
    if !(args.words_ahead.is_finite() && args.words_ahead >= 0.0) {
        return Err(Error::invalid(
            "--words-ahead must be a number of seconds ≥ 0",
        ));
    }
    let ramp = Duration::try_from_secs_f64(args.ramp)
        .map_err(|_| Error::invalid("--ramp must be a finite number of seconds ≥ 0"))?;
    let (audio, _) = read_wav(&args.audio)?;
    if audio.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no audio",
            args.audio.display()
        )));
    }
    let words = match &args.words {
        Some(path) => read_words(path)?,
        None => Vec::new(),
    };
    let url = if args.grpc.contains("://") {
        args.grpc.clone()
    } else {
        format!("http://{}", args.grpc)
    };
    let config = LoadConfig {
        url,
        streams: args.streams.max(1),
        seconds: args.seconds,
        audio: Arc::new(audio),
        words: Arc::new(words),
        ramp,
        frame_format: match args.frames {
            Frames::None => FrameFormat::None,
            Frames::Quaternions => FrameFormat::Quaternions,
            Frames::Matrices => FrameFormat::Matrices,
        },
        database: args.db.clone(),
        words_ahead: args.words_ahead,
        word_wait_ms: args.word_wait_ms,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| Error::Internal(format!("tokio runtime: {e}")))?;
    let report = runtime.block_on(loadtest::run(config))?;
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Error::Internal(format!("report JSON: {e}")))?;
        println!("{text}");
    } else {
        print!("{}", report.table());
    }
    // A run where every stream failed is a failed run; some failures are results.
    Ok(if report.streams_ok == 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

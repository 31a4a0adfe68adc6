//! The command line: a thin adapter that parses flags and calls the core.

mod controls;
mod corpus;
mod db;
mod eval;
mod generate;
mod loadtest;
mod models;
mod security;
mod serve;
mod synth;

use crate::{Error, ErrorKind};
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "qpgesture",
    version,
    about = "Real-time co-speech gesture server (QPGesture)"
)]
pub struct Cli {
    /// More log output (-v: debug, -vv: trace). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Log lines as text, or as one JSON object each (for a log collector).
    #[arg(long, global = true, env = "QPGESTURE_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inspect and export corpora of recorded takes.
    Corpus(corpus::CorpusArgs),
    /// Generate a deterministic synthetic speaker corpus (espeak-ng speech, rule-based motion).
    SynthCorpus(synth::SynthArgs),
    /// Check exported ONNX models against their cards.
    Models(models::ModelsArgs),
    /// Build a motion database from a corpus folder and a model set.
    BuildDb(db::BuildDbArgs),
    /// Inspect motion databases.
    Db(db::DbArgs),
    /// Generate gestures for a WAV (and its words) into a BVH file.
    Generate(generate::GenerateArgs),
    /// Serve gesture streams over gRPC and WebSocket.
    Serve(serve::ServeArgs),
    /// API keys for `serve --api-keys`: make one, or hash one.
    Keys(security::KeysArgs),
    /// Load-test a server with concurrent real-time gRPC streams.
    Loadtest(loadtest::LoadtestArgs),
    /// Objective metrics of generated against natural motion (BVH files).
    Eval(eval::EvalArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

pub fn init_tracing(verbose: u8, format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    // ONNX Runtime's own INFO lines (library loaded, devices found) are noise at default level.
    let default = match verbose {
        0 => "info,ort=warn",
        1 => "debug,ort=info",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    if format == LogFormat::Json {
        let _ = tracing_subscriber::fmt()
            .json()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .with_target(false)
            .try_init();
        return;
    }
    // Colours only for a person at a terminal, not in a log file or a pipe.
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(colour)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

/// Runs a parsed command; `matches` (when given) tells which settings came from defaults.
pub fn run(cli: Cli, matches: Option<&clap::ArgMatches>) -> crate::Result<ExitCode> {
    match cli.command {
        Command::Corpus(args) => corpus::run(args),
        Command::SynthCorpus(args) => synth::run(args),
        Command::Models(args) => models::run(args),
        Command::BuildDb(args) => db::run_build(args),
        Command::Db(args) => db::run_db(args),
        Command::Generate(args) => generate::run(args),
        Command::Serve(args) => {
            serve::run(args, matches.and_then(|m| m.subcommand_matches("serve")))
        }
        Command::Keys(args) => security::run_keys(args),
        Command::Loadtest(args) => loadtest::run(args),
        Command::Eval(args) => eval::run(args),
    }
}

/// Process exit codes by error kind: 2 for bad input, 3 for missing runtime parts, 1 otherwise.
pub fn exit_code(err: &Error) -> ExitCode {
    match err.kind() {
        ErrorKind::InvalidInput
        | ErrorKind::NotFound
        | ErrorKind::Mismatch
        | ErrorKind::TooLarge
        | ErrorKind::Protocol => ExitCode::from(2),
        ErrorKind::Unavailable => ExitCode::from(3),
        ErrorKind::Io
        | ErrorKind::Internal
        | ErrorKind::Exhausted
        | ErrorKind::TimedOut
        | ErrorKind::Unauthenticated
        | ErrorKind::PermissionDenied
        | ErrorKind::QuotaExceeded => ExitCode::from(1),
    }
}

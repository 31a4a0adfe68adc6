use clap::{CommandFactory, FromArgMatches};
use std::process::ExitCode;

fn main() -> ExitCode {
    let matches = qpgesture::cli::Cli::command().get_matches();
    let cli = match qpgesture::cli::Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    qpgesture::cli::init_tracing(cli.verbose, cli.log_format);
    match qpgesture::cli::run(cli, Some(&matches)) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            qpgesture::cli::exit_code(&err)
        }
    }
}

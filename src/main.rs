//! The `antplan` binary: parses the command line, runs one subcommand, prints the error chain.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Die quietly like other Unix tools when the reader of our stdout goes away (`antplan ... | head`).
    #[cfg(unix)]
    // SAFETY: called first thing, before any thread exists; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    cli::init_tracing(&args);
    match cli::run(args) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {}", cli::error_message(&err));
            ExitCode::from(cli::exit_code(&err))
        }
    }
}

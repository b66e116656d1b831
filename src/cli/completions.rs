//! `antplan completions SHELL`: the shell completion script for bash, zsh, fish, PowerShell or
//! elvish (clap_complete), written to standard output.

use std::io::Write;
use std::process::ExitCode;

use anyhow::Context;
use clap::CommandFactory;
use clap_complete::Shell;

/// Print the completion script for a shell.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Install it where your shell looks for completions, for example:
  antplan completions bash > ~/.local/share/bash-completion/completions/antplan
  antplan completions zsh > ~/.zfunc/_antplan    # with fpath+=~/.zfunc in ~/.zshrc
  antplan completions fish > ~/.config/fish/completions/antplan.fish
  antplan completions powershell >> $PROFILE
  antplan completions elvish >> ~/.config/elvish/rc.elv")]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, powershell or elvish.
    pub shell: Shell,
}

/// Runs `antplan completions`.
pub fn run(args: CompletionsArgs) -> anyhow::Result<ExitCode> {
    let mut bytes = Vec::new();
    clap_complete::generate(
        args.shell,
        &mut super::Cli::command(),
        "antplan",
        &mut bytes,
    );
    let mut out = std::io::stdout().lock();
    out.write_all(&bytes)
        .and_then(|()| out.flush())
        .context("cannot write to standard output")?;
    Ok(ExitCode::SUCCESS)
}

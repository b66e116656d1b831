//! `antplan man`: the manual page (roff, clap_mangen) to standard output, or one page per
//! subcommand into a folder.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::CommandFactory;

/// Print the manual page.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Examples:
  antplan man | man -l -
  antplan man > ~/.local/share/man/man1/antplan.1
  antplan man -o ~/.local/share/man/man1     # antplan.1 and antplan-plan.1, antplan-export.1, ...")]
pub struct ManArgs {
    /// Write antplan.1 and a page per subcommand (antplan-SUBCOMMAND.1) into DIR instead.
    #[arg(long, short = 'o', value_name = "DIR")]
    pub output: Option<PathBuf>,
}

/// Runs `antplan man`.
pub fn run(args: ManArgs) -> anyhow::Result<ExitCode> {
    let cmd = super::Cli::command();
    match args.output {
        Some(dir) => {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
            clap_mangen::generate_to(cmd, &dir)
                .with_context(|| format!("{}: cannot write the pages", dir.display()))?;
        }
        None => {
            let mut bytes = Vec::new();
            clap_mangen::Man::new(cmd)
                .render(&mut bytes)
                .context("rendering the manual page")?;
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes)
                .and_then(|()| out.flush())
                .context("cannot write to standard output")?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

//! `antplan daemon --config FILE.yaml`: run the ground-station service until SIGTERM or Ctrl-C.
//! Its first stdout line says where the API listens.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use antplan::daemon::{self, DaemonConfig, LogFormat};
use anyhow::Context;
use tokio_util::sync::CancellationToken;

/// Run the ground-station daemon: vehicle links, the HTTP control API, the watch folder.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The configuration (see config/daemon.yaml) names the API's address and port, an optional bearer \
token, the terrains (loaded once, reloaded when their file changes), the vehicles (MAVLink \
endpoints), the state folder (job records survive restarts) and the watch folder.

API: POST /missions (a mission file's YAML or JSON) → 202 {id}; GET /missions, \
GET /missions/{id}, GET /vehicles, POST /vehicles/{name}/start, GET /health. \
Binding to a non-loopback address requires bearer_token (exit status 2 otherwise).

Example: antplan sim --fly --listen udpin:127.0.0.1:14560 & antplan daemon --config config/daemon.yaml
curl -X POST --data-binary @missions/paper-30x30.yaml http://127.0.0.1:8750/missions

SIGTERM or Ctrl-C: no new jobs; a transfer in flight is cancelled (the job says so); exit 0.")]
pub struct DaemonArgs {
    /// The configuration file (YAML).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Log format, overriding the configuration's `log_format`: text or json.
    #[arg(long, value_name = "FORMAT", value_parser = parse_log_format)]
    pub log_format: Option<LogFormat>,
}

fn parse_log_format(s: &str) -> anyhow::Result<LogFormat> {
    match s {
        "text" => Ok(LogFormat::Text),
        "json" => Ok(LogFormat::Json),
        _ => anyhow::bail!("`{s}`: expected text or json"),
    }
}

impl DaemonArgs {
    /// Whether logs should be JSON (the flag, else the configuration, read leniently: a bad
    /// file is reported by `run`).
    pub fn wants_json(&self) -> bool {
        match self.log_format {
            Some(f) => f == LogFormat::Json,
            None => read_config(&self.config)
                .ok()
                .and_then(|t| DaemonConfig::from_yaml(&t).ok())
                .is_some_and(|c| c.log_format == LogFormat::Json),
        }
    }
}

/// The text of a configuration file: a regular file of at most 8 MiB, UTF-8.
fn read_config(path: &Path) -> anyhow::Result<String> {
    let bytes = antplan::files::read_limited(
        path,
        antplan::files::MISSION_MAX_BYTES,
        "a configuration file",
    )?;
    String::from_utf8(bytes).with_context(|| format!("{}: not UTF-8 text", path.display()))
}

/// Reads, validates and resolves a daemon configuration file.
pub fn load_config(path: &Path) -> anyhow::Result<DaemonConfig> {
    let text = read_config(path)?;
    let mut cfg = DaemonConfig::from_yaml(&text).with_context(|| path.display().to_string())?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    cfg.resolve_paths(base);
    Ok(cfg)
}

/// Cancels `token` on SIGTERM or Ctrl-C. The handlers are installed when this returns, before the
/// future runs: a signal that arrives right after the daemon said it is up still shuts it down
/// cleanly instead of killing it.
pub fn cancel_on_signal(
    token: CancellationToken,
) -> std::io::Result<impl std::future::Future<Output = ()>> {
    #[cfg(unix)]
    let (mut term, mut int) = {
        use tokio::signal::unix::{signal, SignalKind};
        (
            signal(SignalKind::terminate())?,
            signal(SignalKind::interrupt())?,
        )
    };
    Ok(async move {
        #[cfg(unix)]
        tokio::select! {
            _ = term.recv() => {}
            _ = int.recv() => {}
            () = token.cancelled() => return,
        }
        #[cfg(not(unix))]
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            () = token.cancelled() => return,
        }
        tracing::info!("signal received: shutting down");
        token.cancel();
    })
}

/// Runs `antplan daemon`.
pub fn run(args: DaemonArgs) -> anyhow::Result<ExitCode> {
    let cfg = load_config(&args.config)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let result = rt.block_on(async {
        let token = CancellationToken::new();
        let d = daemon::start(cfg, token.clone()).await?;
        let signals = cancel_on_signal(token).context("cannot install the signal handlers")?;
        {
            let mut out = std::io::stdout().lock();
            writeln!(out, "antplan daemon: API on http://{}", d.addr())?;
            out.flush()?;
        }
        tokio::spawn(signals);
        d.wait().await?;
        anyhow::Ok(())
    });
    // A planner still running on a blocking thread must not hold the exit.
    rt.shutdown_timeout(std::time::Duration::from_millis(500));
    result?;
    println!("antplan daemon: stopped");
    Ok(ExitCode::SUCCESS)
}

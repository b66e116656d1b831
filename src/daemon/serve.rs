//! The HTTP server under the API: hyper's HTTP/1.1 connections, with the bounds `axum::serve`
//! does not have. A client that sends its headers slowly or not at all (also the idle time
//! between requests on a kept-alive connection) is closed after `header_timeout_s`; at most
//! [`connection_cap`] connections are open, so that idle clients can never take the file
//! descriptors the vehicle links and the job records need. A connection over the cap gets a
//! short `503` and is closed at once.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::error::DaemonError;

/// File descriptors kept free of API connections: standard streams, the listener, the runtime,
/// terrain reloads, the watch folder and a job record's write (temporary file and folder).
const FD_HEADROOM: usize = 64;

/// Descriptors kept free per vehicle link (its socket, and a reconnect's new one).
const FD_PER_VEHICLE: usize = 2;

/// The most connections the daemon keeps, whatever the descriptor limit.
const MAX_CAP: usize = 4096;

/// The answer of a connection over the cap (written once, without waiting).
const BUSY: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\n\
connection: close\r\ncontent-length: 55\r\n\r\n{\"error\": \"too many open connections; try again later\"}";

/// The process's soft limit of open files (RLIMIT_NOFILE), when it can be read.
fn open_file_limit() -> Option<u64> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit struct we own.
    let rc = unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) };
    (rc == 0 && lim.rlim_cur != libc::RLIM_INFINITY).then_some(lim.rlim_cur)
}

/// The connection cap for `configured` (`max_connections`) under the descriptor limit `limit`
/// with `vehicles` links: the configured value when it leaves the headroom free, else an error;
/// by default the limit less the headroom, at most [`MAX_CAP`], at least 1.
fn connection_cap(
    configured: Option<usize>,
    limit: Option<u64>,
    vehicles: usize,
) -> Result<usize, DaemonError> {
    let headroom = FD_HEADROOM + FD_PER_VEHICLE * vehicles;
    let room = limit.map(|l| {
        usize::try_from(l)
            .unwrap_or(usize::MAX)
            .saturating_sub(headroom)
    });
    match (configured, room) {
        (Some(c), Some(r)) if c > r => Err(DaemonError::Config(format!(
            "max_connections {c}: the open-file limit is {} and {headroom} descriptors stay free for vehicle links and job records, so at most {r} (raise the limit with `ulimit -n`, or lower max_connections)",
            limit.unwrap_or(0)
        ))),
        (Some(c), _) => Ok(c),
        (None, Some(r)) => Ok(r.clamp(1, MAX_CAP)),
        (None, None) => Ok(MAX_CAP),
    }
}

/// The cap for this process (see [`connection_cap`]).
pub(crate) fn cap_for_process(
    configured: Option<usize>,
    vehicles: usize,
) -> Result<usize, DaemonError> {
    connection_cap(configured, open_file_limit(), vehicles)
}

/// Serves `app` on `listener` until `shutdown`, each connection bounded by `header_timeout` and
/// the number of connections by `cap`. Each connection is a task of `conns` (the daemon's, which
/// it waits for at shutdown): at shutdown, a connection finishes its request and closes.
pub(crate) async fn serve(
    listener: TcpListener,
    app: axum::Router,
    header_timeout: Duration,
    cap: usize,
    shutdown: CancellationToken,
    conns: TaskTracker,
) {
    let permits = Arc::new(Semaphore::new(cap));
    let mut builder = http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(header_timeout);
    loop {
        let accepted = tokio::select! {
            a = listener.accept() => a,
            () = shutdown.cancelled() => break,
        };
        let (stream, peer): (_, SocketAddr) = match accepted {
            Ok(a) => a,
            Err(e) => {
                // Out of descriptors or a connection reset before it was taken: not fatal.
                tracing::warn!(error = %e, "could not accept a connection");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            tracing::warn!(%peer, cap, "connection refused: max_connections are open");
            // What already arrived is read first: a close with unread data is a reset, which
            // would throw the answer away.
            let _ = stream.try_read(&mut [0u8; 4096]);
            let _ = stream.try_write(BUSY);
            drop(stream);
            continue;
        };
        let service = TowerToHyperService::new(app.clone());
        let conn = builder.serve_connection(TokioIo::new(stream), service);
        let stop = shutdown.clone();
        conns.spawn(async move {
            tokio::pin!(conn);
            let done = tokio::select! {
                r = conn.as_mut() => Some(r),
                () = stop.cancelled() => None,
            };
            let result = match done {
                Some(r) => r,
                None => {
                    conn.as_mut().graceful_shutdown();
                    conn.await
                }
            };
            if let Err(e) = result {
                tracing::debug!(%peer, error = %e, "connection closed");
            }
            drop(permit);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_leaves_the_headroom_free() {
        // 1024 files, 2 vehicles: 1024 - 64 - 4.
        assert_eq!(connection_cap(None, Some(1024), 2).unwrap(), 956);
        assert_eq!(connection_cap(None, Some(1_000_000), 0).unwrap(), MAX_CAP);
        assert_eq!(connection_cap(None, Some(10), 0).unwrap(), 1);
        assert_eq!(connection_cap(None, None, 3).unwrap(), MAX_CAP);
        assert_eq!(connection_cap(Some(956), Some(1024), 2).unwrap(), 956);
        let e = connection_cap(Some(957), Some(1024), 2).unwrap_err();
        assert!(e.to_string().contains("at most 956"), "{e}");
        assert_eq!(connection_cap(Some(5000), None, 0).unwrap(), 5000);
    }

    #[test]
    fn the_busy_answer_is_one_whole_response() {
        let text = std::str::from_utf8(BUSY).unwrap();
        let (head, body) = text.split_once("\r\n\r\n").unwrap();
        assert!(head.contains(&format!("content-length: {}", body.len())));
        assert!(serde_json::from_str::<serde_json::Value>(body).is_ok());
    }
}

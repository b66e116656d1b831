//! The control API over HTTP (axum): submit missions, follow jobs, see vehicles, start a mission.
//!
//! | route | answer |
//! |---|---|
//! | `POST /missions` | mission YAML or JSON → `202 {id, state, url}`; `400` bad body; `404` unknown vehicle |
//! | `GET /missions` | every job, oldest first (without items) |
//! | `GET /missions/{id}` | one job: state, reason, plan summary, items, progress, readback |
//! | `GET /vehicles` | link state, armed, mode, last heartbeat, position, current item, items reached |
//! | `POST /vehicles/{name}/start` | MAV_CMD_MISSION_START → `200`, `409` not connected, `502` refused |
//! | `POST /vehicles/{name}/replan` | new `no_fly` zones and/or `goal` (YAML or JSON) → `202 {id, state, url}`: an in-flight re-plan job ([`super::replan`]); `400` bad body; `404` unknown vehicle |
//! | `GET /missions/{id}/map.svg` | the job's map (`image/svg+xml`); `404` unknown, `409` not planned yet |
//! | `GET /missions/{id}/profile.svg` | the job's elevation profile (`image/svg+xml`); `404`, `409` as the map |
//! | `GET /` | the status page (HTML, inline CSS and JS; see [`super::page`]) |
//! | `GET /health` | liveness and what is loaded; `503` while job records cannot be saved |
//!
//! Before anything else, [`super::origin::admit`] refuses a foreign `Host` (421) or `Origin` (403)
//! and a state change without a JSON or YAML `Content-Type` (415).
//!
//! With a bearer token in the configuration every route needs `Authorization: Bearer TOKEN` (the
//! scheme in any case, RFC 7235). A mission's terrain file follows the path rule of
//! [`super::paths`].

use std::sync::Arc;

use axum::body::{Body, Bytes};
use axum::extract::{Path, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::json;
use tokio::sync::oneshot;

use super::error::UnknownTerrain;
use super::jobs::JobSource;
use super::runner::{submit, Submission, TerrainSource};
use super::vehicle::VehicleCommand;
use super::Shared;
use crate::mission::MissionFile;

/// An error answer: `{"error": "..."}` with a status.
fn error(status: StatusCode, message: impl Into<String>) -> Response {
    (status, Json(json!({ "error": message.into() }))).into_response()
}

/// The router.
pub(crate) fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(super::page::page_handler))
        .route("/health", get(health))
        .route("/missions", post(post_mission).get(list_missions))
        .route("/missions/{id}", get(get_mission))
        .route("/missions/{id}/map.svg", get(super::page::map_handler))
        .route(
            "/missions/{id}/profile.svg",
            get(super::page::profile_handler),
        )
        .route("/vehicles", get(list_vehicles))
        .route("/vehicles/{name}/start", post(start_vehicle))
        .route("/vehicles/{name}/replan", post(replan_vehicle))
        .fallback(|| async { error(StatusCode::NOT_FOUND, "no such route") })
        .layer(middleware::from_fn_with_state(shared.clone(), auth))
        // Outermost: a request from a foreign page or name is refused before anything else.
        .layer(middleware::from_fn_with_state(
            Arc::new(super::origin::Served::new(
                shared.config.listen,
                &shared.config.allowed_hosts,
            )),
            admit,
        ))
        .with_state(shared)
}

async fn admit(
    State(served): State<Arc<super::origin::Served>>,
    req: Request,
    next: Next,
) -> Response {
    match super::origin::admit(req.method(), req.headers(), &served) {
        Ok(()) => next.run(req).await,
        Err(r) => {
            tracing::warn!(method = %req.method(), path = %req.uri().path(), reason = %r.reason, "request refused");
            error(r.status, r.reason)
        }
    }
}

/// Compares without stopping at the first difference, so timing does not reveal the token.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The token of an `Authorization: Bearer TOKEN` value: the scheme is case-insensitive and
/// followed by one or more spaces (RFC 7235 § 2.1).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, rest) = value.split_once(' ')?;
    let token = rest.trim_start_matches(' ');
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

async fn auth(State(sh): State<Arc<Shared>>, req: Request, next: Next) -> Response {
    if let Some(token) = &sh.config.bearer_token {
        let given = req
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(bearer_token);
        if !given.is_some_and(|g| same(g.as_bytes(), token.as_bytes())) {
            let mut r = error(StatusCode::UNAUTHORIZED, "missing or wrong bearer token");
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                header::HeaderValue::from_static("Bearer"),
            );
            return r;
        }
    }
    next.run(req).await
}

/// `200 ok`, or `503` while the daemon stops or cannot save job records (`reason` says why).
async fn health(State(sh): State<Arc<Shared>>) -> Response {
    let problem = sh.jobs.store_problem();
    let (code, status) = match (&problem, sh.shutdown.is_cancelled()) {
        (_, true) => (StatusCode::OK, "stopping"),
        (Some(_), false) => (StatusCode::SERVICE_UNAVAILABLE, "degraded"),
        (None, false) => (StatusCode::OK, "ok"),
    };
    let mut body = json!({
        "status": status,
        "version": env!("CARGO_PKG_VERSION"),
        "vehicles": sh.vehicles.keys().collect::<Vec<_>>(),
        "jobs": sh.jobs.list().len(),
        "terrains": sh.terrains.list(),
    });
    if let Some(p) = problem {
        body["reason"] = json!(p);
    }
    (code, Json(body)).into_response()
}

/// Resolves the mission's vehicle: its `vehicle:` key, or the only configured vehicle.
fn vehicle_of(sh: &Shared, file: &MissionFile) -> Result<String, Response> {
    match &file.vehicle {
        Some(v) if sh.vehicles.contains_key(v) => Ok(v.clone()),
        Some(v) => Err(error(
            StatusCode::NOT_FOUND,
            format!(
                "unknown vehicle `{v}`; configured: {}",
                sh.vehicles.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        )),
        None if sh.vehicles.len() == 1 => {
            Ok(sh.vehicles.keys().next().cloned().unwrap_or_default())
        }
        None => Err(error(
            StatusCode::BAD_REQUEST,
            "the mission names no `vehicle` and the daemon has several (or none)",
        )),
    }
}

/// Resolves the terrain: a configured name, else (with `terrain_files`) a file by the path rule of
/// [`super::paths`], relative to `extra_dir` (the watched file's folder), then `missions_dir`.
/// A missing file and one outside the allowed folders get the same answer.
pub(crate) fn terrain_of(
    sh: &Shared,
    file: &MissionFile,
    extra_dir: Option<&std::path::Path>,
) -> Result<TerrainSource, UnknownTerrain> {
    if let Some(g) = sh.terrains.get(&file.terrain) {
        return Ok(TerrainSource::Named(g));
    }
    let names = sh
        .terrains
        .list()
        .into_iter()
        .map(|t| t.name)
        .collect::<Vec<_>>()
        .join(", ");
    let terrain = file.terrain.clone();
    if !sh.config.terrain_files {
        return Err(UnknownTerrain::NamesOnly { terrain, names });
    }
    let bases: Vec<&std::path::Path> = extra_dir
        .into_iter()
        .chain(sh.config.missions_dir.as_deref())
        .collect();
    sh.roots
        .resolve(&file.terrain, &bases)
        .map(TerrainSource::File)
        .map_err(|refused| UnknownTerrain::Refused {
            terrain,
            names,
            refused,
        })
}

/// The largest mission body the API reads, bytes (axum's default body limit).
const MAX_BODY_BYTES: usize = 2 * 1024 * 1024;

/// Reads a request's body within `body_timeout_s` and [`MAX_BODY_BYTES`]: a client that sends
/// it slowly (or never) gets `408` instead of holding a connection and a task.
/// Reads `body` ([`read_body`]) and parses it as UTF-8 text with `parse`, on a blocking thread: a
/// hostile body must not hold up the API's own threads. JSON is YAML, so one parser takes both,
/// with the same validation as files. A refusal is 400 with `what: ` and the parser's words.
async fn parse_body<T: Send + 'static>(
    sh: &Shared,
    body: Body,
    what: &'static str,
    parse: fn(&str) -> Result<T, String>,
) -> Result<T, Response> {
    let body = read_body(sh, body).await?;
    let parsed = tokio::task::spawn_blocking(move || {
        std::str::from_utf8(&body)
            .map_err(|_| "the body is not UTF-8 text".to_string())
            .and_then(|text| parse(text).map_err(|e| format!("{what}: {e}")))
    })
    .await;
    match parsed {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(error(StatusCode::BAD_REQUEST, e)),
        Err(e) => Err(error(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the {what} parser crashed: {e}"),
        )),
    }
}

async fn read_body(sh: &Shared, body: Body) -> Result<Bytes, Response> {
    let limit = std::time::Duration::from_secs_f64(sh.config.body_timeout_s);
    match tokio::time::timeout(limit, axum::body::to_bytes(body, MAX_BODY_BYTES)).await {
        Ok(Ok(b)) => Ok(b),
        Ok(Err(e)) => Err(error(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("the body was not read whole (at most {MAX_BODY_BYTES} bytes): {e}"),
        )),
        Err(_) => Err(error(
            StatusCode::REQUEST_TIMEOUT,
            format!(
                "the body did not arrive within {} s (body_timeout_s)",
                sh.config.body_timeout_s
            ),
        )),
    }
}

/// `503` while the daemon stops or cannot save job records: no new job then.
fn no_new_jobs(sh: &Shared) -> Option<Response> {
    if sh.shutdown.is_cancelled() {
        return Some(error(
            StatusCode::SERVICE_UNAVAILABLE,
            "the daemon is shutting down",
        ));
    }
    sh.jobs
        .store_problem()
        .map(|p| error(StatusCode::SERVICE_UNAVAILABLE, format!("no new jobs: {p}")))
}

async fn post_mission(State(sh): State<Arc<Shared>>, body: Body) -> Response {
    if let Some(r) = no_new_jobs(&sh) {
        return r;
    }
    let file = match parse_body(&sh, body, "mission", |text| {
        MissionFile::from_yaml(text).map_err(|e| e.to_string())
    })
    .await
    {
        Ok(f) => f,
        Err(r) => return r,
    };
    let vehicle = match vehicle_of(&sh, &file) {
        Ok(v) => v,
        Err(r) => return r,
    };
    // Over the network, a terrain is a configured name or a path under the missions folder:
    // the API does not open arbitrary files of the daemon's machine.
    if sh.terrains.get(&file.terrain).is_none() && std::path::Path::new(&file.terrain).is_absolute()
    {
        return error(
            StatusCode::BAD_REQUEST,
            format!(
                "terrain `{}`: an absolute path is not accepted over the API; use a configured terrain name or a path relative to the missions folder",
                file.terrain
            ),
        );
    }
    let terrain = match terrain_of(&sh, &file, None) {
        Ok(t) => t,
        Err(e) => return error(StatusCode::BAD_REQUEST, e.to_string()),
    };
    // The work bound that needs the grid's size: known now for a configured terrain.
    if let TerrainSource::Named(g) = &terrain {
        if let Err(e) = file.planner.validate_for_grid(g.len()) {
            let e = crate::mission::MissionConfigError::planner(e);
            return error(StatusCode::BAD_REQUEST, format!("mission: {e}"));
        }
    }
    let name = file.name.clone().unwrap_or_else(|| "mission".into());
    let r = submit(
        &sh,
        Submission {
            file,
            name,
            vehicle,
            terrain,
            source: JobSource::Api,
            result_path: None,
        },
    );
    accepted(&r)
}

/// `202` with the job's id and URL.
fn accepted(r: &super::jobs::JobRecord) -> Response {
    let url = format!("/missions/{}", r.id);
    let mut resp = (
        StatusCode::ACCEPTED,
        Json(json!({ "id": r.id, "state": r.state, "url": url })),
    )
        .into_response();
    if let Ok(v) = header::HeaderValue::from_str(&url) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    resp
}

async fn replan_vehicle(
    State(sh): State<Arc<Shared>>,
    Path(name): Path<String>,
    body: Body,
) -> Response {
    if let Some(r) = no_new_jobs(&sh) {
        return r;
    }
    if !sh.vehicles.contains_key(&name) {
        return error(StatusCode::NOT_FOUND, format!("unknown vehicle `{name}`"));
    }
    match parse_body(&sh, body, "re-plan request", |text| {
        crate::mission::replan::ReplanRequest::from_yaml(text).map_err(|e| e.to_string())
    })
    .await
    {
        Ok(request) => accepted(&super::replan::submit_replan(&sh, &name, request)),
        Err(r) => r,
    }
}

async fn list_missions(State(sh): State<Arc<Shared>>) -> Response {
    Json(json!({ "jobs": sh.jobs.list() })).into_response()
}

async fn get_mission(State(sh): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    match sh.jobs.get(&id) {
        Some(r) if sh.jobs.is_unsaved(&id) => {
            let mut v = json!(r);
            v["not_saved"] = json!(sh.jobs.store_problem());
            Json(v).into_response()
        }
        Some(r) => Json(r).into_response(),
        None => error(StatusCode::NOT_FOUND, format!("no job `{id}`")),
    }
}

async fn list_vehicles(State(sh): State<Arc<Shared>>) -> Response {
    let v: Vec<_> = sh.vehicles.values().filter_map(|h| h.view()).collect();
    Json(json!({ "vehicles": v })).into_response()
}

async fn start_vehicle(
    State(sh): State<Arc<Shared>>,
    Path(name): Path<String>,
    _headers: HeaderMap,
) -> Response {
    let Some(h) = sh.vehicles.get(&name) else {
        return error(StatusCode::NOT_FOUND, format!("unknown vehicle `{name}`"));
    };
    if h.view()
        .is_some_and(|v| v.link != super::vehicle::LinkState::Connected)
    {
        return error(
            StatusCode::CONFLICT,
            format!("vehicle `{name}` is not connected"),
        );
    }
    let (reply, answer) = oneshot::channel();
    if h.commands
        .send(VehicleCommand::Start { reply })
        .await
        .is_err()
    {
        return error(
            StatusCode::SERVICE_UNAVAILABLE,
            "the vehicle's task has stopped",
        );
    }
    // The vehicle's queue may hold a transfer first; the start waits behind it.
    match answer.await {
        Ok(Ok(result)) => {
            Json(json!({ "vehicle": name, "command": "MAV_CMD_MISSION_START", "result": result }))
                .into_response()
        }
        Ok(Err(e)) => error(StatusCode::BAD_GATEWAY, e.to_string()),
        Err(_) => error(
            StatusCode::SERVICE_UNAVAILABLE,
            "the daemon is shutting down",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bearer_scheme_is_case_insensitive() {
        assert_eq!(bearer_token("Bearer abc"), Some("abc"));
        assert_eq!(bearer_token("bearer abc"), Some("abc"));
        assert_eq!(bearer_token("BEARER  abc"), Some("abc"));
        assert_eq!(bearer_token("Basic abc"), None);
        assert_eq!(bearer_token("Bearer"), None);
        assert_eq!(bearer_token("Bearer "), None);
        assert_eq!(bearer_token("Bearerabc"), None);
    }
}

//! Which requests the API takes at all, before the bearer token and the routes: the defence
//! against a web page open in a browser on the ground station (cross-site requests) and against
//! DNS rebinding (a foreign name that resolves to 127.0.0.1). [`admit`] is the one rule:
//!
//! 1. `Host` must name the daemon: `localhost`, `127.0.0.1`, `[::1]`, the bind address, or a name
//!    in `allowed_hosts` (any port: the name is what a rebinding page cannot forge, and a port
//!    forwarded by `ssh -L` or a proxy differs from the bound one). Else `421 Misdirected Request`:
//!    the request was meant for another server.
//! 2. An `Origin`, when sent, must be `http://` or `https://` and a served host. Else `403`.
//! 3. Every method but GET and HEAD must carry a `Content-Type` a browser cannot send cross-origin
//!    without a CORS preflight (which the daemon never answers): JSON or YAML. That holds for a
//!    request without a body too (`POST /vehicles/{name}/start`): some browsers send no `Origin`
//!    on a cross-site form, so only the content type is proof. Else `415`.

use axum::http::{header, HeaderMap, Method, StatusCode};

/// The media types a state-changing request may carry (none is CORS-safelisted).
const ACCEPTED_TYPES: [&str; 5] = [
    "application/json",
    "application/yaml",
    "application/x-yaml",
    "text/yaml",
    "text/x-yaml",
];

/// Why a request was refused: the status and the reason given in the answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Refusal {
    /// 421, 403 or 415.
    pub(crate) status: StatusCode,
    /// What was wrong, for the `error` of the answer.
    pub(crate) reason: String,
}

/// The host names the daemon answers to, lower-case, IPv6 literals in brackets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Served {
    names: Vec<String>,
}

impl Served {
    /// The loopback names, the bind address `listen` and `extra` (the configured
    /// `allowed_hosts`).
    pub(crate) fn new(listen: std::net::IpAddr, extra: &[String]) -> Served {
        let bind = match listen {
            std::net::IpAddr::V4(a) => a.to_string(),
            std::net::IpAddr::V6(a) => format!("[{a}]"),
        };
        let mut names: Vec<String> = ["localhost", "127.0.0.1", "[::1]"]
            .into_iter()
            .map(String::from)
            .chain([bind])
            .chain(extra.iter().map(|h| h.to_ascii_lowercase()))
            .collect();
        names.sort();
        names.dedup();
        Served { names }
    }

    /// Whether `authority` (`name` or `name:port`, as in `Host`) names the daemon.
    fn serves(&self, authority: &str) -> bool {
        let name = host_name(authority).to_ascii_lowercase();
        // A fully qualified name may end with a dot (`localhost.`): the same host.
        let name = name.strip_suffix('.').unwrap_or(&name);
        self.names.iter().any(|n| n == name)
    }
}

/// The name part of `name:port`, `[v6]:port`, `name` or `[v6]`.
fn host_name(authority: &str) -> &str {
    if authority.starts_with('[') {
        return match authority.find(']') {
            Some(end) => &authority[..=end],
            None => authority,
        };
    }
    match authority.rsplit_once(':') {
        Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name,
        _ => authority,
    }
}

/// Whether `value` is a valid `allowed_hosts` entry: a host name or IP literal (IPv6 in
/// brackets), without scheme, port, path or spaces.
pub(crate) fn valid_host_entry(value: &str) -> bool {
    !value.is_empty()
        && value.len() <= 253
        && host_name(value) == value
        && value
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-._[]:".contains(&b))
}

fn refuse(status: StatusCode, reason: String) -> Result<(), Refusal> {
    Err(Refusal { status, reason })
}

/// Decides whether the API takes a request (see the module's rules): `Ok` or the refusal.
pub(crate) fn admit(method: &Method, headers: &HeaderMap, served: &Served) -> Result<(), Refusal> {
    let host = headers.get(header::HOST).map(|v| v.to_str().unwrap_or(""));
    match host {
        Some(h) if served.serves(h) => {}
        Some(h) => {
            return refuse(
                StatusCode::MISDIRECTED_REQUEST,
                format!(
                    "Host `{}` is not a name this daemon serves (localhost, 127.0.0.1, [::1], the listen address, or allowed_hosts in the daemon configuration)",
                    crate::escape::escape_control(h)
                ),
            )
        }
        None => {
            return refuse(
                StatusCode::MISDIRECTED_REQUEST,
                "the request has no Host header".into(),
            )
        }
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let o = origin.to_str().unwrap_or("");
        let authority = o
            .strip_prefix("http://")
            .or_else(|| o.strip_prefix("https://"));
        if !authority.is_some_and(|a| !a.contains('/') && served.serves(a)) {
            return refuse(
                StatusCode::FORBIDDEN,
                format!(
                    "Origin `{}` is not this daemon: requests from other web pages are refused",
                    crate::escape::escape_control(o)
                ),
            );
        }
    }
    if method == Method::GET || method == Method::HEAD {
        return Ok(());
    }
    let ctype = headers
        .get(header::CONTENT_TYPE)
        .map(|v| v.to_str().unwrap_or(""));
    let media = ctype
        .and_then(|c| c.split(';').next())
        .map(|m| m.trim().to_ascii_lowercase());
    if media.is_some_and(|m| ACCEPTED_TYPES.contains(&m.as_str())) {
        return Ok(());
    }
    refuse(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        format!(
            "{method} needs Content-Type application/json or application/yaml (also without a body), got {}: a web page cannot send those without asking first",
            ctype.map_or("none".into(), |c| format!(
                "`{}`",
                crate::escape::escape_control(c)
            ))
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn headers(pairs: &[(&'static str, &'static str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(*k, HeaderValue::from_static(v));
        }
        h
    }

    fn served() -> Served {
        Served::new([127, 0, 0, 1].into(), &["Ground.Local".into()])
    }

    fn status(method: Method, pairs: &[(&'static str, &'static str)]) -> Option<u16> {
        admit(&method, &headers(pairs), &served())
            .err()
            .map(|r| r.status.as_u16())
    }

    #[test]
    fn the_host_must_be_a_served_name_with_any_port() {
        for ok in [
            "127.0.0.1:8750",
            "localhost:8080",
            "LOCALHOST",
            "localhost.:1",
            "[::1]:8750",
            "[::1]",
            "ground.local:80",
        ] {
            let h = HeaderValue::from_str(ok).unwrap();
            let mut m = HeaderMap::new();
            m.insert(header::HOST, h);
            assert_eq!(admit(&Method::GET, &m, &served()), Ok(()), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8750",
            "127.0.0.2:8750",
            "localhost.evil.example",
            "127.0.0.1.evil.example",
            "[::2]:8750",
            "",
        ] {
            let h = HeaderValue::from_str(bad).unwrap();
            let mut m = HeaderMap::new();
            m.insert(header::HOST, h);
            let r = admit(&Method::GET, &m, &served()).unwrap_err();
            assert_eq!(r.status, StatusCode::MISDIRECTED_REQUEST, "{bad}");
        }
        assert_eq!(status(Method::GET, &[]), Some(421));
    }

    #[test]
    fn the_bind_address_is_served() {
        let s = Served::new("10.1.2.3".parse().unwrap(), &[]);
        let m = headers(&[("host", "10.1.2.3:8750")]);
        assert_eq!(admit(&Method::GET, &m, &s), Ok(()));
        let s6 = Served::new("fe80::1".parse().unwrap(), &[]);
        let m6 = headers(&[("host", "[fe80::1]:8750")]);
        assert_eq!(admit(&Method::GET, &m6, &s6), Ok(()));
        assert!(admit(&Method::GET, &m6, &s).is_err());
    }

    #[test]
    fn a_foreign_origin_is_refused_and_a_served_one_taken() {
        let host = ("host", "127.0.0.1:8750");
        for ok in [
            "http://127.0.0.1:8750",
            "http://localhost:9999",
            "https://ground.local",
        ] {
            let mut m = headers(&[host, ("content-type", "application/json")]);
            m.insert(header::ORIGIN, HeaderValue::from_str(ok).unwrap());
            assert_eq!(admit(&Method::POST, &m, &served()), Ok(()), "{ok}");
        }
        for bad in [
            "http://evil.example",
            "null",
            "http://127.0.0.1.evil.example:8750",
            "file://",
            "http://127.0.0.1:8750/x",
            "ftp://127.0.0.1",
        ] {
            let mut m = headers(&[host]);
            m.insert(header::ORIGIN, HeaderValue::from_str(bad).unwrap());
            let r = admit(&Method::GET, &m, &served()).unwrap_err();
            assert_eq!(r.status, StatusCode::FORBIDDEN, "{bad}");
            assert!(r.reason.contains("Origin"), "{}", r.reason);
        }
    }

    #[test]
    fn a_state_change_needs_a_type_a_browser_cannot_send_unasked() {
        let host = ("host", "127.0.0.1:8750");
        for ok in [
            "application/json",
            "application/yaml",
            "Application/X-YAML; charset=utf-8",
            "text/yaml",
        ] {
            let mut m = headers(&[host]);
            m.insert(header::CONTENT_TYPE, HeaderValue::from_str(ok).unwrap());
            assert_eq!(admit(&Method::POST, &m, &served()), Ok(()), "{ok}");
            assert_eq!(admit(&Method::DELETE, &m, &served()), Ok(()), "{ok}");
        }
        for bad in [
            "text/plain",
            "text/plain; x=application/json",
            "application/x-www-form-urlencoded",
            "multipart/form-data; boundary=x",
            "application/jsonp",
        ] {
            let mut m = headers(&[host]);
            m.insert(header::CONTENT_TYPE, HeaderValue::from_str(bad).unwrap());
            assert_eq!(
                admit(&Method::POST, &m, &served()).map_err(|r| r.status),
                Err(StatusCode::UNSUPPORTED_MEDIA_TYPE),
                "{bad}"
            );
        }
        // No body, no type: still refused (a cross-site form may come without an Origin).
        assert_eq!(status(Method::POST, &[host]), Some(415));
        assert_eq!(status(Method::OPTIONS, &[host]), Some(415));
        assert_eq!(status(Method::GET, &[host]), None);
        assert_eq!(status(Method::HEAD, &[host]), None);
    }

    #[test]
    fn allowed_host_entries_are_bare_names() {
        for ok in ["ground.local", "192.168.1.5", "[fe80::1]", "gcs-1"] {
            assert!(valid_host_entry(ok), "{ok}");
        }
        for bad in ["", "ground.local:8750", "http://ground.local", "a b", "x/y"] {
            assert!(!valid_host_entry(bad), "{bad}");
        }
    }
}

//! The connections: how many are served at once, how long a client may take
//! to send a request, and the stop.
//!
//! `axum::serve` offers none of these settings, so the server accepts
//! connections itself and serves each with hyper's HTTP/1 connection, as
//! `axum::serve` does inside:
//!
//! - at most [`Limits::max_connections`] connections are open; the next one
//!   waits in the listen backlog until one closes (it is delayed, never
//!   refused, and the open ones are not disturbed);
//! - a request's headers must arrive within [`Limits::header_timeout`]
//!   (hyper answers 408 and closes), which also closes a keep-alive
//!   connection idle that long;
//! - its body within [`Limits::body_timeout`] of its headers ([`read_body`]:
//!   408 and the connection closed), so a `Content-Length` larger than the
//!   body sent does not hold a connection;
//! - a client that shuts down its sending side after the request (`nc -N`,
//!   `shutdown(SHUT_WR)`) still gets its answer (hyper's `half_close`). The
//!   price: a client that goes away while its request waits is not noticed
//!   until the answer is written, so it keeps its waiting place until then
//!   (the waiting places are bounded, `lanes`).

use super::Refusal;
use axum::Router;
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use http_body_util::{BodyExt, LengthLimitError, Limited};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};

/// The limits on connections and on waiting requests.
///
/// The defaults suit a person's browser and a few scripts; the tests set
/// short ones through [`Limits::from_env`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// How long a client may take to send a request's headers; also how
    /// long an idle keep-alive connection stays open.
    pub header_timeout: Duration,
    /// How long a client may take to send a request's body, from the end of
    /// its headers.
    pub body_timeout: Duration,
    /// How many connections are served at once.
    pub max_connections: usize,
    /// How many requests may wait for the render permit, all clients together.
    pub max_waiting: usize,
}

/// The variable [`Limits::from_env`] reads.
pub const LIMITS_VAR: &str = "ILLUME_SERVE_LIMITS";

impl Default for Limits {
    fn default() -> Self {
        Limits {
            header_timeout: Duration::from_secs(20),
            body_timeout: Duration::from_secs(20),
            max_connections: 64,
            max_waiting: super::lanes::MAX_WAITING,
        }
    }
}

impl Limits {
    /// The defaults, changed by `ILLUME_SERVE_LIMITS` if it is set: a
    /// comma-separated list of `header_ms=N`, `body_ms=N`, `connections=N`,
    /// `waiting=N` (any subset; for tests, which need limits of a second).
    pub fn from_env() -> Result<Limits, String> {
        match std::env::var(LIMITS_VAR) {
            Ok(text) => Limits::default().with(&text),
            Err(_) => Ok(Limits::default()),
        }
    }

    /// These limits changed by `text` (the form of [`Limits::from_env`]).
    pub fn with(mut self, text: &str) -> Result<Limits, String> {
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let bad = || {
                format!(
                    "{LIMITS_VAR}: '{item}' is not one of header_ms=N, body_ms=N, connections=N, waiting=N (N a whole number > 0)"
                )
            };
            let (key, value) = item.split_once('=').ok_or_else(bad)?;
            let n: u64 = value
                .trim()
                .parse()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(bad)?;
            match key.trim() {
                "header_ms" => self.header_timeout = Duration::from_millis(n),
                "body_ms" => self.body_timeout = Duration::from_millis(n),
                "connections" => self.max_connections = n.min(1 << 16) as usize,
                "waiting" => self.max_waiting = n.min(1 << 16) as usize,
                _ => return Err(bad()),
            }
        }
        Ok(self)
    }
}

/// Reads a request's body within [`Limits::body_timeout`] and at most
/// [`super::MAX_BODY_BYTES`], then hands the request on: 408 (and the
/// connection closed) when the body is late, 413 when it is too large.
pub(super) async fn read_body(State(limits): State<Limits>, req: Request, next: Next) -> Response {
    let (parts, body) = req.into_parts();
    let read = Limited::new(body, super::MAX_BODY_BYTES).collect();
    let bytes = match tokio::time::timeout(limits.body_timeout, read).await {
        Ok(Ok(collected)) => collected.to_bytes(),
        Ok(Err(e)) if e.downcast_ref::<LengthLimitError>().is_some() => {
            return closing(Refusal(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!(
                    "the request body is larger than {} KiB",
                    super::MAX_BODY_BYTES / 1024
                ),
            ));
        }
        Ok(Err(e)) => {
            return closing(Refusal(
                StatusCode::BAD_REQUEST,
                format!("malformed request: the body could not be read ({e})"),
            ));
        }
        Err(_) => {
            return closing(Refusal(
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "the request body did not arrive within {:.1} s",
                    limits.body_timeout.as_secs_f64()
                ),
            ));
        }
    };
    next.run(Request::from_parts(parts, Body::from(bytes)))
        .await
}

/// A refusal after which the connection is closed: what is left of the
/// request's body is never read.
fn closing(refusal: Refusal) -> Response {
    let mut response = refusal.into_response();
    response.headers_mut().insert(
        header::CONNECTION,
        header::HeaderValue::from_static("close"),
    );
    response
}

/// Serves `router` on `listener` within `limits` until `stop` completes,
/// then lets the open connections finish their requests.
pub(super) async fn serve(
    listener: TcpListener,
    router: Router,
    limits: Limits,
    stop: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let max = limits.max_connections.max(1);
    let open = Arc::new(Semaphore::new(max));
    let (closing_tx, closing_rx) = watch::channel(());
    let mut stop = std::pin::pin!(stop);
    'accept: loop {
        let place = tokio::select! {
            _ = &mut stop => break 'accept,
            place = open.clone().acquire_owned() => place.expect("the semaphore is never closed"),
        };
        let stream = loop {
            tokio::select! {
                _ = &mut stop => break 'accept,
                accepted = listener.accept() => match accepted {
                    Ok((stream, _)) => break stream,
                    // A client that gave up before being accepted: the next.
                    Err(e) if is_connection_error(&e) => {}
                    // Out of file descriptors and the like: wait for some to close.
                    Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
                },
            }
        };
        let _ = stream.set_nodelay(true);
        let service = TowerToHyperService::new(router.clone());
        let mut closing = closing_rx.clone();
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(limits.header_timeout)
                .half_close(true);
            let mut conn = std::pin::pin!(builder.serve_connection(TokioIo::new(stream), service));
            let mut stopping = false;
            loop {
                tokio::select! {
                    // An error here is the client's (gone, timed out, malformed):
                    // the connection is over either way.
                    _ = conn.as_mut() => break,
                    _ = closing.changed(), if !stopping => {
                        stopping = true;
                        conn.as_mut().graceful_shutdown();
                    }
                }
            }
            drop(place);
        });
    }
    drop(listener);
    drop(closing_tx);
    // Every place back: every connection has finished.
    let _ = open.acquire_many(max as u32).await;
    Ok(())
}

fn is_connection_error(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        ConnectionRefused | ConnectionAborted | ConnectionReset
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_read_from_text() {
        let l = Limits::default()
            .with("header_ms=1500, body_ms=200,connections=3,waiting=2")
            .unwrap();
        assert_eq!(l.header_timeout, Duration::from_millis(1500));
        assert_eq!(l.body_timeout, Duration::from_millis(200));
        assert_eq!((l.max_connections, l.max_waiting), (3, 2));
        assert_eq!(Limits::default().with("").unwrap(), Limits::default());
        for bad in [
            "header=1",
            "header_ms",
            "waiting=0",
            "body_ms=-1",
            "connections=x",
        ] {
            let e = Limits::default().with(bad).unwrap_err();
            assert!(e.contains(LIMITS_VAR) && e.contains(bad), "{e}");
        }
        let d = Limits::default();
        assert!((10..=30).contains(&d.header_timeout.as_secs()));
        assert!((10..=30).contains(&d.body_timeout.as_secs()));
    }
}

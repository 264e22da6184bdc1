//! The operator console: a web page served by the hub (axum), updated over a WebSocket.
//!
//! - [`view`]: the fleet's live picture kept from Zenoh, and its JSON messages.
//! - [`client`]: one browser's WebSocket: the picture pushed, the operator's requests carried
//!   to the hub as that operator.
//! - [`request`]: the browser's requests, parsed and bounded before anything acts on them.
//! - [`users`]: who may sign in (the fleet's user/password dictionary).
//!
//! The page itself (`operator-hub/web/`: HTML, CSS, JavaScript, no framework, nothing fetched
//! from elsewhere) is compiled into the binary.

pub mod client;
pub mod request;
pub mod users;
pub mod view;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use axum::Router;
use axum::extract::{State, WebSocketUpgrade};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use clap::Args;
use fleet_net::{NetArgs, Shutdown};
use schemas::keys::Keys;
use zenoh::Session;

use users::Users;
use view::FleetView;

/// Where the console listens unless told otherwise.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// The console's flags, shared by `serve` and `demo`.
#[derive(Debug, Clone, Args)]
pub struct WebArgs {
    /// Address of the web console [default: 127.0.0.1:8080, or a free port if that is taken].
    #[arg(long, value_name = "ADDR")]
    pub web: Option<SocketAddr>,
    /// Serve no web console.
    #[arg(long, conflicts_with = "web")]
    pub no_web: bool,
    /// Operators who may sign in, `user:password` a line (the routers' dictionary). Without
    /// it anyone may sign in by name, as on a closed demo network.
    #[arg(long, value_name = "FILE")]
    pub users: Option<PathBuf>,
    /// Another web origin whose pages may open the console's WebSocket, e.g.
    /// `https://ops.example.org` (repeatable). Without it only the console's own page may:
    /// a page on any other site the operator visits cannot sign in or command robots.
    #[arg(long, value_name = "ORIGIN")]
    pub allow_origin: Vec<String>,
}

/// Everything a browser connection needs.
pub struct Console {
    view: FleetView,
    keys: Keys,
    users: Option<Users>,
    /// Opens each signed-in operator's own session when the fleet authenticates, so the
    /// routers' access control judges the operator, not the hub.
    operator_sessions: Option<OperatorSessions>,
    shared: Session,
    shutdown: Shutdown,
    /// Origins besides the console's own whose pages may open its WebSocket.
    allowed_origins: Vec<String>,
    /// Failed sign-ins, to slow a guesser down.
    attempts: users::Attempts,
}

/// How to open a session that logs in as an operator.
pub struct OperatorSessions {
    pub like: NetArgs,
    pub endpoints: Vec<String>,
}

impl Console {
    pub fn new(
        session: Session,
        keys: Keys,
        users: Option<Users>,
        operator_sessions: Option<OperatorSessions>,
        shutdown: Shutdown,
    ) -> Self {
        Self {
            view: FleetView::new(keys.fleet()),
            keys,
            users,
            operator_sessions,
            shared: session,
            shutdown,
            allowed_origins: Vec::new(),
            attempts: users::Attempts::default(),
        }
    }

    /// Lets pages of `origins` (`scheme://host[:port]`) open the WebSocket too.
    pub fn allow_origins(mut self, origins: &[String]) -> Self {
        self.allowed_origins = origins
            .iter()
            .map(|o| o.trim_end_matches('/').to_ascii_lowercase())
            .collect();
        self
    }

    /// Checks a sign-in (the name already checked as a name); the session to speak as this
    /// operator.
    async fn sign_in(&self, name: &str, password: &str) -> Result<Session, SignInError> {
        if let Some(users) = &self.users {
            let now = std::time::Instant::now();
            if let Err(wait) = self.attempts.check(name, now) {
                return Err(SignInError::TooMany {
                    name: name.to_string(),
                    seconds: wait.as_secs().max(1),
                });
            }
            if !users.check(name, password) {
                self.attempts.failed(name, now);
                tracing::warn!(operator = %name, "console sign-in failed");
                return Err(SignInError::Wrong);
            }
        }
        let Some(how) = &self.operator_sessions else {
            return Ok(self.shared.clone());
        };
        let mut like = how.like.clone();
        like.cfg
            .retain(|c| !c.starts_with("transport/auth/usrpwd/"));
        like.cfg.extend([
            format!("transport/auth/usrpwd/user:{}", json5_str(name)),
            format!("transport/auth/usrpwd/password:{}", json5_str(password)),
        ]);
        let config = fleet_net::client_config_like(&like, &how.endpoints)?;
        fleet_net::open(config)
            .await
            .map_err(|source| SignInError::Router {
                name: name.to_string(),
                source,
            })
    }
}

/// Why a sign-in failed.
#[derive(Debug, thiserror::Error)]
pub enum SignInError {
    #[error("too many failed sign-ins as {name}; try again in {seconds} s")]
    TooMany { name: String, seconds: u64 },
    #[error("unknown operator or wrong password")]
    Wrong,
    #[error(transparent)]
    Config(#[from] fleet_net::WireError),
    #[error("the fleet's router refused {name}: {source}")]
    Router {
        name: String,
        #[source]
        source: fleet_net::WireError,
    },
}

fn json5_str(s: &str) -> String {
    serde_json::Value::from(s).to_string()
}

/// A bound console, ready to serve.
pub struct Bound {
    listener: tokio::net::TcpListener,
    pub addr: SocketAddr,
}

/// Binds the console's address: `args.web`, or the default (a free port if it is taken, so
/// several demos can run side by side).
pub async fn bind(args: &WebArgs) -> anyhow::Result<Bound> {
    let listener = match args.web {
        Some(addr) => tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| anyhow::anyhow!("web console on {addr}: {e}"))?,
        None => match tokio::net::TcpListener::bind(DEFAULT_ADDR).await {
            Ok(l) => l,
            Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => {
                tokio::net::TcpListener::bind("127.0.0.1:0").await?
            }
            Err(e) => return Err(anyhow::anyhow!("web console on {DEFAULT_ADDR}: {e}")),
        },
    };
    let addr = listener.local_addr()?;
    Ok(Bound { listener, addr })
}

/// Serves the console until `shutdown`; the view is fed from `feed_session`.
pub async fn serve(bound: Bound, console: Console, feed_session: Session) -> anyhow::Result<()> {
    let console = Arc::new(console);
    let feeder = tokio::spawn(view::feed(
        feed_session,
        console.keys.clone(),
        console.view.clone(),
        console.shutdown.clone(),
    ));
    let app = Router::new()
        .route("/", get(|| asset("text/html; charset=utf-8", INDEX)))
        .route(
            "/console.js",
            get(|| asset("text/javascript; charset=utf-8", SCRIPT)),
        )
        .route(
            "/console.css",
            get(|| asset("text/css; charset=utf-8", STYLE)),
        )
        .route("/ws", get(websocket))
        .with_state(console.clone());
    let shutdown = console.shutdown.clone();
    tracing::info!(addr = %bound.addr, "web console serving");
    axum::serve(bound.listener, app)
        .with_graceful_shutdown(async move { shutdown.wait().await })
        .await?;
    feeder.abort();
    Ok(())
}

const INDEX: &str = include_str!("../../web/index.html");
const SCRIPT: &str = include_str!("../../web/console.js");
const STYLE: &str = include_str!("../../web/console.css");

/// Served with every page: scripts, styles and connections from the console itself only, and
/// never inside another site's frame (no clickjacking of the Stop button).
const SECURITY_HEADERS: [(header::HeaderName, &str); 4] = [
    (
        header::CONTENT_SECURITY_POLICY,
        "default-src 'self'; connect-src 'self'; img-src 'self' data:; frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    ),
    (header::X_FRAME_OPTIONS, "DENY"),
    (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
    (header::REFERRER_POLICY, "no-referrer"),
];

async fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        SECURITY_HEADERS,
        [(header::CONTENT_TYPE, content_type)],
        body,
    )
        .into_response()
}

/// Whether a WebSocket request's `Origin` may open the console: none (not a browser), the
/// console's own (`Host`), or one allowed by `--allow-origin`. Browsers always send
/// `Origin` on a WebSocket, so a page of another site is refused.
pub fn origin_allowed(headers: &HeaderMap, allowed: &[String]) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return true;
    };
    let Ok(origin) = origin.to_str() else {
        return false;
    };
    let origin = origin.trim_end_matches('/').to_ascii_lowercase();
    if allowed.contains(&origin) {
        return true;
    }
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_ascii_lowercase);
    let origin_host = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"));
    matches!((origin_host, host), (Some(o), Some(h)) if o == h)
}

async fn websocket(
    ws: WebSocketUpgrade,
    headers: HeaderMap,
    State(console): State<Arc<Console>>,
) -> Response {
    if !origin_allowed(&headers, &console.allowed_origins) {
        let origin = headers
            .get(header::ORIGIN)
            .and_then(|o| o.to_str().ok())
            .unwrap_or("?")
            .chars()
            .take(200)
            .collect::<String>();
        tracing::warn!(%origin, "console WebSocket from another site's page refused");
        return (
            StatusCode::FORBIDDEN,
            format!("pages of {origin:?} may not open this console (see --allow-origin)"),
        )
            .into_response();
    }
    // A request is a sign-in or an utterance: a frame far larger than any is refused by the
    // WebSocket layer before it is read whole.
    ws.max_message_size(client::MAX_REQUEST_BYTES)
        .max_frame_size(client::MAX_REQUEST_BYTES)
        .on_upgrade(move |socket| client::run(socket, console))
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn headers(origin: Option<&str>, host: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::HOST, HeaderValue::from_str(host).expect("a header"));
        if let Some(o) = origin {
            h.insert(header::ORIGIN, HeaderValue::from_str(o).expect("a header"));
        }
        h
    }

    #[test]
    fn only_the_console_s_own_page_or_an_allowed_origin_opens_the_websocket() {
        let none: Vec<String> = vec![];
        assert!(origin_allowed(
            &headers(Some("http://127.0.0.1:8080"), "127.0.0.1:8080"),
            &none
        ));
        assert!(
            origin_allowed(&headers(None, "127.0.0.1:8080"), &none),
            "not a browser"
        );
        for other in [
            "http://evil.example",
            "http://127.0.0.1:8081",
            "null",
            "http://127.0.0.1:8080.evil.example",
        ] {
            assert!(
                !origin_allowed(&headers(Some(other), "127.0.0.1:8080"), &none),
                "{other}"
            );
        }
        let allowed = vec!["https://ops.example.org".to_string()];
        assert!(origin_allowed(
            &headers(Some("https://ops.example.org"), "10.0.0.5:8080"),
            &allowed
        ));
        assert!(!origin_allowed(
            &headers(Some("https://evil.example"), "10.0.0.5:8080"),
            &allowed
        ));
    }
}

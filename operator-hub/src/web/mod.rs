//! The operator console: a web page served by the hub (axum), updated over a WebSocket.
//!
//! - [`view`]: the fleet's live picture kept from Zenoh, and its JSON messages.
//! - [`client`]: one browser's WebSocket: the picture pushed, the operator's requests carried
//!   to the hub as that operator.
//! - [`users`]: who may sign in (the fleet's user/password dictionary).
//!
//! The page itself (`operator-hub/web/`: HTML, CSS, JavaScript, no framework, nothing fetched
//! from elsewhere) is compiled into the binary.

pub mod client;
pub mod users;
pub mod view;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use axum::Router;
use axum::extract::{State, WebSocketUpgrade};
use axum::http::header;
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
        }
    }

    /// Checks a sign-in; the session to speak as this operator.
    async fn sign_in(&self, name: &str, password: &str) -> Result<Session, String> {
        if !schemas::keys::valid_name(name) {
            return Err(format!(
                "{name:?} cannot be an operator name (letters, digits, '-' and '_')"
            ));
        }
        if let Some(users) = &self.users
            && !users.check(name, password)
        {
            return Err("unknown operator or wrong password".into());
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
        let config =
            fleet_net::client_config_like(&like, &how.endpoints).map_err(|e| e.to_string())?;
        fleet_net::open(config)
            .await
            .map_err(|e| format!("the fleet's router refused {name}: {e}"))
    }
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

async fn asset(content_type: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, content_type)], body).into_response()
}

async fn websocket(ws: WebSocketUpgrade, State(console): State<Arc<Console>>) -> Response {
    ws.on_upgrade(move |socket| client::run(socket, console))
}

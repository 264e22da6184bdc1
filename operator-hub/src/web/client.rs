//! One browser's WebSocket: the fleet's picture pushed as it changes, and the operator's
//! requests (sign in, say, stop, stop all) carried to the hub as that operator.
//!
//! Browser → console, one JSON object a message:
//! `{"type":"sign_in","operator":"alice","password":"…"}`,
//! `{"type":"say","text":"drive to the cone","robot":"husky"}` (`robot` optional),
//! `{"type":"stop","robot":"husky"}`, `{"type":"stop_all"}`.
//! Console → browser: `snapshot` first, then `objects`, `robot`, `tree`, `camera`, `said`,
//! `event`, and for this browser only `signed_in` and `error`.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::ws::{Message, WebSocket};
use futures::{SinkExt, StreamExt};
use schemas::operator::{SayReply, Utterance};
use serde_json::{Value, json};
use tokio::sync::{broadcast, mpsc};
use uuid::Uuid;
use zenoh::Session;

use super::request::{Request, RequestError};
use super::{Console, SignInError};

/// The largest request a browser may send: an utterance of the most bytes the hub takes,
/// escaped as JSON, with room for the rest of the object.
pub const MAX_REQUEST_BYTES: usize = 8 * schemas::operator::MAX_UTTERANCE_BYTES;

/// How long the hub may take to answer an utterance (grounding, then delivery's three tries).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(20);

/// A signed-in operator: the name the hub knows them by and the session that speaks for them.
#[derive(Clone)]
struct Operator {
    name: String,
    session: Session,
}

pub async fn run(socket: WebSocket, console: Arc<Console>) {
    let (mut sink, mut stream) = socket.split();
    let mut updates = console.view.subscribe();
    let (out_tx, mut out_rx) = mpsc::channel::<Value>(64);
    let hello = json!({
        "type": "hello",
        "fleet": console.keys.fleet(),
        "sign_in_needs_password": console.users.is_some(),
    });
    for first in [hello, console.view.snapshot()] {
        if sink.send(text(&first)).await.is_err() {
            return;
        }
    }
    let mut operator: Option<Operator> = None;
    loop {
        let outgoing = tokio::select! {
            _ = console.shutdown.wait() => break,
            message = stream.next() => match message {
                Some(Ok(Message::Text(t))) => {
                    match request(&console, &mut operator, t.as_str(), &out_tx).await {
                        Ok(Some(reply)) => text(&reply),
                        Ok(None) => continue,
                        Err(why) => text(&json!({"type": "error", "text": why.to_string()})),
                    }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => continue,
            },
            update = updates.recv() => match update {
                Ok(m) => Message::Text(m.as_ref().into()),
                // Fell behind the fleet: start again from the whole picture.
                Err(broadcast::error::RecvError::Lagged(_)) => text(&console.view.snapshot()),
                Err(broadcast::error::RecvError::Closed) => break,
            },
            reply = out_rx.recv() => match reply {
                Some(reply) => text(&reply),
                None => continue,
            },
        };
        if sink.send(outgoing).await.is_err() {
            break;
        }
    }
}

fn text(v: &Value) -> Message {
    Message::Text(v.to_string().into())
}

/// Why a request was not acted on, in words for the page.
#[derive(Debug, thiserror::Error)]
pub enum RefusedRequest {
    #[error(transparent)]
    Request(#[from] RequestError),
    #[error(transparent)]
    SignIn(#[from] SignInError),
    #[error("sign in first")]
    NotSignedIn,
}

/// Acts on one request; an immediate answer for this browser, or why it was refused.
/// Utterances are answered later, through `out`, so a slow robot does not hold up the page.
async fn request(
    console: &Console,
    operator: &mut Option<Operator>,
    raw: &str,
    out: &mpsc::Sender<Value>,
) -> Result<Option<Value>, RefusedRequest> {
    let says: Vec<(Option<String>, String)> = match Request::parse(raw)? {
        Request::SignIn {
            operator: name,
            password,
        } => {
            let session = console.sign_in(&name, &password).await?;
            let signed_in = json!({"type": "signed_in", "operator": name});
            *operator = Some(Operator { name, session });
            return Ok(Some(signed_in));
        }
        _ if operator.is_none() => return Err(RefusedRequest::NotSignedIn),
        Request::Say { robot, text } => vec![(robot, text)],
        Request::Stop { robot } => vec![(Some(robot), "stop".into())],
        Request::StopAll => console
            .view
            .alive_robots()
            .into_iter()
            .map(|r| (Some(r), "stop".to_string()))
            .collect(),
    };
    let Some(op) = operator.clone() else {
        return Err(RefusedRequest::NotSignedIn);
    };
    for (robot, text) in says {
        let (hub_say, out) = (console.keys.hub_say(&op.name), out.clone());
        let op = op.clone();
        tokio::spawn(async move {
            let utterance = Utterance {
                utterance_id: Uuid::new_v4(),
                operator: op.name.clone(),
                robot,
                text,
            };
            let answer = fleet_net::wire::get::<Utterance, SayReply>(
                &op.session,
                &hub_say,
                &utterance,
                ANSWER_TIMEOUT,
            )
            .await;
            // The answer itself reaches every browser through the hub's `said` feed; this
            // one hears only what went wrong on the way.
            if let Err(e) = answer {
                let _ = out
                    .send(json!({"type": "error", "text": format!("the hub did not answer: {e}")}))
                    .await;
            }
        });
    }
    Ok(None)
}

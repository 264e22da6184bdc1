//! The hub's text interface, for Zenoh clients that do not link this project (the Python
//! `eclipse-zenoh` package, `z_get`): utterances as plain UTF-8 on
//! `operator/<id>/say` (the selector may name the robot, `?robot=husky`), answered in JSON;
//! robots' words on `operator/<id>/replies` and their states on `robot/<r>/state/json`, in
//! JSON. The key space is documented in docs/zenoh-api.md.

use schemas::keys::Keys;
use schemas::operator::{MAX_UTTERANCE_BYTES, Utterance, UtteranceError};
use serde_json::{Value, json};
use uuid::Uuid;
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::query::Query;

/// Why a text utterance was refused before it reached the hub's dialogue.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TextError {
    #[error("the payload is not UTF-8 text: {0}")]
    NotText(String),
    #[error("the utterance is empty")]
    Empty,
    #[error("the key names no operator: {0}")]
    NoOperator(String),
    #[error(transparent)]
    Refused(#[from] UtteranceError),
}

/// The utterance a text query carries.
pub fn utterance(keys: &Keys, query: &Query) -> Result<Utterance, TextError> {
    let key = query.key_expr().as_str();
    // The operator is who the key says (a wildcard or a name that cannot be one is refused),
    // never what a payload claims.
    let operator = keys
        .operator_from_key(key)
        // A key of any length may arrive: name no more of it than a reader needs.
        .ok_or_else(|| TextError::NoOperator(key.chars().take(120).collect()))?
        .to_string();
    // Bounded before any work on it.
    if let Some(p) = query.payload()
        && p.len() > MAX_UTTERANCE_BYTES
    {
        return Err(UtteranceError::TooLong(p.len()).into());
    }
    let text = match query.payload() {
        Some(p) => p
            .try_to_string()
            .map_err(|e| TextError::NotText(e.to_string()))?
            .trim()
            .to_string(),
        None => String::new(),
    };
    if text.is_empty() {
        return Err(TextError::Empty);
    }
    let robot = query
        .parameters()
        .get("robot")
        .map(str::to_string)
        .filter(|r| !r.is_empty());
    let utterance = Utterance {
        utterance_id: Uuid::new_v4(),
        operator,
        robot,
        text,
    };
    utterance.check()?;
    Ok(utterance)
}

/// Answers a text query with `value` as JSON.
pub async fn reply(query: &Query, value: &Value) {
    let result = query
        .reply(query.key_expr().clone(), value.to_string())
        .encoding(Encoding::APPLICATION_JSON)
        .await;
    if let Err(e) = result {
        tracing::warn!("text reply on {}: {e}", query.key_expr());
    }
}

/// Answers a text query with an error, as JSON.
pub async fn reply_err(query: &Query, error: &TextError) {
    let body = json!({"type": "error", "text": error.to_string()}).to_string();
    if let Err(e) = query
        .reply_err(body)
        .encoding(Encoding::APPLICATION_JSON)
        .await
    {
        tracing::debug!("text error reply on {}: {e}", query.key_expr());
    }
}

/// Publishes `value` as JSON on `key`; a failure is logged, the Rust interface still has it.
pub async fn publish(session: &Session, key: &str, value: &Value) {
    if let Err(e) = session
        .put(key, value.to_string())
        .encoding(Encoding::APPLICATION_JSON)
        .await
    {
        tracing::warn!("JSON on {key} lost: {e}");
    }
}

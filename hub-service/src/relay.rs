//! Telling an operator what a robot said: the one place a reply leaves the hub, on the Rust
//! key (`operator/<op>/events`, postcard) and the JSON one (`operator/<op>/replies`). The
//! hub's event loop and the corrections both end here, so neither depends on the other.

use fleet_net::wire;
use schemas::keys::Keys;
use schemas::operator::OperatorEvent;
use zenoh::Session;

use crate::{json, text_api};

/// Tells `operator` what a robot said, on the Rust and the JSON interface. A reply that
/// cannot be sent is logged: the operator's console shows the robot's state regardless.
pub async fn relay(session: &Session, keys: &Keys, operator: &str, event: &OperatorEvent) {
    if let Err(e) = wire::put(session, &keys.operator_events(operator), event).await {
        tracing::error!("reply to {operator} lost: {e}");
    }
    text_api::publish(
        session,
        &keys.operator_replies(operator),
        &json::event(event),
    )
    .await;
}

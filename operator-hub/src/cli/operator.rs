//! The operator's commands against a running fleet: `say`, `robots` and `world`, each on a
//! client session of its own, closed when done.

use fleet_net::{Mode, NetArgs};
use operator_hub::console::{self, SayOptions};
use operator_hub::{roster, world_cli};

/// `say`: one utterance; the exit code says how its mission ended.
pub async fn say(net: &NetArgs, options: &SayOptions, text: &[String]) -> anyhow::Result<i32> {
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    let outcome = console::say(
        &session,
        &net.keys(),
        options,
        &text.join(" "),
        &mut std::io::stdout(),
    )
    .await?;
    let _ = session.close().await;
    Ok(outcome.exit_code())
}

/// `robots`: the roster.
pub async fn robots(net: &NetArgs, json: bool) -> anyhow::Result<i32> {
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    roster::print(&session, &net.keys(), json, &mut std::io::stdout()).await?;
    let _ = session.close().await;
    Ok(0)
}

/// `world`: the world model's objects.
pub async fn world(net: &NetArgs, json: bool) -> anyhow::Result<i32> {
    let session = fleet_net::open(net.to_config(Mode::Client)?).await?;
    let printed = world_cli::print(&session, &net.keys(), json, &mut std::io::stdout()).await;
    let _ = session.close().await;
    printed.map(|()| 0)
}

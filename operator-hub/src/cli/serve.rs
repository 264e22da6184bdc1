//! `operator-hub serve`: the hub with its world model and grounding (and the web console)
//! as the fleet's router, until a signal or until one of them stops.

use std::path::PathBuf;
use std::time::Duration;

use fleet_net::{Mode, NetArgs, Shutdown};
use operator_hub::embedded::Services;
use operator_hub::web::WebArgs;
use scenario::Scenario;

/// What `serve` is given besides the network flags.
pub struct ServeArgs {
    pub map: Option<PathBuf>,
    pub db: Option<PathBuf>,
    pub site: Option<PathBuf>,
    pub web: WebArgs,
}

pub async fn run(net: &NetArgs, args: ServeArgs) -> anyhow::Result<i32> {
    let initial = match &args.map {
        Some(path) => Scenario::load(path)?.map_knowledge(),
        None => Vec::new(),
    };
    let shutdown = Shutdown::on_signals();
    let (router, mut services) = Services::start_router(net, shutdown.clone()).await?;
    services.start_world_model(initial, args.db).await?;
    services.start_grounding_at(args.site.as_deref()).await?;
    services.start_hub(router);
    let console = services.start_console(&args.web).await?;
    let how = match net.mode {
        None | Some(Mode::Router) => "listening on",
        Some(_) => "connected through",
    };
    eprintln!(
        "operator-hub: fleet {:?} {how} {}",
        net.keys().fleet(),
        services.endpoints().join(", ")
    );
    if let Some(addr) = console {
        eprintln!("operator-hub: web console on http://{addr}");
    }
    tokio::select! {
        _ = shutdown.wait() => {}
        exit = services.next_exit() => {
            if let Some((name, Err(e))) = exit {
                services.stop(Duration::from_secs(2)).await;
                return Err(e.context(format!("{name} stopped")));
            }
        }
    }
    services.stop(Duration::from_secs(2)).await;
    Ok(0)
}

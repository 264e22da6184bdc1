//! `operator-hub router-config`: a `zenohd` configuration admitting only the fleet's
//! identities, each to its own keys (`hub_service::acl`), printed as JSON.

use anyhow::bail;
use fleet_net::NetArgs;
use hub_service::acl;

/// Prints the configuration; every user name is checked first.
pub fn run(
    net: &NetArgs,
    endpoints: &[String],
    dictionary: &str,
    ids: acl::Identities,
) -> anyhow::Result<i32> {
    for name in ids
        .robots
        .iter()
        .chain(&ids.operators)
        .chain(&ids.hub)
        .chain(&ids.sims)
    {
        if let Err(e) = schemas::keys::check_name(name) {
            bail!("{name:?} cannot be a user name: {e}");
        }
    }
    let config = acl::router_config(&net.keys(), &ids, endpoints, dictionary);
    println!("{}", serde_json::to_string_pretty(&config)?);
    Ok(0)
}

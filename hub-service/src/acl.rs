//! `operator-hub router-config`: the `zenohd` configuration that lets only the fleet's own
//! identities in, each to its own keys (docs/security.md). Users and passwords come from a
//! dictionary file (`user:password` a line); access control denies by default and allows:
//! the hub everything of the fleet; each robot its own keys, the world model's queries and
//! change feed, and its own edits of the world (`world/edit/robot/<r>`); the simulator the robots' sensor and arm keys; each operator the hub's
//! `say` and roster, its own replies, the robots' states and who is alive. Every key comes
//! from `schemas::keys`.

use schemas::keys::Keys;
use serde_json::{Value, json};

/// Who may use the fleet, by role.
#[derive(Debug, Clone, Default)]
pub struct Identities {
    pub hub: Vec<String>,
    pub robots: Vec<String>,
    pub sims: Vec<String>,
    pub operators: Vec<String>,
}

const ALL: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

fn rule(id: &str, messages: &[&str], flows: &[&str], keys: Vec<String>) -> Value {
    json!({"id": id, "messages": messages, "flows": flows, "permission": "allow", "key_exprs": keys})
}

fn with_advanced(scopes: Vec<String>) -> Vec<String> {
    let adv: Vec<String> = scopes.iter().map(|s| Keys::advanced_under(s)).collect();
    scopes.into_iter().chain(adv).collect()
}

/// The access-control section for `ids` in `keys`'s fleet.
pub fn access_control(keys: &Keys, ids: &Identities) -> Value {
    let both = ["ingress", "egress"];
    let mut rules = vec![rule(
        "hub-all",
        &ALL,
        &both,
        with_advanced(vec![keys.all()]),
    )];
    let mut subjects = vec![];
    let mut policies = vec![];
    if !ids.hub.is_empty() {
        subjects.push(json!({"id": "hub", "usernames": ids.hub}));
        policies.push(json!({"id": "hub", "rules": ["hub-all"], "subjects": ["hub"]}));
    }
    for robot in &ids.robots {
        let own = format!("robot-{robot}-own");
        rules.push(rule(
            &own,
            &ALL,
            &both,
            with_advanced(vec![
                keys.robot_scope(robot),
                keys.alive("robot", robot),
                keys.health("robot", robot),
            ]),
        ));
        // Its own edits of the world model (where it set an object down, what it measured);
        // `world/edit` itself is the hub's.
        rules.push(rule(
            &format!("robot-{robot}-edits"),
            &["query"],
            &["ingress"],
            vec![keys.world_edit_by(robot)],
        ));
        subjects.push(json!({"id": format!("robot-{robot}"), "usernames": [robot]}));
        policies.push(json!({
            "id": format!("robot-{robot}"),
            "rules": [
                own,
                format!("robot-{robot}-edits"),
                "robot-world-ask",
                "robot-world-listen",
                "robot-world-hear",
                "robot-listeners",
            ],
            "subjects": [format!("robot-{robot}")],
        }));
    }
    // A client publishes only what someone subscribes to, and learns of subscribers from its
    // router: robots (and the simulator) must be told of the hub's, the world model's and the
    // consoles' subscriptions to `robot/*/…`, though the data of other robots stays theirs.
    rules.push(rule(
        "robot-listeners",
        &["declare_subscriber"],
        &["egress"],
        with_advanced(vec![keys.robots_scope()]),
    ));
    // Robots ask the world model and hear its feed; they never speak for it, and edit it
    // only on their own keys (above).
    rules.push(rule(
        "robot-world-ask",
        &["query"],
        &["ingress"],
        vec![keys.world_query()],
    ));
    rules.push(rule(
        "robot-world-listen",
        &["declare_subscriber"],
        &["ingress"],
        vec![keys.world_scope()],
    ));
    rules.push(rule(
        "robot-world-hear",
        &["put", "reply"],
        &["egress"],
        vec![keys.world_scope()],
    ));
    if !ids.sims.is_empty() {
        rules.push(rule(
            "sim",
            &ALL,
            &both,
            vec![
                keys.sim_scope(),
                keys.sim_truth(),
                keys.alive("sim", "*"),
                keys.health("sim", "*"),
            ],
        ));
        subjects.push(json!({"id": "sim", "usernames": ids.sims}));
        policies
            .push(json!({"id": "sim", "rules": ["sim", "robot-listeners"], "subjects": ["sim"]}));
    }
    for op in &ids.operators {
        let asks = vec![
            keys.hub_say(op),
            keys.hub_roster(),
            keys.hub_robots_json(),
            keys.operator_say_text(op),
            keys.world_query(),
        ];
        let hears = vec![
            keys.operator_scope(op),
            keys.robot_state_all(),
            keys.robot_state_json("*"),
        ];
        let id = format!("operator-{op}");
        rules.push(rule(
            &format!("{id}-ask"),
            &["query"],
            &["ingress"],
            asks.clone(),
        ));
        rules.push(rule(
            &format!("{id}-answers"),
            &["reply"],
            &["egress"],
            asks,
        ));
        rules.push(rule(
            &format!("{id}-listen"),
            &["declare_subscriber"],
            &["ingress"],
            hears.clone(),
        ));
        rules.push(rule(&format!("{id}-hear"), &["put"], &["egress"], hears));
        rules.push(rule(
            &format!("{id}-alive"),
            &[
                "liveliness_query",
                "declare_liveliness_subscriber",
                "liveliness_token",
                "reply",
            ],
            &both,
            vec![keys.alive_scope()],
        ));
        subjects.push(json!({"id": id, "usernames": [op]}));
        policies.push(json!({
            "id": id,
            "rules": [format!("{id}-ask"), format!("{id}-answers"), format!("{id}-listen"), format!("{id}-hear"), format!("{id}-alive")],
            "subjects": [id],
        }));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// A whole `zenohd` configuration: listen on `listen`, authenticate against `dictionary`,
/// enforce [`access_control`], no multicast scouting.
pub fn router_config(keys: &Keys, ids: &Identities, listen: &[String], dictionary: &str) -> Value {
    json!({
        "mode": "router",
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": false}},
        "transport": {"auth": {"usrpwd": {"dictionary_file": dictionary}}},
        "access_control": access_control(keys, ids),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_robot_gets_its_own_keys_and_operators_the_hub_s_say() {
        let keys = Keys::new("f");
        let ids = Identities {
            hub: vec!["hub".into()],
            robots: vec!["husky".into(), "ur5".into()],
            sims: vec!["sim".into()],
            operators: vec!["alice".into()],
        };
        let acl = access_control(&keys, &ids);
        assert_eq!(acl["default_permission"], "deny");
        let rule = |id: &str| {
            acl["rules"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["id"] == id)
                .cloned()
                .unwrap_or_else(|| panic!("no rule {id}"))
        };
        let husky = rule("robot-husky-own").to_string();
        assert!(husky.contains("fleet/f/robot/husky/**"));
        assert!(husky.contains("fleet/f/robot/husky/**/@adv/**"));
        assert!(!husky.contains("ur5"));
        assert!(
            rule("operator-alice-ask")
                .to_string()
                .contains("fleet/f/hub/say")
        );
        // A robot edits the world model only on its own key; world/edit is the hub's.
        assert_eq!(
            rule("robot-world-ask")["key_exprs"],
            json!(["fleet/f/world/query"])
        );
        assert_eq!(
            rule("robot-husky-edits")["key_exprs"],
            json!(["fleet/f/world/edit/robot/husky"])
        );
        let policies = acl["policies"].to_string();
        assert!(policies.contains("robot-ur5") && policies.contains("operator-alice"));
    }
}

//! Whether a process's Zenoh configuration lets other machines in, and whether it checks who
//! they are. A session that listens beyond loopback with no logins lets anyone who can reach
//! it command the robots, so it is refused unless the operator says `--insecure`
//! (docs/security.md, "Listening beyond this machine").

use serde_json::Value;

use crate::WireError;

/// What a configuration exposes, read back from the final [`zenoh::Config`] (so a
/// `--config` file, `--cfg` pairs and zenoh's own defaults all count).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exposure {
    /// Listening endpoints reachable from other machines.
    pub beyond_loopback: Vec<String>,
    /// Connecting sessions must log in (a user/password dictionary, or mutual TLS on every
    /// exposed endpoint).
    pub logins: bool,
    /// Access control is on (each login held to its own keys).
    pub access_control: bool,
}

impl Exposure {
    pub fn of(config: &zenoh::Config) -> Self {
        let json = |key: &str| -> Value {
            config
                .get_json(key)
                .ok()
                .and_then(|s| serde_json::from_str(&s).ok())
                .unwrap_or(Value::Null)
        };
        let mode = json("mode");
        let mode = mode.as_str().unwrap_or("peer");
        let listen = json("listen/endpoints");
        // Mode-dependent values are an object keyed by mode; zenoh's defaults are (a router
        // on tcp/[::]:7447, a peer on tcp/[::]:0).
        let listen = match &listen {
            Value::Object(by_mode) => by_mode.get(mode).cloned().unwrap_or(Value::Null),
            other => other.clone(),
        };
        let beyond_loopback: Vec<String> = listen
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
            .filter(|e| !is_loopback(e))
            .map(str::to_string)
            .collect();
        let dictionary = !json("transport/auth/usrpwd/dictionary_file").is_null();
        let mtls = json("transport/link/tls/enable_mtls") == Value::Bool(true)
            && beyond_loopback
                .iter()
                .all(|e| e.starts_with("tls/") || e.starts_with("quic/"));
        Self {
            beyond_loopback,
            logins: dictionary || mtls,
            access_control: json("access_control/enabled") == Value::Bool(true),
        }
    }

    /// Refuses a configuration that listens beyond loopback without logins and access
    /// control, unless `insecure`.
    pub fn check(&self, insecure: bool) -> Result<(), WireError> {
        if self.beyond_loopback.is_empty() || insecure || (self.logins && self.access_control) {
            return Ok(());
        }
        let missing = match (self.logins, self.access_control) {
            (false, false) => "no logins and no access control",
            (false, true) => "no logins",
            _ => "no access control (any login could speak for any robot or operator)",
        };
        Err(WireError::Config(format!(
            "this process would listen on {} (reachable from other machines) with {missing}: \
             anyone who reaches it could command the robots. Write a configuration with logins \
             and access control (`operator-hub router-config ... > fleet.json5`, then \
             `--config fleet.json5`), or listen on loopback only and let a `zenohd` so \
             configured carry the fleet; `--insecure` lets anyone in (a closed lab network only). \
             See docs/security.md.",
            self.beyond_loopback.join(", ")
        )))
    }
}

/// An endpoint only this machine can reach: a loopback address or a local socket.
pub fn is_loopback(endpoint: &str) -> bool {
    // <protocol>/<address>[?metadata][#config]
    let Some((protocol, rest)) = endpoint.split_once('/') else {
        return false;
    };
    if protocol.starts_with("unixsock") || protocol == "unixpipe" {
        return true;
    }
    let address = rest.split(['?', '#']).next().unwrap_or_default();
    let host = match address.rsplit_once(':') {
        Some((host, _port)) => host,
        None => address,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.eq_ignore_ascii_case("localhost") {
        return true;
    }
    host.parse::<std::net::IpAddr>()
        .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(pairs: &[(&str, &str)]) -> zenoh::Config {
        let mut c = zenoh::Config::default();
        for (k, v) in pairs {
            c.insert_json5(k, v).expect("valid test config");
        }
        c
    }

    #[test]
    fn loopback_is_told_from_every_other_address() {
        for local in [
            "tcp/127.0.0.1:7447",
            "tcp/127.1.2.3:0",
            "tcp/[::1]:7447",
            "tcp/localhost:7447",
            "tls/localhost:7447#iface=lo",
            "unixsock-stream//tmp/fleet.sock",
        ] {
            assert!(is_loopback(local), "{local}");
        }
        for open in [
            "tcp/0.0.0.0:7447",
            "tcp/[::]:0",
            "tcp/10.0.0.1:7447",
            "tls/router.site1:7447",
            "udp/192.168.1.2:7447",
            "vsock/VMADDR_CID_ANY:7447",
            "garbage",
        ] {
            assert!(!is_loopback(open), "{open}");
        }
    }

    #[test]
    fn listening_beyond_loopback_needs_logins_and_access_control_or_insecure() {
        let open = config(&[
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/0.0.0.0:7447"]"#),
        ]);
        let exposure = Exposure::of(&open);
        assert_eq!(exposure.beyond_loopback, vec!["tcp/0.0.0.0:7447"]);
        let refusal = exposure.check(false).expect_err("refused").to_string();
        assert!(
            refusal.contains("tcp/0.0.0.0:7447") && refusal.contains("--insecure"),
            "{refusal}"
        );
        assert!(exposure.check(true).is_ok());
        // Logins alone are not enough: any login could then speak for any robot.
        let logins = config(&[
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/0.0.0.0:7447"]"#),
            ("transport/auth/usrpwd/dictionary_file", r#""/etc/users""#),
        ]);
        let refusal = Exposure::of(&logins).check(false).expect_err("refused");
        assert!(refusal.to_string().contains("no access control"));
        let guarded = config(&[
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/0.0.0.0:7447"]"#),
            ("transport/auth/usrpwd/dictionary_file", r#""/etc/users""#),
            ("access_control/enabled", "true"),
        ]);
        assert!(Exposure::of(&guarded).check(false).is_ok());
        // Loopback only is fine as it is.
        let local = config(&[
            ("mode", r#""router""#),
            ("listen/endpoints", r#"["tcp/127.0.0.1:7447"]"#),
        ]);
        assert!(Exposure::of(&local).check(false).is_ok());
        // A client listens nowhere; a peer left to zenoh's default listens on every address.
        assert!(
            Exposure::of(&config(&[("mode", r#""client""#)]))
                .check(false)
                .is_ok()
        );
        let peer = Exposure::of(&config(&[("mode", r#""peer""#)]));
        assert_eq!(peer.beyond_loopback, vec!["tcp/[::]:0"]);
        assert!(peer.check(false).is_err());
    }

    #[test]
    fn mutual_tls_counts_as_logins_only_on_tls_endpoints() {
        let mtls = |endpoint: &str| {
            Exposure::of(&config(&[
                ("mode", r#""router""#),
                ("listen/endpoints", &format!(r#"["{endpoint}"]"#)),
                ("transport/link/tls/enable_mtls", "true"),
                ("access_control/enabled", "true"),
            ]))
        };
        assert!(mtls("tls/0.0.0.0:7447").logins);
        assert!(!mtls("tcp/0.0.0.0:7447").logins);
    }
}

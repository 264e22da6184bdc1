//! The fleet over TLS (issue 9): a real `zenohd` listening only on a `tls/` endpoint with
//! mutual TLS, the hub, the simulator and a robot agent as its clients, each proving who it
//! is with a certificate from the fleet's CA, as docs/security.md configures them. A session
//! without a certificate, with one from another CA, or speaking plain TCP is refused.
//!
//! Certificates are made for the test with `openssl` (P-256, valid two days).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use anyhow::{Context, ensure};
use fleet_tests::*;

/// A directory of keys and certificates, removed on drop.
struct Pki {
    dir: PathBuf,
}

impl Drop for Pki {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn openssl(dir: &Path, args: &[&str]) -> anyhow::Result<()> {
    let out = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .context("running openssl (is it installed?)")?;
    ensure!(
        out.status.success(),
        "openssl {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(())
}

impl Pki {
    fn new(tag: &str) -> anyhow::Result<Pki> {
        let dir = std::env::temp_dir().join(unique_fleet(tag));
        std::fs::create_dir_all(&dir)?;
        let pki = Pki { dir };
        pki.ca("ca")?;
        pki.ca("other-ca")?;
        Ok(pki)
    }

    fn path(&self, file: &str) -> String {
        self.dir.join(file).display().to_string()
    }

    fn ca(&self, name: &str) -> anyhow::Result<()> {
        openssl(
            &self.dir,
            &[
                "req",
                "-x509",
                "-newkey",
                "ec",
                "-pkeyopt",
                "ec_paramgen_curve:prime256v1",
                "-nodes",
                "-days",
                "2",
                "-subj",
                &format!("/CN=fleet test {name}"),
                "-keyout",
                &format!("{name}-key.pem"),
                "-out",
                &format!("{name}.pem"),
            ],
        )
    }

    /// A certificate for `name` signed by `ca`, valid for `localhost`.
    fn issue(&self, ca: &str, name: &str) -> anyhow::Result<()> {
        openssl(
            &self.dir,
            &[
                "req",
                "-newkey",
                "ec",
                "-pkeyopt",
                "ec_paramgen_curve:prime256v1",
                "-nodes",
                "-subj",
                &format!("/CN={name}"),
                "-keyout",
                &format!("{name}-key.pem"),
                "-out",
                &format!("{name}.csr"),
            ],
        )?;
        let ext = self.dir.join(format!("{name}.ext"));
        std::fs::write(&ext, "subjectAltName=DNS:localhost,IP:127.0.0.1\n")?;
        openssl(
            &self.dir,
            &[
                "x509",
                "-req",
                "-in",
                &format!("{name}.csr"),
                "-CA",
                &format!("{ca}.pem"),
                "-CAkey",
                &format!("{ca}-key.pem"),
                "-CAcreateserial",
                "-days",
                "2",
                "-extfile",
                &format!("{name}.ext"),
                "-out",
                &format!("{name}.pem"),
            ],
        )
    }

    /// The zenoh configuration of a process connecting with `name`'s certificate (none for
    /// `None`), trusting the fleet's CA.
    fn client_config(&self, name: Option<&str>) -> anyhow::Result<PathBuf> {
        let mut tls = serde_json::json!({ "root_ca_certificate": self.path("ca.pem") });
        if let Some(name) = name {
            tls["connect_certificate"] = self.path(&format!("{name}.pem")).into();
            tls["connect_private_key"] = self.path(&format!("{name}-key.pem")).into();
            // Without it zenoh's client does not present its certificate.
            tls["enable_mtls"] = true.into();
        }
        let config = serde_json::json!({ "transport": { "link": { "tls": tls } } });
        let path = self
            .dir
            .join(format!("{}.json5", name.unwrap_or("anonymous")));
        std::fs::write(&path, config.to_string())?;
        Ok(path)
    }
}

fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// `operator-hub ARGS` as an operator holding `config`'s certificate.
fn operator(
    fleet: &str,
    router: &str,
    config: &Path,
    args: &[&str],
) -> anyhow::Result<std::process::Output> {
    let mut cmd = Command::new(bin("operator-hub")?);
    cmd.args(net_flags(fleet, Some(router)))
        .args(["--mode", "client", "--config"])
        .arg(config)
        .args(args)
        .current_dir(workspace());
    run_bounded(cmd, Duration::from_secs(60))
}

#[test]
fn the_fleet_runs_over_mutual_tls_and_refuses_sessions_without_a_fleet_certificate()
-> anyhow::Result<()> {
    let zenohd = zenohd()?;
    let pki = Pki::new("tls")?;
    for name in ["router", "hub", "sim", "husky", "alice"] {
        pki.issue("ca", name)?;
    }
    pki.issue("other-ca", "mallory")?;

    let fleet = unique_fleet("tls");
    let port = free_port()?;
    let router = format!("tls/localhost:{port}");
    let router_config = pki.dir.join("router.json5");
    std::fs::write(
        &router_config,
        serde_json::json!({
            "mode": "router",
            "listen": { "endpoints": [router] },
            "scouting": { "multicast": { "enabled": false } },
            "transport": { "link": { "tls": {
                "listen_certificate": pki.path("router.pem"),
                "listen_private_key": pki.path("router-key.pem"),
                "root_ca_certificate": pki.path("ca.pem"),
                "enable_mtls": true,
            } } },
        })
        .to_string(),
    )?;
    let mut cmd = Command::new(&zenohd);
    cmd.arg("--config").arg(&router_config);
    let mut router_proc = Proc::spawn_all_output("zenohd", cmd)?;
    router_proc.wait_for_line("Zenoh can be reached at", Duration::from_secs(10))?;

    let one_cone = scenario("one-cone.toml");
    let one_cone = one_cone.to_str().context("scenario path")?;
    let service = |binary: &str, who: &str, args: &[&str]| -> anyhow::Result<Proc> {
        let mut cmd = Command::new(bin(binary)?);
        cmd.args(net_flags(&fleet, Some(&router)))
            .args(["--mode", "client", "--config"])
            .arg(pki.client_config(Some(who))?)
            .args(args);
        Proc::spawn(binary, cmd)
    };
    let _hub = service("operator-hub", "hub", &["serve", "--map", one_cone])?;
    let _sim = service(
        "sim-fleet",
        "sim",
        &["--scenario", one_cone, "--speed", "2"],
    )?;
    let _agent = service(
        "robot-agent",
        "husky",
        &["--name", "husky", "--platform", "husky"],
    )?;

    let alice = pki.client_config(Some("alice"))?;
    eventually(
        Duration::from_secs(30),
        "husky on the roster over TLS",
        || {
            let out = operator(&fleet, &router, &alice, &["robots", "--json"]).ok()?;
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            text.contains("\"robot\":\"husky\"").then_some(text)
        },
    )?;
    let out = eventually(Duration::from_secs(60), "husky to reach the cone", || {
        let out = operator(
            &fleet,
            &router,
            &alice,
            &["say", "--json", "husky, drive to the cone"],
        )
        .ok()?;
        out.status.success().then_some(out)
    })?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(text.contains("I reached the cone."), "{text}");

    // Refused at the TLS handshake: no certificate, another CA's certificate, plain TCP.
    let anonymous = pki.client_config(None)?;
    let mallory = pki.client_config(Some("mallory"))?;
    for (who, config, endpoint) in [
        ("no certificate", &anonymous, router.clone()),
        ("another CA's certificate", &mallory, router.clone()),
        ("plain TCP", &alice, format!("tcp/127.0.0.1:{port}")),
    ] {
        let out = operator(&fleet, &endpoint, config, &["robots", "--json"])?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            !out.status.success() && !stdout.contains("husky"),
            "a session with {who} was let in: {stdout}"
        );
    }
    Ok(())
}

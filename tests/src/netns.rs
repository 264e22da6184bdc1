//! Test hosts in Linux network namespaces: each host its own namespace with one interface
//! and address, all joined by a bridge in a `core` namespace (where the router runs), so
//! traffic between hosts crosses links a test can cut. Everything is created under a name
//! unique to the test and removed when the [`Lab`] is dropped, also when the test fails.
//! Needs root (CAP_NET_ADMIN) and `ip` from iproute2; nothing outside the lab's namespaces
//! is touched.

use std::process::Command;

use anyhow::{Context, bail};

/// A set of hosts on one bridged network, `10.<net>.0.0/24`.
pub struct Lab {
    prefix: String,
    net: u8,
    hosts: Vec<Host>,
}

/// One host of a [`Lab`].
#[derive(Debug, Clone)]
pub struct Host {
    /// The namespace.
    pub ns: String,
    pub addr: String,
    /// The host's port on the bridge, in the core namespace: down is a cut cable.
    port: String,
}

fn ip(args: &[&str]) -> anyhow::Result<()> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .with_context(|| format!("running ip {}", args.join(" ")))?;
    if !out.status.success() {
        bail!(
            "ip {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}

/// Turns off checksum and segmentation offloads on `devices` of namespace `ns` (ethtool).
fn no_offloads(ns: &str, devices: &[&str]) -> anyhow::Result<()> {
    for dev in devices {
        let out = Command::new("ip")
            .args(["netns", "exec", ns, "ethtool", "-K", dev])
            .args([
                "tx", "off", "rx", "off", "gso", "off", "tso", "off", "gro", "off",
            ])
            .output()
            .context("running ethtool (scripts/install-test-deps installs it)")?;
        // ethtool fails for the features a device does not have; what matters is `tx off`.
        let check = Command::new("ip")
            .args(["netns", "exec", ns, "ethtool", "-k", dev])
            .output()?;
        let features = String::from_utf8_lossy(&check.stdout);
        if features.contains("tx-checksumming: on") {
            bail!(
                "{dev}: checksum offload still on: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
    }
    Ok(())
}

impl Lab {
    /// A lab whose core namespace holds the bridge at `10.<net>.0.1`. `tag` names it.
    pub fn new(tag: &str) -> anyhow::Result<Lab> {
        let id = std::process::id() % 100_000;
        let prefix = format!("fl{id}{tag}");
        // One /24 per lab, from the process id and the tag, so parallel labs do not clash.
        let net = 100 + ((id as usize + tag.bytes().map(usize::from).sum::<usize>()) % 100) as u8;
        let lab = Lab {
            prefix,
            net,
            hosts: Vec::new(),
        };
        let core = lab.core();
        ip(&["netns", "add", &core]).context("creating a network namespace (root needed)")?;
        ip(&["-n", &core, "link", "set", "lo", "up"])?;
        ip(&["-n", &core, "link", "add", "br0", "type", "bridge"])?;
        let addr = format!("10.{}.0.1/24", lab.net);
        ip(&["-n", &core, "addr", "add", &addr, "dev", "br0"])?;
        ip(&["-n", &core, "link", "set", "br0", "up"])?;
        Ok(lab)
    }

    /// The core namespace, where the bridge (and the router) are.
    pub fn core(&self) -> String {
        format!("{}-core", self.prefix)
    }

    /// The core's address on the lab network.
    pub fn core_addr(&self) -> String {
        format!("10.{}.0.1", self.net)
    }

    /// Adds host `name` at the next address.
    pub fn host(&mut self, name: &str) -> anyhow::Result<Host> {
        let n = self.hosts.len() + 2;
        let ns = format!("{}-{name}", self.prefix);
        // Interface names are at most 15 bytes.
        let port = format!("p{}{}", self.net, n);
        let inside = format!("e{}{}", self.net, n);
        ip(&["netns", "add", &ns])?;
        ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        ip(&[
            "-n",
            &ns,
            "link",
            "add",
            &inside,
            "type",
            "veth",
            "peer",
            "name",
            &port,
            "netns",
            &self.core(),
        ])?;
        ip(&["-n", &ns, "link", "set", &inside, "name", "eth0"])?;
        let addr = format!("10.{}.0.{n}", self.net);
        ip(&[
            "-n",
            &ns,
            "addr",
            "add",
            &format!("{addr}/24"),
            "dev",
            "eth0",
        ])?;
        ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
        ip(&["-n", &self.core(), "link", "set", &port, "master", "br0"])?;
        ip(&["-n", &self.core(), "link", "set", &port, "up"])?;
        let host = Host { ns, addr, port };
        self.hosts.push(host.clone());
        Ok(host)
    }

    /// Adds host `name` whose cable runs through a namespace of its own, the link, where a
    /// program can carry frames between its two ends (`impair`): host `eth0` ↔ `la` in the
    /// link, `lb` in the link ↔ the host's port on the bridge. Until something forwards,
    /// the host is cut off. Returns the host and the link's namespace.
    pub fn host_behind_link(&mut self, name: &str) -> anyhow::Result<(Host, String)> {
        let n = self.hosts.len() + 2;
        let ns = format!("{}-{name}", self.prefix);
        let link = format!("{}-{name}-link", self.prefix);
        let port = format!("p{}{}", self.net, n);
        let (inside, la, lb) = (
            format!("e{}{}", self.net, n),
            format!("a{}{}", self.net, n),
            format!("b{}{}", self.net, n),
        );
        ip(&["netns", "add", &ns])?;
        ip(&["netns", "add", &link])?;
        // Registered now, so a failure below still removes both.
        self.hosts.push(Host {
            ns: link.clone(),
            addr: String::new(),
            port: String::new(),
        });
        ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        ip(&["-n", &link, "link", "set", "lo", "up"])?;
        ip(&[
            "-n", &ns, "link", "add", &inside, "type", "veth", "peer", "name", &la, "netns", &link,
        ])?;
        ip(&[
            "-n",
            &link,
            "link",
            "add",
            &lb,
            "type",
            "veth",
            "peer",
            "name",
            &port,
            "netns",
            &self.core(),
        ])?;
        ip(&["-n", &ns, "link", "set", &inside, "name", "eth0"])?;
        let addr = format!("10.{}.0.{n}", self.net);
        ip(&[
            "-n",
            &ns,
            "addr",
            "add",
            &format!("{addr}/24"),
            "dev",
            "eth0",
        ])?;
        ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
        for end in [&la, &lb] {
            ip(&["-n", &link, "link", "set", end, "up"])?;
        }
        ip(&["-n", &self.core(), "link", "set", &port, "master", "br0"])?;
        ip(&["-n", &self.core(), "link", "set", &port, "up"])?;
        // Frames crossing a program must be whole: no checksums left to the hardware, no
        // segments merged or split on the way.
        no_offloads(&ns, &["eth0"])?;
        no_offloads(&link, &[&la, &lb])?;
        no_offloads(&self.core(), &[&port, "br0"])?;
        let host = Host { ns, addr, port };
        self.hosts.push(host.clone());
        Ok((host, link))
    }

    /// The two ends, in the link's namespace, of a host added by [`Lab::host_behind_link`].
    pub fn link_ends(&self, host: &Host) -> (String, String) {
        let n = host.port.trim_start_matches(&format!("p{}", self.net));
        (format!("a{}{n}", self.net), format!("b{}{n}", self.net))
    }

    /// Cuts the host's cable: its port on the bridge goes down.
    pub fn cut(&self, host: &Host) -> anyhow::Result<()> {
        ip(&["-n", &self.core(), "link", "set", &host.port, "down"])
    }

    /// Plugs the host's cable back in.
    pub fn restore(&self, host: &Host) -> anyhow::Result<()> {
        ip(&["-n", &self.core(), "link", "set", &host.port, "up"])
    }

    /// `program` to run inside namespace `ns` (a host's or the core's).
    pub fn command(ns: &str, program: &std::path::Path) -> Command {
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", ns]).arg(program);
        cmd
    }

    /// Whether this machine can make labs: root and `ip netns`.
    pub fn available() -> anyhow::Result<()> {
        static PROBES: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let probe = format!("flprobe{}-{n}", std::process::id() % 100_000);
        ip(&["netns", "add", &probe]).context("network namespaces are needed (run as root)")?;
        ip(&["netns", "del", &probe])
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        // Deleting a namespace deletes its interfaces, and so the veth pairs.
        for h in &self.hosts {
            let _ = ip(&["netns", "del", &h.ns]);
        }
        let _ = ip(&["netns", "del", &self.core()]);
    }
}

//! Hosts on one machine for the tests across machines: network namespaces joined by `veth`
//! pairs (`ip netns`, root only). The orchestrator's namespace holds a bridge at
//! [`ORCHESTRATOR_ADDR`]; each agent's namespace holds one end of a `veth` pair whose other end
//! is on that bridge. Everything is made under a prefix unique to the test and removed on drop,
//! also when the test fails.

use std::process::{Command, Output};

use crate::ipc::unique_name;

/// The orchestrator's address on the bridge, inside its namespace.
pub const ORCHESTRATOR_ADDR: &str = "10.77.0.1";

/// Network namespaces for one orchestrator and `agents` agent hosts.
#[derive(Debug)]
pub struct Hosts {
    prefix: String,
    agents: u32,
}

fn ip(args: &[&str]) -> Result<Output, String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run ip (iproute2): {e}"))?;
    if out.status.success() {
        Ok(out)
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// The effective user id of this process, from `/proc/self/status` (None where it cannot be read).
fn effective_uid() -> Option<u32> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("Uid:"))?;
    // Uid: real effective saved filesystem
    line.split_whitespace().nth(2)?.parse().ok()
}

impl Hosts {
    /// Makes the namespaces `<prefix>-o` (the orchestrator's, bridge `br0`) and `<prefix>-a<k>`
    /// for k in 0..agents (interface `eth0` at 10.77.0.(k + 2)), every loopback up.
    pub fn new(tag: &str, agents: u32) -> Result<Self, String> {
        if let Some(uid) = effective_uid().filter(|&u| u != 0) {
            return Err(format!(
                "network namespaces need root (`ip netns add`), and this test runs as uid {uid}: \
                 run the suite as root (scripts/test.sh on the project's machines), or skip it \
                 with -E 'not binary(netns)'"
            ));
        }
        let mut prefix = unique_name(tag);
        prefix.truncate(20);
        let hosts = Hosts { prefix, agents };
        // From here on, drop removes whatever was made.
        let o = hosts.orchestrator();
        ip(&["netns", "add", &o])?;
        ip(&["-n", &o, "link", "set", "lo", "up"])?;
        ip(&["-n", &o, "link", "add", "br0", "type", "bridge"])?;
        ip(&[
            "-n",
            &o,
            "addr",
            "add",
            &format!("{ORCHESTRATOR_ADDR}/24"),
            "dev",
            "br0",
        ])?;
        ip(&["-n", &o, "link", "set", "br0", "up"])?;
        for k in 0..agents {
            let a = hosts.agent(k);
            let port = format!("v{k}");
            ip(&["netns", "add", &a])?;
            ip(&["-n", &a, "link", "set", "lo", "up"])?;
            ip(&[
                "-n", &o, "link", "add", &port, "type", "veth", "peer", "name", "eth0", "netns", &a,
            ])?;
            ip(&["-n", &o, "link", "set", &port, "master", "br0"])?;
            ip(&["-n", &o, "link", "set", &port, "up"])?;
            let addr = format!("10.77.0.{}/24", k + 2);
            ip(&["-n", &a, "addr", "add", &addr, "dev", "eth0"])?;
            ip(&["-n", &a, "link", "set", "eth0", "up"])?;
        }
        Ok(hosts)
    }

    /// The orchestrator's namespace.
    pub fn orchestrator(&self) -> String {
        format!("{}-o", self.prefix)
    }

    /// Agent host `k`'s namespace.
    pub fn agent(&self, k: u32) -> String {
        format!("{}-a{k}", self.prefix)
    }

    /// `--agent-launch` that starts UAV `{uav}` in its own namespace.
    pub fn launch_template(&self, agent_bin: &std::path::Path) -> String {
        format!(
            "exec ip netns exec {}-a{{uav}} {} {{args}}",
            self.prefix,
            agent_bin.display()
        )
    }

    /// `cmd` run inside the orchestrator's namespace.
    pub fn in_orchestrator(&self, cmd: &Command) -> Command {
        let mut wrapped = Command::new("ip");
        wrapped
            .args(["netns", "exec", &self.orchestrator()])
            .arg(cmd.get_program())
            .args(cmd.get_args());
        for (key, value) in cmd.get_envs() {
            match value {
                Some(v) => wrapped.env(key, v),
                None => wrapped.env_remove(key),
            };
        }
        wrapped
    }

    /// Cuts agent host `k`'s link: its port on the bridge goes down.
    pub fn cut(&self, k: u32) -> Result<(), String> {
        ip(&[
            "-n",
            &self.orchestrator(),
            "link",
            "set",
            &format!("v{k}"),
            "down",
        ])
        .map(drop)
    }

    /// Every namespace this made that still exists.
    fn existing(&self) -> Vec<String> {
        let listed = ip(&["netns", "list"])
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default();
        let ours: Vec<String> = std::iter::once(self.orchestrator())
            .chain((0..self.agents).map(|k| self.agent(k)))
            .collect();
        listed
            .lines()
            .filter_map(|l| l.split_whitespace().next())
            .filter(|n| ours.iter().any(|o| o == n))
            .map(str::to_string)
            .collect()
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.existing() {
            // Whatever still runs inside goes first, then the namespace (and its interfaces).
            if let Ok(out) = ip(&["netns", "pids", &ns]) {
                for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                    let _ = Command::new("kill").args(["-9", pid]).status();
                }
            }
            let _ = ip(&["netns", "del", &ns]);
        }
    }
}

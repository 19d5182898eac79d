//! Benchmark of the multi-process engine over Zenoh beside a bare Zenoh publish/subscribe round
//! trip measured in the same run (issue 16, item 7), on loopback and across network namespaces.
//!
//! `cargo bench -p arson-orchestrator --bench zenoh` prints, for each site (loopback; with
//! `ARSON_BENCH_NETNS=1`, as root, also agents in network namespaces of their own joined to this
//! one by `veth` pairs and a bridge, real TCP between them):
//! 1. the round trip of two processes that bounce a 16-byte message over Zenoh pub/sub, in the
//!    engine's topology: this process a router that listens, the other a client that connects;
//!    reliable, blocking congestion control, scouting off; over TLS with mutual authentication
//!    as the engine runs it, and (loopback) over plain TCP for what TLS costs;
//! 2. per decision at M = 1 and 4 under `--transport zenoh` (the workload of the ipc bench's
//!    part 3, a fifth of its runs): median and p99 from `Fleet::dispatch` to `Fleet::collect`,
//!    and the end-to-end cost (runs' wall time over decisions), each against the bare TLS round
//!    trip of the same site.
//!
//! `ARSON_BENCH_M=1` limits part 2 to those M. The agent binary is `target/release/arson-agent`
//! when it was built (`cargo build --release`), else this program serves as the agent itself.

use std::io::Write as _;
use std::process::{Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use arson_orchestrator::config::Transport;
use arson_orchestrator::engine::ipc::{IpcFleet, IpcOptions, Launch};
use arson_transport::secret::{Identity, Secret};
use arson_transport::zenoh_link::Endpoint;
use base64::Engine as _;
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;

mod common;
use common::{agent_command, run, serve_as_agent, stats, workload};

/// Round trips of part 1 (after 200 unmeasured).
const ROUND_TRIPS: usize = 5000;

/// `tcp/HOST:PORT` as Zenoh's locator: plain TCP, or QUIC (TLS 1.3 inside) at the same address.
fn locator(endpoint: &str, tls: bool) -> String {
    let rest = endpoint.trim_start_matches("tcp/");
    format!("{}/{rest}", if tls { "quic" } else { "tcp" })
}

/// A session; with `tls`, mutual TLS against `secret`'s authority as the engine configures it.
fn session(
    mode: &str,
    listen: &str,
    connect: &str,
    tls: Option<(&Secret, &Identity)>,
) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    let mut keys = vec![
        ("mode".to_string(), format!("{mode:?}")),
        ("scouting/multicast/enabled".into(), "false".into()),
        ("scouting/gossip/enabled".into(), "false".into()),
        ("listen/endpoints".into(), listen.into()),
        ("connect/endpoints".into(), connect.into()),
    ];
    if let Some((secret, identity)) = tls {
        let b64 = |pem: &str| {
            format!(
                "{:?}",
                base64::engine::general_purpose::STANDARD.encode(pem)
            )
        };
        let side = if mode == "router" {
            "listen"
        } else {
            "connect"
        };
        let t = "transport/link/tls";
        keys.extend([
            // As the engine: one priority lane (one QUIC stream, in order).
            ("transport/unicast/qos/enabled".into(), "false".into()),
            (
                format!("{t}/root_ca_certificate_base64"),
                b64(secret.authority_pem()),
            ),
            (format!("{t}/enable_mtls"), "true".into()),
            (format!("{t}/verify_name_on_connect"), "true".into()),
            (
                format!("{t}/{side}_certificate_base64"),
                b64(&identity.cert_pem),
            ),
            (
                format!("{t}/{side}_private_key_base64"),
                b64(&identity.key_pem),
            ),
        ]);
    }
    for (key, value) in keys {
        config
            .insert_json5(&key, &value)
            .unwrap_or_else(|e| panic!("{key}: {e}"));
    }
    zenoh::open(config)
        .wait()
        .unwrap_or_else(|e| panic!("opening a Zenoh session: {e}"))
}

/// The client end: echoes every ping as a pong until it has echoed `count`; over TLS when the
/// locator says so, with the secret read on standard input.
fn pong(locator: &str, count: usize, fanout: bool) {
    let secret = locator
        .starts_with("quic/")
        .then(|| Secret::read(std::path::Path::new("-")).unwrap_or_else(|e| panic!("pong: {e}")));
    let identity = secret.as_ref().map(|s| {
        s.identity("bench pong", false)
            .unwrap_or_else(|e| panic!("{e}"))
    });
    let tls = secret.as_ref().zip(identity.as_ref());
    let s = session("client", "[]", &format!("[{locator:?}]"), tls);
    let publisher = s
        .declare_publisher("arson-bench/pong")
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let (tx, rx) = mpsc::sync_channel::<Vec<u8>>(1024);
    let _sub = s
        .declare_subscriber("arson-bench/ping")
        .callback(move |sample| {
            let _ = tx.send(sample.payload().to_bytes().into_owned());
        })
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    // Tell the router it is ready (repeated until the first ping comes).
    let ready = s
        .declare_publisher("arson-bench/ready")
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let fan = s
        .declare_publisher("arson-bench/fanout")
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let mut echoed = 0;
    while echoed < count {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(bytes) => {
                // As an agent publishes its packet to the others before its reply.
                if fanout {
                    fan.put(bytes.clone())
                        .wait()
                        .unwrap_or_else(|e| panic!("{e}"));
                }
                publisher
                    .put(bytes)
                    .wait()
                    .unwrap_or_else(|e| panic!("{e}"));
                echoed += 1;
            }
            Err(mpsc::RecvTimeoutError::Timeout) if echoed == 0 => {
                let _ = ready.put(vec![0u8]).wait();
            }
            Err(e) => panic!("pong: {e}"),
        }
    }
}

/// A bystander: takes every fan-out message (as an agent takes its peers' packets) until it
/// has `count`, announcing itself as `index` until the first comes.
fn bystander(locator: &str, count: usize, index: u8) {
    let secret =
        Secret::read(std::path::Path::new("-")).unwrap_or_else(|e| panic!("bystander: {e}"));
    let identity = secret
        .identity("bench bystander", false)
        .unwrap_or_else(|e| panic!("{e}"));
    let s = session(
        "client",
        "[]",
        &format!("[{locator:?}]"),
        Some((&secret, &identity)),
    );
    let (tx, rx) = mpsc::sync_channel::<Vec<u8>>(1 << 16);
    let _sub = s
        .declare_subscriber("arson-bench/fanout")
        .callback(move |sample| {
            let _ = tx.send(sample.payload().to_bytes().into_owned());
        })
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let ready = s
        .declare_publisher("arson-bench/listening")
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let mut taken = 0;
    while taken < count {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(_) => taken += 1,
            Err(mpsc::RecvTimeoutError::Timeout) if taken == 0 => {
                let _ = ready.put(vec![index]).wait();
            }
            Err(e) => panic!("bystander: {e}"),
        }
    }
}

/// Median and p99 round trip at `endpoint` (`tcp/HOST:PORT`), microseconds, the client started
/// through `wrap` (e.g. into a network namespace), over QUIC or plain TCP.
fn round_trip(endpoint: &str, wrap: &[String], tls: bool) -> (f64, f64) {
    round_trip_with(endpoint, wrap, tls, &[])
}

/// `program args...` wrapped by `wrap` (a prefix command, possibly empty).
fn wrapped(wrap: &[String], program: &std::path::Path) -> Command {
    match wrap.split_first() {
        Some((first, rest)) => {
            let mut c = Command::new(first);
            c.args(rest).arg(program);
            c
        }
        None => Command::new(program),
    }
}

/// [`round_trip`] where the client also publishes each ping, before its pong, to one more
/// client process for each of `bystanders` (started through that wrap): M = bystanders + 1's
/// topology.
fn round_trip_with(
    endpoint: &str,
    wrap: &[String],
    tls: bool,
    bystanders: &[Vec<String>],
) -> (f64, f64) {
    let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
    let host = Endpoint(endpoint.to_string());
    let identity = secret
        .identity(host.host(), true)
        .unwrap_or_else(|e| panic!("{e}"));
    let at = locator(endpoint, tls);
    let s = session(
        "router",
        &format!("[{at:?}]"),
        "[]",
        tls.then_some((&secret, &identity)),
    );
    let (tx, rx) = mpsc::sync_channel::<Vec<u8>>(1024);
    let pongs = tx.clone();
    let _sub = s
        .declare_subscriber("arson-bench/pong")
        .callback(move |sample| {
            let _ = pongs.send(sample.payload().to_bytes().into_owned());
        })
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let (ready_tx, ready_rx) = mpsc::sync_channel::<()>(16);
    let _ready = s
        .declare_subscriber("arson-bench/ready")
        .callback(move |_| {
            let _ = ready_tx.try_send(());
        })
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    drop(tx);
    let publisher = s
        .declare_publisher("arson-bench/ping")
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let (seen_tx, seen_rx) = mpsc::sync_channel::<u8>(64);
    let _listening = s
        .declare_subscriber("arson-bench/listening")
        .callback(move |sample| {
            if let Some(&i) = sample.payload().to_bytes().first() {
                let _ = seen_tx.try_send(i);
            }
        })
        .wait()
        .unwrap_or_else(|e| panic!("{e}"));
    let warmup = 200;
    let exe = std::env::current_exe().unwrap_or_default();
    let mut others = Vec::new();
    for (index, by_wrap) in bystanders.iter().enumerate() {
        let mut c = wrapped(by_wrap, &exe);
        let mut bystander = c
            .args(["--bystander", &at, &(warmup + ROUND_TRIPS).to_string()])
            .arg(index.to_string())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start a bystander: {e}"));
        if let Some(mut stdin) = bystander.stdin.take() {
            stdin
                .write_all(secret.to_pem().as_bytes())
                .unwrap_or_else(|e| panic!("{e}"));
        }
        others.push(bystander);
    }
    let mut seen = std::collections::BTreeSet::new();
    while seen.len() < bystanders.len() {
        let i = seen_rx
            .recv_timeout(Duration::from_secs(20))
            .unwrap_or_else(|e| panic!("the bystanders did not connect: {e}"));
        seen.insert(i);
    }
    let mut command = wrapped(wrap, &exe);
    let mut child = command
        .args(["--pong", &at, &(warmup + ROUND_TRIPS).to_string()])
        .arg(if bystanders.is_empty() {
            "direct"
        } else {
            "fanout"
        })
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start the pong process: {e}"));
    if let Some(mut stdin) = child.stdin.take()
        && tls
    {
        stdin
            .write_all(secret.to_pem().as_bytes())
            .unwrap_or_else(|e| panic!("{e}"));
    }

    ready_rx
        .recv_timeout(Duration::from_secs(20))
        .unwrap_or_else(|e| panic!("the pong process did not connect: {e}"));
    let mut rtt = Vec::with_capacity(ROUND_TRIPS);
    for i in 0..warmup + ROUND_TRIPS {
        let mut ping = [0u8; 16];
        ping[..8].copy_from_slice(&(i as u64).to_le_bytes());
        let t0 = Instant::now();
        publisher
            .put(ping.to_vec())
            .wait()
            .unwrap_or_else(|e| panic!("{e}"));
        let back = rx
            .recv_timeout(Duration::from_secs(5))
            .unwrap_or_else(|e| panic!("no pong for ping {i}: {e}"));
        assert_eq!(back, ping.to_vec(), "pong {i} is not its ping");
        if i >= warmup {
            rtt.push(t0.elapsed().as_nanos() as u64);
        }
    }
    let _ = child.wait();
    for mut other in others {
        let _ = other.wait();
    }
    let s = stats(rtt, Duration::ZERO);
    (s.median_us, s.p99_us)
}

/// Network namespaces `arsonb<pid>-a<k>` joined to this one by a bridge at 10.78.0.1; removed
/// on drop.
struct Namespaces {
    prefix: String,
    bridge: String,
    count: u32,
}

const BRIDGE_ADDR: &str = "10.78.0.1";

fn ip(args: &[&str]) {
    let out = Command::new("ip")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("ip: {e}"));
    assert!(
        out.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

impl Namespaces {
    fn new(count: u32) -> Self {
        let pid = std::process::id();
        let ns = Self {
            prefix: format!("arsonb{pid}"),
            bridge: format!("arsb{pid}"),
            count: 0,
        };
        ip(&["link", "add", &ns.bridge, "type", "bridge"]);
        ip(&[
            "addr",
            "add",
            &format!("{BRIDGE_ADDR}/24"),
            "dev",
            &ns.bridge,
        ]);
        ip(&["link", "set", &ns.bridge, "up"]);
        let mut ns = ns;
        for k in 0..count {
            let name = ns.name(k);
            let port = format!("arsb{pid}v{k}");
            ip(&["netns", "add", &name]);
            ns.count = k + 1;
            ip(&["-n", &name, "link", "set", "lo", "up"]);
            ip(&[
                "link", "add", &port, "type", "veth", "peer", "name", "eth0", "netns", &name,
            ]);
            ip(&["link", "set", &port, "master", &ns.bridge]);
            ip(&["link", "set", &port, "up"]);
            ip(&[
                "-n",
                &name,
                "addr",
                "add",
                &format!("10.78.0.{}/24", k + 2),
                "dev",
                "eth0",
            ]);
            ip(&["-n", &name, "link", "set", "eth0", "up"]);
        }
        ns
    }

    fn name(&self, k: u32) -> String {
        format!("{}-a{k}", self.prefix)
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        for k in 0..self.count {
            let _ = Command::new("ip")
                .args(["netns", "delete", &self.name(k)])
                .status();
        }
        let _ = Command::new("ip")
            .args(["link", "delete", &self.bridge])
            .status();
    }
}

/// Where the agents (and the pong process) run.
enum Site {
    Loopback,
    Namespaces(Namespaces),
}

fn measure(site: &Site, ms: &[u32]) {
    // A fresh port for every session: a QUIC endpoint holds its UDP port a while after it closes.
    let mut port = 7449;
    let mut fresh = || match site {
        Site::Loopback => {
            Endpoint::free_loopback()
                .unwrap_or_else(|e| panic!("{e}"))
                .0
        }
        Site::Namespaces(_) => {
            port += 1;
            format!("tcp/{BRIDGE_ADDR}:{port}")
        }
    };
    let (label, wrap) = match site {
        Site::Loopback => ("loopback".to_string(), Vec::new()),
        Site::Namespaces(ns) => (
            "across network namespaces (veth, bridge)".to_string(),
            vec!["ip".into(), "netns".into(), "exec".into(), ns.name(0)],
        ),
    };
    println!("{label}:");
    if matches!(site, Site::Loopback) {
        let (med, p99) = round_trip(&fresh(), &wrap, false);
        println!(
            "1. bare Zenoh pub/sub round trip, 16 bytes, router and client, plain TCP: median \
             {med:.1} us, p99 {p99:.1} us ({ROUND_TRIPS} round trips)"
        );
    }
    let (rt_med, rt_p99) = round_trip(&fresh(), &wrap, true);
    println!(
        "1. bare Zenoh pub/sub round trip, 16 bytes, router and client, mutual TLS over QUIC: median \
         {rt_med:.1} us, p99 {rt_p99:.1} us ({ROUND_TRIPS} round trips)"
    );
    let mut fanout = None;
    if let Some(&m) = ms.iter().filter(|&&m| m > 1).max() {
        let by: Vec<Vec<String>> = (1..m)
            .map(|k| match site {
                Site::Loopback => Vec::new(),
                Site::Namespaces(ns) => {
                    vec!["ip".into(), "netns".into(), "exec".into(), ns.name(k)]
                }
            })
            .collect();
        let (med, p99) = round_trip_with(&fresh(), &wrap, true, &by);
        println!(
            "1. the same, the client also publishing each ping to {} bystander client(s) before \
             its pong (M = {m}'s topology): median {med:.1} us, p99 {p99:.1} us",
            m - 1
        );
        fanout = Some((m, med));
    }
    let agent = agent_command();
    println!(
        "2. per decision over --transport zenoh (dispatch to collect; e2e = wall / decisions):"
    );
    for &m in ms {
        let mut cfg = workload(m);
        cfg.runs = (cfg.runs / 5).max(1);
        cfg.transport = Transport::Zenoh;
        let mut options = IpcOptions::new(agent.clone(), m);
        if let Site::Namespaces(ns) = site {
            assert!(m <= ns.count, "M = {m}: {} namespaces", ns.count);
            let mut program = vec![agent.program.display().to_string()];
            program.extend(agent.leading_args.iter().cloned());
            options.launch = Launch::Template(format!(
                "exec ip netns exec {}-a{{uav}} {} {{args}}",
                ns.prefix,
                Launch::shell_quote(&program)
            ));
            options.zenoh_listen = Some(fresh());
        }
        let fleet = IpcFleet::start(&cfg, options).unwrap_or_else(|e| panic!("M = {m}: {e}"));
        let s = run(&cfg, fleet);
        let e2e_us = s.wall.as_secs_f64() * 1e6 / s.decisions as f64;
        println!(
            "   M = {m:>2}: {} decisions, median {:.1} us ({:.2} x the round trip), p99 {:.1} us, \
             e2e {e2e_us:.1} us ({:.2} x)",
            s.decisions,
            s.median_us,
            s.median_us / rt_med,
            s.p99_us,
            e2e_us / rt_med
        );
        if let Some((fan_m, fan_med)) = fanout.filter(|&(fan_m, _)| fan_m == m) {
            println!(
                "          {:.2} x the round trip with {} bystander(s), e2e {:.2} x",
                s.median_us / fan_med,
                fan_m - 1,
                e2e_us / fan_med
            );
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if let [_, flag, endpoint, count, how] = args.as_slice() {
        if flag == "--pong" {
            pong(endpoint, count.parse().unwrap_or(0), how == "fanout");
            return ExitCode::SUCCESS;
        }
        if flag == "--bystander" {
            bystander(
                endpoint,
                count.parse().unwrap_or(0),
                how.parse().unwrap_or(0),
            );
            return ExitCode::SUCCESS;
        }
    }
    if let Some(code) = serve_as_agent(&args) {
        return code;
    }
    if args.iter().any(|a| a == "--list") {
        return ExitCode::SUCCESS;
    }
    let ms: Vec<u32> = std::env::var("ARSON_BENCH_M")
        .ok()
        .map(|v| v.split(',').filter_map(|m| m.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 4]);
    measure(&Site::Loopback, &ms);
    if std::env::var("ARSON_BENCH_NETNS").is_ok_and(|v| v == "1") {
        let most = ms.iter().copied().max().unwrap_or(1);
        measure(&Site::Namespaces(Namespaces::new(most)), &ms);
    }
    println!("target: at most 1.5 x the bare round trip");
    ExitCode::SUCCESS
}

//! Benchmark of the multi-process engine over Zenoh on loopback beside a bare Zenoh
//! publish/subscribe round trip measured in the same run (issue 16, item 7).
//!
//! `cargo bench -p arson-orchestrator --bench zenoh` prints
//! 1. the round trip of two processes that bounce a 16-byte message over Zenoh pub/sub on
//!    loopback TCP, in the engine's topology: this process a router that listens, the other a
//!    client that connects; reliable, blocking congestion control, scouting off;
//! 2. per decision at M = 1 and 4 under `--transport zenoh` (the workload of the ipc bench's
//!    part 3, a fifth of its runs): median and p99 from `Fleet::dispatch` to `Fleet::collect`,
//!    and the end-to-end cost (runs' wall time over decisions), each against the bare round trip.
//!
//! `ARSON_BENCH_M=1` limits part 2 to those M. The agent binary is `target/release/arson-agent`
//! when it was built (`cargo build --release`), else this program serves as the agent itself.

use std::process::{Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use arson_orchestrator::config::Transport;
use arson_orchestrator::engine::ipc::{IpcFleet, IpcOptions};
use arson_protocol::zenoh_link::Endpoint;
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;

mod common;
use common::{agent_command, run, serve_as_agent, stats, workload};

/// Round trips of part 1 (after 200 unmeasured).
const ROUND_TRIPS: usize = 5000;

fn session(mode: &str, listen: &str, connect: &str) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", format!("{mode:?}")),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("listen/endpoints", listen.into()),
        ("connect/endpoints", connect.into()),
    ] {
        config
            .insert_json5(key, &value)
            .unwrap_or_else(|e| panic!("{key}: {e}"));
    }
    zenoh::open(config)
        .wait()
        .unwrap_or_else(|e| panic!("opening a Zenoh session: {e}"))
}

/// The client end: echoes every ping as a pong until it has echoed `count`.
fn pong(endpoint: &str, count: usize) {
    let s = session("client", "[]", &format!("[{endpoint:?}]"));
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
    let mut echoed = 0;
    while echoed < count {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(bytes) => {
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

/// Median and p99 round trip, microseconds.
fn round_trip() -> (f64, f64) {
    let endpoint = Endpoint::free_loopback()
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    let s = session("router", &format!("[{endpoint:?}]"), "[]");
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
    let warmup = 200;
    let exe = std::env::current_exe().unwrap_or_default();
    let mut child = Command::new(exe)
        .args(["--pong", &endpoint, &(warmup + ROUND_TRIPS).to_string()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start the pong process: {e}"));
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
    let s = stats(rtt, Duration::ZERO);
    (s.median_us, s.p99_us)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if let [_, flag, endpoint, count] = args.as_slice()
        && flag == "--pong"
    {
        pong(endpoint, count.parse().unwrap_or(0));
        return ExitCode::SUCCESS;
    }
    if let Some(code) = serve_as_agent(&args) {
        return code;
    }
    if args.iter().any(|a| a == "--list") {
        return ExitCode::SUCCESS;
    }
    let (rt_med, rt_p99) = round_trip();
    println!(
        "1. bare Zenoh pub/sub round trip, 16 bytes, router and client on loopback TCP: median \
         {rt_med:.1} us, p99 {rt_p99:.1} us ({ROUND_TRIPS} round trips)"
    );
    let ms: Vec<u32> = std::env::var("ARSON_BENCH_M")
        .ok()
        .map(|v| v.split(',').filter_map(|m| m.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 4]);
    let agent = agent_command();
    println!(
        "2. per decision over --transport zenoh (dispatch to collect; e2e = wall / decisions):"
    );
    for m in ms {
        let mut cfg = workload(m);
        cfg.runs = (cfg.runs / 5).max(1);
        cfg.transport = Transport::Zenoh;
        let fleet = IpcFleet::start(&cfg, IpcOptions::new(agent.clone(), m))
            .unwrap_or_else(|e| panic!("M = {m}: {e}"));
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
    }
    println!("   target: at most 1.5 x the bare round trip");
    ExitCode::SUCCESS
}

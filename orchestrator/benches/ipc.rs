//! Benchmark of the multi-process engine against the in-process one and against a bare iceoryx2
//! ping-pong measured in the same run: every table of `docs/PERFORMANCE.md` for the ipc engine.
//!
//! `cargo bench -p arson-orchestrator --bench ipc` prints
//! 1. the round trip of two processes that bounce a 16-byte message over iceoryx2 pub/sub: woken
//!    by an event on an idle machine ("cold": the vCPUs halt), woken by an event with one busy
//!    thread beside ("warm"), and busy polling;
//! 2. per decision at M = 1, 4, 16, 64, 128, 256 with the default options and one run at a time
//!    (greedy-fee, 20x20 from M = 16 on): median and p99 from `Fleet::dispatch` to
//!    `Fleet::collect`;
//! 3. whole experiments of one run at a time: agents' start-up, the runs' wall time against the
//!    in-process engine on this one thread, and the end-to-end cost per decision (runs' wall
//!    time over decisions) against the warm event round trip;
//! 4. runs in flight (issue 31): the targets' workloads (M = 1, 4, 16, 64, 256) as whole
//!    experiments with one run at a time and with the default number in flight, against the
//!    in-process engine on this thread;
//! 5. the wake-up strategies (spin and prewake settings, in multiples of the wake-up cost this
//!    machine measures) at M = 1, 4, 16, one run at a time;
//! 6. the clock's lookahead under latency.
//!
//! `ARSON_BENCH_M=1,4` limits parts 2 and 3 to those M; `ARSON_BENCH_PART=lookahead` (or
//! `strategies`, or `loan`: a loan filled in place against `send_copy`, or `flight`: part 4)
//! runs one part, `decisions` parts 1 to 3. The agent binary is `target/release/arson-agent` when it was
//! built (`cargo build --release`), else this program serves as the agent itself.

use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use arson_orchestrator::config::{RawConfig, validate};
use arson_orchestrator::engine::inproc::InprocFleet;
use arson_orchestrator::engine::ipc::{AgentCommand, IpcFleet, IpcOptions};
use arson_orchestrator::experiment::{NO_PROGRESS, run_ipc};
use iceoryx2::prelude::*;

mod common;
use common::{agent_command, run, serve_as_agent, stats, workload};

// ---- the bare ping-pong ----------------------------------------------------------------------

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
struct Ping {
    seq: u64,
    pad: u64,
}

type Ports = (
    iceoryx2::port::publisher::Publisher<ipc::Service, Ping, ()>,
    iceoryx2::port::notifier::Notifier<ipc::Service>,
    iceoryx2::port::subscriber::Subscriber<ipc::Service, Ping, ()>,
    iceoryx2::port::listener::Listener<ipc::Service>,
    Node<ipc::Service>,
);

fn pingpong_config(name: &str) -> iceoryx2::config::Config {
    let mut cfg = iceoryx2::config::Config::default();
    cfg.global.prefix =
        FileName::new(format!("{name}_").as_bytes()).unwrap_or_else(|e| panic!("{e:?}"));
    cfg
}

fn ports(name: &str, me: &str, other: &str) -> Ports {
    let node = NodeBuilder::new()
        .config(&pingpong_config(name))
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let open = |topic: &str| {
        let sn = ServiceName::new(&format!("pp/{topic}")).unwrap_or_else(|e| panic!("{e:?}"));
        let ps = node
            .service_builder(&sn)
            .publish_subscribe::<Ping>()
            .open_or_create()
            .unwrap_or_else(|e| panic!("{e:?}"));
        let ev = node
            .service_builder(&sn)
            .event()
            .open_or_create()
            .unwrap_or_else(|e| panic!("{e:?}"));
        (ps, ev)
    };
    let (out_ps, out_ev) = open(me);
    let (in_ps, in_ev) = open(other);
    let publisher = out_ps
        .publisher_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let notifier = out_ev
        .notifier_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let subscriber = in_ps
        .subscriber_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let listener = in_ev
        .listener_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    (publisher, notifier, subscriber, listener, node)
}

fn receive(p: &Ports, spin: bool) -> Ping {
    loop {
        if let Ok(Some(s)) = p.2.receive() {
            return *s;
        }
        if !spin {
            let _ = p.3.timed_wait(|_| {}, Duration::from_secs(5));
        }
    }
}

fn send(p: &Ports, v: Ping, spin: bool) {
    let _ = p.0.send_copy(v);
    if !spin {
        let _ = p.1.notify();
    }
}

/// The echo side: returns every ping until it gets `u64::MAX`.
fn pong(name: &str, spin: bool) {
    let p = ports(name, "pong", "ping");
    loop {
        let v = receive(&p, spin);
        send(&p, v, spin);
        if v.seq == u64::MAX {
            return;
        }
    }
}

/// The round trip, median and p99 in µs; with `warm`, a thread of this process busy-loops
/// meanwhile, so no vCPU halts.
fn ping(spin: bool, warm: bool) -> (f64, f64) {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let busy = warm.then(|| {
        let stop = stop.clone();
        std::thread::spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                std::hint::spin_loop();
            }
        })
    });
    let r = ping_once(spin, warm);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    if let Some(b) = busy {
        let _ = b.join();
    }
    r
}

fn ping_once(spin: bool, warm: bool) -> (f64, f64) {
    let name = format!(
        "pp{}{}{}",
        std::process::id(),
        if spin { "s" } else { "e" },
        if warm { "w" } else { "c" }
    );
    let exe = std::env::current_exe().unwrap_or_default();
    let mut child = Command::new(exe)
        .args(["pong", &name, if spin { "spin" } else { "event" }])
        .stdout(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let p = ports(&name, "ping", "pong");
    // Wait for the echo side to connect: retry the first ping until it comes back.
    let mut up = false;
    for _ in 0..500 {
        let _ = p.1.notify();
        send(&p, Ping { seq: 0, pad: 0 }, spin);
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(10) {
            if let Ok(Some(_)) = p.2.receive() {
                up = true;
                break;
            }
        }
        if up {
            break;
        }
    }
    assert!(up, "the pong process did not answer");
    while let Ok(Some(_)) = p.2.receive() {}
    let mut rtt = Vec::with_capacity(20_000);
    for seq in 1..=22_000u64 {
        let t0 = Instant::now();
        send(&p, Ping { seq, pad: 0 }, spin);
        let v = receive(&p, spin);
        assert_eq!(v.seq, seq);
        if seq > 2_000 {
            rtt.push(t0.elapsed().as_nanos() as u64);
        }
    }
    send(
        &p,
        Ping {
            seq: u64::MAX,
            pad: 0,
        },
        spin,
    );
    let _ = receive(&p, spin);
    let _ = child.wait();
    let s = stats(rtt, Duration::ZERO);
    (s.median_us, s.p99_us)
}

/// Runs in flight (issue 31): the targets' workloads under ipc with one run at a time and with
/// the default number in flight, against the in-process engine on this one thread, and the end
/// to end cost per decision against the warm event round trip.
fn in_flight(agent: &AgentCommand, warm_us: f64) {
    println!(
        "4. runs in flight: whole experiments (agents' start included), in-process on one thread \
         for reference:"
    );
    println!(
        "{:>4} {:>11} {:>6} {:>6} {:>9} {:>10} {:>10} {:>10} {:>8} {:>9}",
        "M",
        "policy",
        "grid",
        "runs",
        "in flight",
        "decisions",
        "wall s",
        "us/dec",
        "/inproc",
        "/warm rtt"
    );
    let workloads: [(u32, &str, &str, i64); 5] = [
        (1, "greedy", "10x10", 5000),
        (4, "greedy-fee", "10x10", 2000),
        (16, "greedy-fee", "20x20", 300),
        (64, "greedy-fee", "20x20", 40),
        (256, "greedy-fee", "50x50", 20),
    ];
    for (m, policy, grid, runs) in workloads {
        let raw = RawConfig {
            agents: Some(i64::from(m)),
            runs: Some(runs),
            policy: Some(policy.into()),
            grid: Some(grid.into()),
            ..RawConfig::default()
        };
        let default_cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let inproc = run(&default_cfg, InprocFleet::new(&default_cfg));
        let decisions = inproc.decisions;
        let row = |k: &str, wall: f64| {
            let per = wall * 1e6 / decisions as f64;
            println!(
                "{m:>4} {policy:>11} {grid:>6} {runs:>6} {k:>9} {decisions:>10} {wall:>10.3} \
                 {per:>10.2} {:>8.2} {:>9.2}",
                wall / inproc.wall.as_secs_f64(),
                per / warm_us
            );
        };
        row("inproc", inproc.wall.as_secs_f64());
        // The default is one run at a time where the peer queues' memory allows no more.
        let mut ks = vec![1, default_cfg.in_flight];
        ks.dedup();
        for k in ks {
            let mut cfg = default_cfg.clone();
            cfg.in_flight = k;
            let options = IpcOptions::new(agent.clone(), m);
            let t0 = Instant::now();
            let (records, _, stopped) =
                run_ipc(&cfg, &options, NO_PROGRESS).unwrap_or_else(|e| panic!("{e}"));
            let wall = t0.elapsed().as_secs_f64();
            assert!(stopped.is_none(), "{stopped:?}");
            assert_eq!(records.len() as i64, runs);
            row(&k.to_string(), wall);
        }
    }
    println!(
        "targets: ipc at most 5 x inproc at M = 1 and 4, 8 x at M = 16, 3 x at M = 256; with \
         the default in flight, per decision at most 2 x the warm round trip ({:.1} us) at M = 4 \
         and 16; with one run at a time, M = 1 at most 10 us per decision",
        2.0 * warm_us
    );
}

/// The clock's lookahead under latency: the same runs one decision at a time and batched.
fn lookahead(agent: &AgentCommand) {
    println!(
        "6. lookahead, greedy-fee, 20x20, latency 10 s (wall time of the runs, agents started beforehand):"
    );
    println!(
        "{:>4} {:>10} {:>14} {:>12} {:>10}",
        "M", "dispatch", "decisions/s", "decisions", "wall s"
    );
    for (m, runs) in [(4, 150), (10, 60), (16, 30)] {
        for lockstep in [true, false] {
            let raw = RawConfig {
                agents: Some(i64::from(m)),
                runs: Some(i64::from(runs)),
                policy: Some("greedy-fee".into()),
                grid: Some("20x20".into()),
                latency_s: Some(10.0),
                lockstep: Some(lockstep),
                // `run` drives one run at a time: a fleet sized for it.
                in_flight: Some(1),
                ..RawConfig::default()
            };
            let cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
            let options = IpcOptions::new(agent.clone(), m);
            let fleet = IpcFleet::start(&cfg, options).unwrap_or_else(|e| panic!("{e}"));
            let s = run(&cfg, fleet);
            println!(
                "{m:>4} {:>10} {:>14.0} {:>12} {:>10.2}",
                if lockstep { "lockstep" } else { "batched" },
                s.decisions as f64 / s.wall.as_secs_f64(),
                s.decisions,
                s.wall.as_secs_f64()
            );
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("pong") {
        pong(&args[2], args.get(3).map(String::as_str) == Some("spin"));
        return ExitCode::SUCCESS;
    }
    if let Some(code) = serve_as_agent(&args) {
        return code;
    }
    if args.iter().any(|a| a == "--list") {
        return ExitCode::SUCCESS;
    }
    iceoryx2::prelude::set_log_level(LogLevel::Error);
    let agent = agent_command();
    let part = std::env::var("ARSON_BENCH_PART").unwrap_or_default();
    if part == "lookahead" {
        lookahead(&agent);
        return ExitCode::SUCCESS;
    }
    if part == "loan" {
        loan_against_copy();
        return ExitCode::SUCCESS;
    }
    let (cold_med, cold_p99) = ping(false, false);
    let (warm_med, warm_p99) = ping(false, true);
    let (spin_med, spin_p99) = ping(true, false);
    println!("1. bare iceoryx2 ping-pong between two processes, 16 B, 20000 round trips:");
    println!(
        "  event wake-up, idle machine (cold)   median {cold_med:7.2} us   p99 {cold_p99:7.2} us"
    );
    println!(
        "  event wake-up, one busy thread (warm) median {warm_med:7.2} us   p99 {warm_p99:7.2} us"
    );
    println!(
        "  busy polling                          median {spin_med:7.2} us   p99 {spin_p99:7.2} us"
    );
    println!();
    if part == "strategies" {
        strategies(&agent, warm_med);
        return ExitCode::SUCCESS;
    }
    if part == "flight" {
        in_flight(&agent, warm_med);
        return ExitCode::SUCCESS;
    }
    // ARSON_BENCH_M=16 (comma-separated) measures only those M.
    let ms: Vec<u32> = std::env::var("ARSON_BENCH_M")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 4, 16, 64, 128, 256]);
    println!(
        "2.-3. default options, one run at a time; per decision from dispatch to collect; whole \
         experiment:"
    );
    println!(
        "{:>4} {:>11} {:>6} {:>9} {:>10} {:>9} {:>9} {:>10} {:>10} {:>8} {:>10} {:>8}",
        "M",
        "policy",
        "runs",
        "decisions",
        "start s",
        "median us",
        "p99 us",
        "ipc s",
        "inproc s",
        "ipc/inp",
        "e2e us/dec",
        "e2e/warm"
    );
    for m in ms {
        let cfg = workload(m);
        let inproc = run(&cfg, InprocFleet::new(&cfg));
        let t0 = Instant::now();
        let fleet = IpcFleet::start(&cfg, IpcOptions::new(agent.clone(), m))
            .unwrap_or_else(|e| panic!("{e}"));
        let start_s = t0.elapsed().as_secs_f64();
        let ipc = run(&cfg, fleet);
        let e2e_us = ipc.wall.as_secs_f64() * 1e6 / ipc.decisions as f64;
        println!(
            "{m:>4} {:>11} {:>6} {:>9} {:>10.3} {:>9.2} {:>9.2} {:>10.3} {:>10.4} {:>8.1} {:>10.2} {:>8.2}",
            cfg.policy.name(),
            cfg.runs,
            ipc.decisions,
            start_s,
            ipc.median_us,
            ipc.p99_us,
            ipc.wall.as_secs_f64(),
            inproc.wall.as_secs_f64(),
            ipc.wall.as_secs_f64() / inproc.wall.as_secs_f64(),
            e2e_us,
            e2e_us / warm_med
        );
    }
    println!();
    println!(
        "targets: e2e at most 2 x the warm event round trip ({:.1} us) at M = 4 and 16, at most 1 x at M = 1; \
         ipc at most 10 x inproc at M = 1 and 20 x at M = 4",
        2.0 * warm_med
    );
    println!();
    if part == "decisions" {
        return ExitCode::SUCCESS;
    }
    in_flight(&agent, warm_med);
    println!();
    strategies(&agent, warm_med);
    println!();
    lookahead(&agent);
    ExitCode::SUCCESS
}

/// A payload of `N` bytes, the size of a wire message.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
struct Blob<const N: usize> {
    bytes: [u8; N],
}

impl<const N: usize> Default for Blob<N> {
    fn default() -> Self {
        Self { bytes: [0; N] }
    }
}

/// Nanoseconds per message of one publisher and one subscriber in this process, sending a
/// payload of `N` bytes whose first 64 are set per message (a header and a few fields, the rest
/// as built), then reading it: `(copy, loan)`, where copy builds the value on the stack, sends
/// it with `send_copy` and copies the sample out; loan fills a `loan()`ed sample in place and
/// reads the received one in place.
fn loan_and_copy<const N: usize>(name: &str, iterations: u32) -> (f64, f64) {
    let node = NodeBuilder::new()
        .config(&pingpong_config(name))
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let sn = ServiceName::new(&format!("loan/{N}")).unwrap_or_else(|e| panic!("{e:?}"));
    let topic = node
        .service_builder(&sn)
        .publish_subscribe::<Blob<N>>()
        .open_or_create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let publisher = topic
        .publisher_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let subscriber = topic
        .subscriber_builder()
        .create()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let mut sum = 0u64;
    let t0 = Instant::now();
    for i in 0..iterations {
        let mut value = Blob::<N>::default();
        value.bytes[..64].fill(i as u8);
        let _ = publisher.send_copy(std::hint::black_box(value));
        if let Ok(Some(sample)) = subscriber.receive() {
            let copy: Blob<N> = *sample;
            sum += u64::from(std::hint::black_box(copy).bytes[7]);
        }
    }
    let copy_ns = t0.elapsed().as_secs_f64() * 1e9 / f64::from(iterations);
    let t0 = Instant::now();
    for i in 0..iterations {
        if let Ok(mut sample) = publisher.loan() {
            sample.payload_mut().bytes[..64].fill(i as u8);
            let _ = sample.send();
        }
        if let Ok(Some(sample)) = subscriber.receive() {
            sum += u64::from(std::hint::black_box(&sample.bytes)[7]);
        }
    }
    let loan_ns = t0.elapsed().as_secs_f64() * 1e9 / f64::from(iterations);
    std::hint::black_box(sum);
    (copy_ns, loan_ns)
}

/// A loan filled in place against `send_copy`, at the sizes of a peer packet and a reply.
fn loan_against_copy() {
    use arson_protocol::agent_to_agent::PeerPacket;
    use arson_protocol::agent_to_orchestrator::Reply;
    const PACKET: usize = std::mem::size_of::<PeerPacket>();
    const REPLY: usize = std::mem::size_of::<Reply>();
    let name = format!("loan{}", std::process::id());
    println!("loan in place against send_copy, one process, 200000 messages, 5 rounds:");
    println!(
        "{:>8} {:>6} {:>10} {:>10} {:>8}",
        "message", "bytes", "copy ns", "loan ns", "loan/copy"
    );
    for round in 0..5 {
        let (c, l) = loan_and_copy::<PACKET>(&format!("{name}p{round}"), 200_000);
        println!(
            "{:>8} {PACKET:>6} {c:>10.1} {l:>10.1} {:>8.3}",
            "packet",
            l / c
        );
        let (c, l) = loan_and_copy::<REPLY>(&format!("{name}r{round}"), 200_000);
        println!(
            "{:>8} {REPLY:>6} {c:>10.1} {l:>10.1} {:>8.3}",
            "reply",
            l / c
        );
    }
}

/// Per-decision latency under each wake-up strategy, the spins in multiples of this machine's
/// measured wake-up cost W (the defaults: the orchestrator spins 2 W, agents too when each
/// process has a core, else they sleep; nobody is woken ahead).
fn strategies(agent: &AgentCommand, warm_med: f64) {
    let w_us = arson_orchestrator::engine::ipc::wake::wake_up_cost().as_secs_f64() * 1e6;
    println!(
        "5. wake-up strategies (workload of part 3; e2e = runs' wall time over decisions), \
         W = {w_us:.1} us measured:"
    );
    println!(
        "{:>4} {:>22} {:>9} {:>9} {:>10} {:>8}",
        "M", "strategy", "median us", "p99 us", "e2e us/dec", "e2e/warm"
    );
    let w = |k: f64| (k * w_us).round() as u64;
    for m in [1u32, 4, 16] {
        // One run at a time (`workload`), where every decision is a hand-over; with runs in
        // flight one hand-over carries a batch and nobody is woken ahead (the `flight` part).
        let cfg = workload(m);
        let default = IpcOptions::new(agent.clone(), m);
        let rows: [(&str, u64, u64, Option<u64>); 9] = [
            ("sleep (no spin)", 0, 0, None),
            ("orch spin 2W", w(2.0), 0, None),
            ("both spin 1W", w(1.0), w(1.0), None),
            ("both spin 2W", w(2.0), w(2.0), None),
            ("both spin 4W", w(4.0), w(4.0), None),
            ("orch 2W + prewake 8W", w(2.0), 0, Some(w(8.0))),
            ("orch 0 + prewake 4W", 0, 0, Some(w(4.0))),
            ("orch 0 + prewake 8W", 0, 0, Some(w(8.0))),
            ("orch 0 + prewake 16W", 0, 0, Some(w(16.0))),
        ];
        println!(
            "{m:>4} default: orch spin {} us, agent spin {} us, prewake {:?}",
            default.orchestrator_spin.as_micros(),
            default.agent_spin.as_micros(),
            default.prewake.map(|p| p.as_micros())
        );
        for (label, orch_us, agent_us, prewake_us) in rows {
            let mut options = IpcOptions::new(agent.clone(), m);
            options.orchestrator_spin = Duration::from_micros(orch_us);
            options.agent_spin = Duration::from_micros(agent_us);
            options.prewake = prewake_us.map(Duration::from_micros);
            let fleet = IpcFleet::start(&cfg, options).unwrap_or_else(|e| panic!("{e}"));
            let s = run(&cfg, fleet);
            let e2e_us = s.wall.as_secs_f64() * 1e6 / s.decisions as f64;
            println!(
                "{m:>4} {label:>22} {:>9.2} {:>9.2} {:>10.2} {:>8.2}",
                s.median_us,
                s.p99_us,
                e2e_us,
                e2e_us / warm_med
            );
        }
    }
}

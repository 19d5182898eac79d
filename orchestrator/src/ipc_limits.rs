//! The limits of the multi-process engine, in one place that both the configuration's validation
//! and the engine read (so neither imports the other for them).

/// Number of experiment slots `arson0..arson63` tried when no name is given.
pub const SLOTS: u32 = 64;

/// Largest M the multi-process engine accepts.
pub const MAX_IPC_AGENTS: u32 = 256;

// A restarted agent asks every live UAV for what it missed by sender id.
const _: () = assert!(
    MAX_IPC_AGENTS as usize <= arson_protocol::agent_to_agent::CATCHUP_SENDERS,
    "a catch-up request must name every UAV"
);

/// Open files the multi-process engine needs with `agents` agent processes: the orchestrator's
/// (about 19 per agent at M = 128, measured in `/proc/<pid>/fd`) and each agent's (about 10 per
/// other agent: its connections to every peer publisher), with room to spare. Agents inherit
/// the orchestrator's limit.
pub fn open_files_needed(agents: u32) -> u64 {
    64 + 24 * u64::from(agents)
}

/// Largest peer queue depth (see [`peer_buffer`]).
pub const MAX_PEER_BUFFER: usize = 4096;

/// Shared memory iceoryx2 reserves for the peer topic with `agents` UAVs, `in_flight` runs under
/// way and peer queues of `peer_buffer` packets a run: each of the M publishers holds room for a
/// full queue of every one of its M + 2 possible subscribers, and every queue holds
/// `peer_buffer` packets of each run in flight. It is M^2 K: at M = 256 on 50x50 one run in
/// flight reserves 1.9 GB (and 20 in flight filled 21 GB of it before the kernel killed agents
/// for want of memory on a 24 GiB machine, 2026-12-23).
pub fn peer_queue_bytes(agents: u32, peer_buffer: usize, in_flight: u32) -> u64 {
    let packet = std::mem::size_of::<arson_protocol::agent_to_agent::PeerPacket>() as u64;
    u64::from(agents) * (u64::from(agents) + 2) * peer_buffer as u64 * u64::from(in_flight) * packet
}

/// The most shared memory the default number of runs in flight reserves for the peer topic
/// ([`peer_queue_bytes`]), so that the default fits a small machine: 2 GiB.
pub const DEFAULT_PEER_QUEUE_BYTES: u64 = 2 << 30;

/// The most it may reserve when `--in-flight` is given: 16 GiB.
pub const MAX_PEER_QUEUE_BYTES: u64 = 16 << 30;

/// Runs in flight whose peer queues reserve at most `budget` bytes (at least one).
pub fn in_flight_within(agents: u32, peer_buffer: usize, budget: u64) -> u64 {
    (budget / peer_queue_bytes(agents, peer_buffer, 1).max(1)).max(1)
}

/// The deepest backlog of peer packets one UAV can find between two of its decisions: another
/// UAV decides at most once per shortest leg during one longest leg, plus ties and the start.
/// `grid` is `[A, B]` in cells, lengths in metres; above [`MAX_PEER_BUFFER`] it is
/// `MAX_PEER_BUFFER + 1`.
pub fn peer_buffer(grid: [u32; 2], cell_m: f64, circle_m: f64) -> usize {
    let [a, b] = grid;
    let max_offset = f64::from(a - 1).hypot(f64::from(b - 1)) * cell_m;
    let longest = max_offset.max(circle_m);
    let shortest = if u64::from(a) * u64::from(b) > 1 {
        cell_m.min(circle_m)
    } else {
        circle_m
    };
    let ratio = (longest / shortest).ceil();
    if ratio.is_finite() && ratio < MAX_PEER_BUFFER as f64 {
        ratio as usize + 3
    } else {
        MAX_PEER_BUFFER + 1
    }
}

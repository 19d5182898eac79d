//! One function per decoder of outside bytes, each feeding its input through what the receiver
//! does with it, as a hostile or damaged input would reach it: what the cargo-fuzz targets of
//! `fuzz/` call (`scripts/fuzz.sh`, for hours; for seconds in CI), and what `tests/corpus.rs` calls
//! with the seed corpus and its mutations (in the suite). None may panic; a refusal is fine.
//!
//! A crate of its own so that the fuzz build compiles only what decodes: ARSOn's crates without
//! the agent process and the multi-process engine (their `process` features), so without
//! iceoryx2 and Zenoh.

use arson_agents::agent::Agent;
use arson_agents::config::AgentConfig;
use arson_agents::journal::{self, Record};
use arson_protocol::agent_to_agent::{CatchupChunk, CatchupEntry, PeerPacket};
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control, Observation, RunStart, Setup};
use bytemuck::Pod;

/// A decoder fed one input.
pub type Decoder = fn(&[u8]);

/// Every decoder, by the name of its fuzz target and of its corpus folder (`fuzz/corpus/NAME`).
pub const DECODERS: [(&str, Decoder); 7] = [
    ("wire", wire),
    ("journal", journal),
    ("config", config),
    ("sweep", sweep),
    ("trace", trace),
    ("prior_map", prior_map),
    ("geojson", geojson),
];

/// A `T` from the front of `data` (zeros where `data` is short), and what is left.
fn take<T: Pod>(data: &[u8]) -> (T, &[u8]) {
    let n = std::mem::size_of::<T>();
    let mut bytes = vec![0u8; n];
    let k = n.min(data.len());
    bytes[..k].copy_from_slice(&data[..k]);
    (bytemuck::pod_read_unaligned(&bytes), &data[k..])
}

/// The default experiment (a test's fixture: it is valid).
fn default_experiment() -> arson_orchestrator::config::RunConfig {
    arson_orchestrator::config::validate(&Default::default())
        .unwrap_or_else(|e| panic!("the default experiment is refused: {e}"))
}

/// Every wire type (as a rogue process may publish them) through its receiver: an agent's
/// setup, run start, observations and peer messages (published packets and catch-up chunks);
/// the orchestrator's view of a reply. The first byte picks which.
pub fn wire(data: &[u8]) {
    let Some((&selector, data)) = data.split_first() else {
        return;
    };
    // A receiver configured and in a run, from the input's setup and run start (or, when the
    // setup is refused, the default experiment's). Only the orchestrator can publish a setup
    // (its topic admits one publisher), and it checks that the model fits the machine before
    // any agent starts: a setup asking for much work is not taken here, neither more than
    // 65 536 cells (the agent allocates its belief for every cell: 16 GB at the bound of 2^31)
    // nor more than 4 096 particle moves a decision (the planner's swarm does as many, each
    // over the whole plan).
    let (setup, data) = take::<Setup>(data);
    let small = u64::from(setup.grid_a) * u64::from(setup.grid_b) <= 1 << 16
        && u64::from(setup.planner.pso.particles) * u64::from(setup.planner.pso.iterations) <= 4096;
    let config = AgentConfig::from_setup(&setup)
        .ok()
        .filter(|_| small)
        .unwrap_or_else(|| {
            let cfg = default_experiment();
            cfg.agent_config(1, cfg.experiment_id())
        });
    let mut agent = Agent::new(config);
    let (start, data) = take::<RunStart>(data);
    // As the agent process does: a run start that tells fires off the grid is refused.
    if agent.fire_off_the_grid(&start).is_some() {
        return;
    }
    agent.begin_run(&start);
    match selector % 6 {
        0 => {
            let (packet, rest) = take::<PeerPacket>(data);
            for m in packet.messages() {
                let _ = agent.deliver(m);
            }
            decide(&mut agent, rest);
        }
        1 => {
            let (chunk, rest) = take::<CatchupChunk>(data);
            for m in chunk.entries().iter().filter_map(CatchupEntry::message) {
                let _ = agent.deliver(m);
            }
            decide(&mut agent, rest);
        }
        2 => decide(&mut agent, data),
        3 => {
            let (reply, _) = take::<Reply>(data);
            let _ = reply.confirmed().iter().map(|&c| u64::from(c)).sum::<u64>();
            let _ = reply.packet.messages().count();
        }
        4 => {
            let (command, rest) = take::<Command>(data);
            let (control, _) = take::<Control>(rest);
            // Checked only (an agent is made from a setup above).
            let _ = AgentConfig::from_setup(&control.setup);
            let _ = control.prior.values().len();
            let _ = agent.decide_expecting(&command.observation, command.expected_messages);
        }
        _ => {
            // Observations one after the other, as a run goes on.
            let mut rest = data;
            for _ in 0..8 {
                let (obs, next) = take::<Observation>(rest);
                let _ = agent.decide_expecting(&obs, 0);
                rest = next;
            }
        }
    }
}

fn decide(agent: &mut Agent, data: &[u8]) {
    let (obs, _) = take::<Observation>(data);
    let _ = agent.decide_expecting(&obs, obs.header.seq % 4);
}

/// A journal's bytes (torn by a crash, damaged on disk, or written by anyone): decoded, its
/// first run found and replayed on a fresh agent of each UAV, as a restart does.
pub fn journal(data: &[u8]) {
    let read = journal::decode(data);
    let Some(Record::RunStart {
        experiment_id,
        run,
        run_seed,
        ..
    }) = read.records.first().cloned()
    else {
        return;
    };
    let (_, records) = read.restorable(experiment_id, run);
    let start = RunStart {
        header: arson_protocol::Header::new(arson_protocol::ORCHESTRATOR_ID, experiment_id, run, 0),
        run_seed,
        n_fires: 0,
        slot: 0,
        fires: [0; arson_protocol::MAX_FIRES],
    };
    let decisions = records
        .iter()
        .filter(|r| matches!(r, Record::Decide { .. }))
        .count() as u64;
    let cfg = default_experiment();
    for uav in 0..2 {
        let config = cfg.agent_config(uav, experiment_id);
        let _ = journal::replay::replay(config, &start, &records, decisions);
    }
}

/// A config file (`arson run --config`): parsed and validated, alone and over the defaults.
pub fn config(data: &[u8]) {
    use arson_orchestrator::config::{RawConfig, validate};
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(raw) = toml::from_str::<RawConfig>(text) {
        let _ = validate(&raw);
        // Laid over the defaults, a config is itself: the overlay loses and changes nothing.
        let over = match RawConfig::default().overlaid_with(&raw) {
            Ok(over) => over,
            Err(e) => panic!("overlaying {raw:?}: {e}"),
        };
        assert_eq!(
            toml::to_string(&over).ok(),
            toml::to_string(&raw).ok(),
            "the overlay changed {raw:?}"
        );
        let _ = validate(&over);
    }
}

/// A sweep file (`arson sweep`): parsed and validated, its jobs built.
pub fn sweep(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = arson_lab::sweep::Sweep::parse(std::path::Path::new("fuzz.toml"), text, None);
}

/// A trace (`arson replay`, `arson plot-run`): a run read from it, then its page and picture.
pub fn trace(data: &[u8]) {
    use arson_lab::replay::{Parts, page, picture, read_run_from};
    for parts in [Parts::All, Parts::NoMessages] {
        if let Ok(run) = read_run_from(data, None, parts) {
            let _ = page::replay_page(&run, "fuzz");
            let _ = picture::run_picture(&run);
        }
    }
}

/// A prior map file (`arson run --prior-map`) on a grid of up to 16 x 16 the first byte picks.
pub fn prior_map(data: &[u8]) {
    let Some((&shape, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let a = u32::from(shape % 16) + 1;
    let b = u32::from(shape / 16) + 1;
    let _ = arson_orchestrator::prior_map::parse(text, a, b, 1);
}

/// A GeoJSON file: an area (`arson coverage --area-file`, in metres and in WGS84) checked as a
/// coverage area, and the zones of a prior map (`arson prior-map --zones`).
pub fn geojson(data: &[u8]) {
    use arson_field::area_file::{Coordinates, centre_origin, read_polygons, to_local};
    use arson_field::prior_zones::{Grid, zones_prior};
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(polygons) = read_polygons(text, Coordinates::LocalMetres) {
        let _ = arson_coverage::area::Area::new(polygons);
    }
    if let Ok(polygons) = read_polygons(text, Coordinates::Wgs84)
        && let Some(origin) = centre_origin(&polygons)
        && let Ok(frame) = arson_field::frame::LocalFrame::new(origin)
    {
        let _ = arson_coverage::area::Area::new(to_local(&polygons, &frame));
    }
    let grid = Grid {
        a: 8,
        b: 8,
        cell_m: 10.0,
    };
    let _ = zones_prior(text, Coordinates::LocalMetres, None, grid, 0.05);
}

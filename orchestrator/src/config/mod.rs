//! The configuration of an experiment: raw options (flags and TOML file) and their validation
//! into a [`RunConfig`] before any work starts.

use std::sync::Arc;

use arson_agents::SensorModel;
use arson_agents::config::AgentConfig;
use arson_agents::grid::Grid;
use arson_agents::policy::{Policy, registry};
use arson_agents::prior::PriorMap;
use arson_protocol::orchestrator_to_agent::MAX_IN_FLIGHT;
use arson_protocol::{MAX_AGENTS, MAX_FIRES};
use serde::{Deserialize, Serialize};

pub use arson_protocol::channel::ChannelParams;
pub use arson_protocol::params::PlannerParams;

#[cfg(feature = "process")]
pub mod engine_options;
mod error;
mod groups;
mod options;

use error::invalid;
pub use error::{ConfigError, readable_number};
use groups::{Group, validated};
pub use options::{
    RawConfig, TimeValue, assignments, describe_toml_error, duration_in_unit, parse_seed,
    policy_help, seconds,
};

use crate::clock::Kinematics;
use crate::faults::{FaultPlan, parse_kills};
use crate::prior_map::MapFile;
use crate::world::World;

/// Estimated model memory above which a configuration is refused, bytes (8 GiB).
pub const MODEL_MEMORY_BUDGET_BYTES: u64 = 8 << 30;

/// Largest number of runs of one experiment.
pub const MAX_RUNS: u64 = 10_000_000;

/// Which engine drives the agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Transport {
    /// Every agent in this process.
    Inproc,
    /// One `arson-agent` process per UAV, over iceoryx2.
    Ipc,
    /// One `arson-agent` process per UAV, over Zenoh (on this host or others; issue 16).
    Zenoh,
}

impl Transport {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Inproc => "inproc",
            Transport::Ipc => "ipc",
            Transport::Zenoh => "zenoh",
        }
    }

    /// Whether every UAV is an `arson-agent` process (`ipc` or `zenoh`).
    pub fn is_multi_process(self) -> bool {
        self != Transport::Inproc
    }
}

/// A validated experiment: every parameter resolved, units in the names.
///
/// Serializes as [`RunConfig::to_raw`]: the option names of the command line and config files.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(into = "RawConfig")]
pub struct RunConfig {
    /// Number of UAVs `M`. Default 1.
    pub agents: u32,
    /// The policy of every UAV. Default `greedy`.
    pub policy: Policy,
    /// Cells along x `A`. Default 10.
    pub grid_a: u32,
    /// Cells along y `B`. Default 10.
    pub grid_b: u32,
    /// Cell width `d_cell`, metres. Default 100.
    pub cell_m: f64,
    /// Speed `v`, metres per second. Default 22.
    pub speed_mps: f64,
    /// Loiter circle length `d_circle`, metres. Default 100.
    pub circle_m: f64,
    /// The sensor (`P_TP` default 0.9, `P_FP` 0.05) and the belief thresholds: the prior fire
    /// probability of a cell (default `fires / (A B)`; with a prior map, the map's mean) and
    /// the posterior that confirms a cell (default 0.95).
    pub sensor: SensorModel,
    /// Per-cell prior (`--prior-map FILE`: `B` lines of `A` probabilities, the first line the
    /// northern row, see [`crate::prior_map`]): every UAV starts each cell at its own prior, a
    /// cell of 0 is never flown to, and the fires are drawn from it unless `fire_map` is set.
    /// Default none (every cell at `prior`).
    pub prior_map: Option<MapFile>,
    /// The map the fires are drawn from (`--fire-map FILE`, same format: each cell's weight),
    /// to study a prior that is wrong. Default the prior map, else uniform.
    pub fire_map: Option<MapFile>,
    /// Fires per run. Default 1.
    pub fires: u32,
    /// The planned policies' plan length (default 5), replanning (default the plan's length)
    /// and particle swarm (30 particles, 50 iterations, `w` 0.72, `c1` and `c2` 1.49).
    pub planner: PlannerParams,
    /// Monte Carlo runs. Default 100.
    pub runs: u64,
    /// Experiment seed; run `i` is seeded with `keys::run_seed(seed, i)`. Default 0.
    pub seed: u64,
    /// Censoring time, hours of simulation time. Default 100.
    pub max_time_h: f64,
    /// Engine. Default `ipc`.
    pub transport: Transport,
    /// Scheduled and random losses of UAVs, and restarts. Default none.
    pub faults: FaultPlan,
    /// The radio link between UAVs (MODEL section 7). Default perfect: no loss, unlimited range
    /// and bandwidth, no latency, a queue of 64.
    pub channel: ChannelParams,
    /// Take the UAVs' decisions one at a time even when the latency would let several run at
    /// once (see [`RunConfig::lookahead_s`]); the results are the same. Default false.
    pub lockstep: bool,
    /// Runs under way at once in the agent processes (ipc, zenoh): each agent holds its UAV's
    /// state in each of them, and a batch of their decisions costs one wake-up each way; 1
    /// runs them one after the other. The results are the same. Default
    /// [`default_in_flight`]; 1 in-process (where runs spread over the cores instead).
    pub in_flight: u32,
}

/// Most runs in flight a default picks ([`default_in_flight`]).
pub const DEFAULT_IN_FLIGHT_CAP: u32 = 32;

/// The default of [`RunConfig::in_flight`]: every run up to [`DEFAULT_IN_FLIGHT_CAP`], within
/// the depth of the peer queues (each agent's queue from each other holds the backlog of every
/// run in flight: `peer_buffer` packets each, at most [`crate::ipc_limits::MAX_PEER_BUFFER`])
/// and within the shared memory they reserve
/// ([`crate::ipc_limits::DEFAULT_PEER_QUEUE_BYTES`]: it grows as M^2, so 256 UAVs on 50x50
/// get one); one with scheduled or random losses or restarts (so that by default a scheduled
/// loss kills the UAV's process; with more in flight it drops the UAV's state of its run alone,
/// the process kept for the others), and 1 in-process.
pub fn default_in_flight(
    transport: Transport,
    agents: u32,
    runs: u64,
    peer_buffer: usize,
    faults: &FaultPlan,
) -> u32 {
    if !transport.is_multi_process() || faults.has_any() {
        return 1;
    }
    let by_queue = (crate::ipc_limits::MAX_PEER_BUFFER / peer_buffer.max(1)).max(1) as u64;
    let by_memory = crate::ipc_limits::in_flight_within(
        agents,
        peer_buffer,
        crate::ipc_limits::DEFAULT_PEER_QUEUE_BYTES,
    );
    runs.min(u64::from(DEFAULT_IN_FLIGHT_CAP))
        .min(by_queue)
        .min(by_memory)
        .max(1) as u32
}

impl From<RunConfig> for RawConfig {
    fn from(cfg: RunConfig) -> RawConfig {
        cfg.to_raw()
    }
}

impl RunConfig {
    /// The options that give this configuration: every one set, derived defaults (`prior`,
    /// `replan-every`) resolved (`prior` left unset with a prior map, whose mean it is); an unlimited range or bandwidth, no kill schedule and no restart
    /// are left unset. `validate(&cfg.to_raw())` is `cfg` again.
    pub fn to_raw(&self) -> RawConfig {
        let kills: Vec<String> = self
            .faults
            .kills
            .iter()
            .map(|k| format!("{}@{}s", k.uav, k.t_s))
            .collect();
        let mut raw = RawConfig {
            agents: Some(i64::from(self.agents)),
            policy: Some(self.policy.name().to_string()),
            grid: Some(format!("{}x{}", self.grid_a, self.grid_b)),
            cell_m: Some(self.cell_m),
            speed: Some(self.speed_mps),
            circle_m: Some(self.circle_m),
            prior_map: self.prior_map.as_ref().map(|m| m.path.clone()),
            fire_map: self.fire_map.as_ref().map(|m| m.path.clone()),
            fires: Some(i64::from(self.fires)),
            runs: i64::try_from(self.runs).ok(),
            seed: Some(self.seed),
            max_time_h: Some(self.max_time_h),
            transport: Some(self.transport.name().to_string()),
            kill: (!kills.is_empty()).then(|| kills.join(",")),
            kill_random: Some(i64::from(self.faults.kill_random)),
            kill_window: Some(TimeValue::Seconds(self.faults.kill_window_s)),
            restart_after: self.faults.restart_after_s.map(TimeValue::Seconds),
            lockstep: Some(self.lockstep),
            in_flight: Some(i64::from(self.in_flight)),
            ..RawConfig::default()
        };
        self.sensor.write(&mut raw);
        self.planner.write(&mut raw);
        self.channel.write(&mut raw);
        if self.prior_map.is_some() {
            raw.prior = None;
        }
        raw
    }

    /// The configuration as a TOML file that `--config` reads back to this very configuration
    /// ([`RunConfig::to_raw`]).
    pub fn to_toml(&self) -> String {
        // Every value is a number, a text or a bool of a flat table: TOML can hold each.
        toml::to_string(&self.to_raw()).unwrap_or_else(|e| unreachable!("flat table: {e}"))
    }

    /// MODEL section 9's defaults.
    pub fn defaults() -> RunConfig {
        validate(&RawConfig::default()).unwrap_or_else(|_| unreachable!("the defaults are valid"))
    }

    /// The peer queue depth the multi-process engine needs for this configuration
    /// ([`crate::ipc_limits::peer_buffer`]).
    pub fn peer_buffer(&self) -> usize {
        crate::ipc_limits::peer_buffer([self.grid_a, self.grid_b], self.cell_m, self.circle_m)
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        Grid {
            a: self.grid_a,
            b: self.grid_b,
            cell_m: self.cell_m,
        }
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.grid().cells()
    }

    /// Speeds and lengths of the clock.
    pub fn kinematics(&self) -> Kinematics {
        Kinematics {
            cell_m: self.cell_m,
            circle_m: self.circle_m,
            speed_mps: self.speed_mps,
        }
    }

    /// Censoring time, seconds.
    pub fn max_time_s(&self) -> f64 {
        self.max_time_h * 3600.0
    }

    /// The agent configuration of UAV `uav_id`.
    pub fn agent_config(&self, uav_id: u32, experiment_id: u64) -> AgentConfig {
        AgentConfig {
            experiment_id,
            uav_id,
            agents: self.agents,
            grid: self.grid(),
            model: self.sensor,
            policy: self.policy,
            circle_m: self.circle_m,
            planner: self.planner,
            channel: self.channel,
            prior_map: self.shared_prior_map(),
        }
    }

    /// The per-cell prior, shared (every agent of the experiment holds the same one).
    pub fn shared_prior_map(&self) -> Option<Arc<PriorMap>> {
        self.prior_map.as_ref().map(|m| m.map.clone())
    }

    /// The fires of the run seeded `run_seed`: drawn from the fire map, else the prior map, else
    /// uniformly.
    pub fn draw_world(&self, run_seed: u64) -> World {
        match self.fire_map.as_ref().or(self.prior_map.as_ref()) {
            Some(m) => World::draw_weighted(run_seed, m.map.values(), self.fires as usize),
            None => World::draw(run_seed, self.cells(), self.fires as usize),
        }
    }

    /// The clock's lookahead, seconds: arrivals less than this apart cannot influence each other,
    /// so their decisions may be taken at the same time. A message reaches no one before the
    /// latency has passed, and no UAV arrives twice within its shortest leg (a move to a
    /// neighbouring cell, or a loiter circle), so it is the smaller of the two (a hair less, so
    /// that rounding never puts a UAV's next arrival inside the window); 0 under `--lockstep`,
    /// without latency, or with one UAV.
    pub fn lookahead_s(&self) -> f64 {
        if self.lockstep || self.agents < 2 {
            return 0.0;
        }
        let shortest_leg_s = self.cell_m.min(self.circle_m) / self.speed_mps;
        self.channel.latency_s.min(shortest_leg_s) * (1.0 - 1e-9)
    }

    /// A short name for the experiment id of the headers: a hash of the configuration.
    pub fn experiment_id(&self) -> u64 {
        arson_protocol::keys::mix64(self.seed ^ 0x4152_534f_6e00_0001)
    }
}

/// Parses `AxB` (e.g. `10x10`) into `(A, B)`.
pub fn parse_grid(text: &str) -> Result<(u32, u32), ConfigError> {
    let bad = || {
        invalid(
            "grid",
            format!("{text:?}"),
            "AxB with whole numbers A, B >= 1, e.g. 10x10",
        )
    };
    let (a, b) = text.trim().split_once(['x', 'X']).ok_or_else(bad)?;
    let a: u32 = a.trim().parse().map_err(|_| bad())?;
    let b: u32 = b.trim().parse().map_err(|_| bad())?;
    if a == 0 || b == 0 {
        return Err(bad());
    }
    Ok((a, b))
}

fn count(key: &'static str, v: Option<i64>, default: u64, max: u64) -> Result<u64, ConfigError> {
    let v = v.unwrap_or(default as i64);
    if v < 1 || v as u64 > max {
        return Err(invalid(key, v, format!("a whole number from 1 to {max}")));
    }
    Ok(v as u64)
}

fn positive(key: &'static str, v: Option<f64>, default: f64) -> Result<f64, ConfigError> {
    let v = v.unwrap_or(default);
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(key, v, "a positive finite number"));
    }
    Ok(v)
}

/// Bytes of model state an experiment holds at once: every worker thread's fleet.
pub fn estimated_model_bytes(cells: u64, agents: u64, threads: u64) -> u64 {
    // Per agent and cell: counts 8, posterior 8, weight 8, confirmed 1, offset tables 16, FEE 12.
    const AGENT_BYTES_PER_CELL: u64 = 53;
    // Per run and cell: fire flag 1, sample counter 8.
    const WORLD_BYTES_PER_CELL: u64 = 9;
    // Small grids also keep every cell's greedy factor from every cell (`OffsetTable`).
    let full_table = if cells <= arson_agents::grid::FULL_TABLE_MAX_CELLS as u64 {
        cells * 8
    } else {
        0
    };
    let per_agent = cells.saturating_mul(AGENT_BYTES_PER_CELL + full_table);
    per_agent
        .saturating_mul(agents)
        .saturating_add(cells.saturating_mul(WORLD_BYTES_PER_CELL))
        .saturating_mul(threads)
}

fn validate_faults(raw: &RawConfig, agents: u32) -> Result<FaultPlan, ConfigError> {
    let mut plan = FaultPlan::none();
    if let Some(text) = &raw.kill {
        plan.kills =
            parse_kills(text).map_err(|e| invalid("kill", format!("{text:?}"), e.to_string()))?;
        if let Some(k) = plan.kills.iter().find(|k| k.uav >= agents) {
            return Err(invalid(
                "kill",
                format!("{text:?}"),
                format!(
                    "UAV ids from 0 to {} (M = {agents}); {} is not one",
                    agents - 1,
                    k.uav
                ),
            ));
        }
    }
    if let Some(k) = raw.kill_random {
        if k < 0 || k > i64::from(agents) {
            return Err(invalid(
                "kill-random",
                k,
                format!("a whole number of UAVs from 0 to M = {agents}"),
            ));
        }
        plan.kill_random = k as u32;
    }
    if let Some(w) = &raw.kill_window {
        plan.kill_window_s = w.seconds("kill-window")?;
        if plan.kill_window_s <= 0.0 {
            return Err(invalid(
                "kill-window",
                plan.kill_window_s,
                "a positive duration",
            ));
        }
    }
    if let Some(d) = &raw.restart_after {
        let d_s = d.seconds("restart-after")?;
        if d_s <= 0.0 {
            return Err(invalid("restart-after", d_s, "a positive duration"));
        }
        plan.restart_after_s = Some(d_s);
    }
    Ok(plan)
}

/// The prior map and the fire map of `raw`, read and checked against the grid, the fires and
/// each other: a fire map must not weigh a cell the prior map rules out.
fn validate_maps(
    raw: &RawConfig,
    grid: &Grid,
    fires: u32,
) -> Result<(Option<MapFile>, Option<MapFile>), ConfigError> {
    let read = |key: &'static str, path: &String| {
        crate::prior_map::read(path, grid, fires)
            .map_err(|e| invalid(key, format!("{path:?}"), e.to_string()))
    };
    let prior_map = raw
        .prior_map
        .as_ref()
        .map(|p| read("prior-map", p))
        .transpose()?;
    if prior_map.is_some()
        && let Some(prior) = raw.prior
    {
        return Err(invalid(
            "prior",
            prior,
            "unset with --prior-map (each cell's prior comes from the map)",
        ));
    }
    let fire_map = raw
        .fire_map
        .as_ref()
        .map(|p| read("fire-map", p))
        .transpose()?;
    if let (Some(prior), Some(fire)) = (&prior_map, &fire_map)
        && let Some(cell) =
            (0..grid.cells() as u32).find(|&c| fire.map.is_open(c) && !prior.map.is_open(c))
    {
        let [a, b] = grid.one_based(cell);
        return Err(invalid(
            "fire-map",
            format!("{:?}", fire.path),
            format!(
                "fires only where the prior map is above 0: cell ({a}, {b}) has weight {} in \
                 the fire map and prior 0 in {:?}, so no UAV would ever search it",
                fire.map.prior(cell),
                prior.path
            ),
        ));
    }
    Ok((prior_map, fire_map))
}

/// Validates raw options into a configuration, or names the first parameter that is wrong.
/// A prior map or a fire map is read from its file here. The steps, in the order their
/// refusals come: the fleet and policy, the grid, the flight, the sensor, the fires and prior,
/// the planner, the experiment, the engine, faults and channel, then what depends on all of
/// them (the engine's peer queues, the runs in flight).
pub fn validate(raw: &RawConfig) -> Result<RunConfig, ConfigError> {
    let agents = count("agents", raw.agents, 1, MAX_AGENTS as u64)? as u32;
    let policy = validate_policy(raw)?;
    let grid = validate_grid(raw, agents)?;
    let speed_mps = positive("speed", raw.speed, 22.0)?;
    let circle_m = positive("circle-m", raw.circle_m, 100.0)?;
    let cells = u64::from(grid.a) * u64::from(grid.b);
    if u64::from(agents) > cells {
        return Err(invalid(
            "agents",
            agents,
            format!(
                "at most one UAV per cell: the grid {}x{} has {cells} cells",
                grid.a, grid.b
            ),
        ));
    }
    let Prior {
        fires,
        sensor,
        prior_map,
        fire_map,
    } = validate_prior(raw, &grid)?;
    let planner = validated::<PlannerParams>(raw)?;
    let runs = count("runs", raw.runs, 100, MAX_RUNS)?;
    let seed = raw.seed.unwrap_or(0);
    let max_time_h = positive("max-time-h", raw.max_time_h, 100.0)?;
    let transport = validate_transport(raw, agents)?;
    policy
        .check(agents, &grid)
        .map_err(|limit| ConfigError::Invalid {
            key: limit.option,
            value: limit.value,
            allowed: limit.allowed,
        })?;
    let faults = validate_faults(raw, agents)?;
    let channel = validated::<ChannelParams>(raw)?;
    let mut cfg = RunConfig {
        faults,
        channel,
        lockstep: raw.lockstep.unwrap_or(false),
        in_flight: 1,
        agents,
        policy,
        grid_a: grid.a,
        grid_b: grid.b,
        cell_m: grid.cell_m,
        speed_mps,
        circle_m,
        sensor,
        prior_map,
        fire_map,
        fires,
        planner,
        runs,
        seed,
        max_time_h,
        transport,
    };
    if transport.is_multi_process() && cfg.peer_buffer() > crate::ipc_limits::MAX_PEER_BUFFER {
        return Err(invalid(
            "circle-m",
            circle_m,
            "with --transport ipc, a loiter circle and cell not so small against the area that one UAV \
             could decide over 4096 times during another's longest flight (use inproc)",
        ));
    }
    cfg.in_flight = validate_in_flight(raw.in_flight, &cfg)?;
    Ok(cfg)
}

/// `policy`: a name of the policy registry (default greedy).
fn validate_policy(raw: &RawConfig) -> Result<Policy, ConfigError> {
    let name = raw.policy.as_deref().unwrap_or("greedy");
    registry::find(name).ok_or_else(|| {
        invalid(
            "policy",
            format!("{name:?}"),
            format!("one of {}", registry::names()),
        )
    })
}

/// `grid` (at most 2^31 cells, and a model of `agents` UAVs that fits the memory budget) and
/// `cell-m` (the area's diagonal finite).
fn validate_grid(raw: &RawConfig, agents: u32) -> Result<Grid, ConfigError> {
    let (grid_a, grid_b) = parse_grid(raw.grid.as_deref().unwrap_or("10x10"))?;
    let cells = u64::from(grid_a) * u64::from(grid_b);
    if cells > 1 << 31 {
        return Err(invalid(
            "grid",
            format!("{grid_a}x{grid_b}"),
            "at most 2^31 cells",
        ));
    }
    let threads = rayon::current_num_threads() as u64;
    let bytes = estimated_model_bytes(cells, u64::from(agents), threads);
    if bytes > MODEL_MEMORY_BUDGET_BYTES {
        return Err(invalid(
            "grid",
            format!("{grid_a}x{grid_b}"),
            format!(
                "a grid whose model fits in {} GiB; {} cells x {agents} UAVs x {threads} threads needs about {} GiB",
                MODEL_MEMORY_BUDGET_BYTES >> 30,
                cells,
                bytes >> 30
            ),
        ));
    }
    let cell_m = positive("cell-m", raw.cell_m, 100.0)?;
    let diagonal_m = (f64::from(grid_a) * cell_m).hypot(f64::from(grid_b) * cell_m);
    if !diagonal_m.is_finite() {
        return Err(invalid(
            "cell-m",
            cell_m,
            "small enough that the area's diagonal is finite",
        ));
    }
    Ok(Grid {
        a: grid_a,
        b: grid_b,
        cell_m,
    })
}

/// The fires and what is believed of them before the search.
struct Prior {
    fires: u32,
    sensor: SensorModel,
    prior_map: Option<MapFile>,
    fire_map: Option<MapFile>,
}

/// `fires`, the maps, and the sensor with `prior` (the prior map's mean, else given, else
/// fires / (A B)) and `p-sure` (above every cell's prior, below 1).
fn validate_prior(raw: &RawConfig, grid: &Grid) -> Result<Prior, ConfigError> {
    let (grid_a, grid_b) = (grid.a, grid.b);
    let cells = u64::from(grid_a) * u64::from(grid_b);
    let fires = count("fires", raw.fires, 1, cells.min(MAX_FIRES as u64))? as u32;
    // The default prior, fires / (A B), is below 1 only with fewer fires than cells: without
    // --prior, that is what the user set wrong (the grid for one cell, else the fires).
    if raw.prior.is_none() && u64::from(fires) >= cells {
        return Err(if cells == 1 {
            invalid(
                "grid",
                format!("{grid_a}x{grid_b}"),
                "at least 2 cells: with one, the fire is known before the search starts",
            )
        } else {
            invalid(
                "fires",
                fires,
                format!(
                    "fewer than the grid's {cells} cells (a whole number from 1 to {}): the \
                     default prior, fires / (A B), must stay below 1",
                    (cells - 1).min(MAX_FIRES as u64)
                ),
            )
        });
    }
    let (prior_map, fire_map) = validate_maps(raw, grid, fires)?;
    let mut sensor = SensorModel::read(raw);
    sensor.prior = match &prior_map {
        Some(m) => m.map.mean(),
        None => raw.prior.unwrap_or(f64::from(fires) / cells as f64),
    };
    if let Some(m) = &prior_map
        && !(sensor.p_sure > m.map.max() && sensor.p_sure < 1.0)
    {
        return Err(invalid(
            "p-sure",
            sensor.p_sure,
            format!(
                "it must be above every cell's prior (the prior map's largest is {}) and below 1",
                m.map.max()
            ),
        ));
    }
    Group::check(&sensor).map_err(|e| groups::refused(raw, e))?;
    Ok(Prior {
        fires,
        sensor,
        prior_map,
        fire_map,
    })
}

/// `transport` (default ipc), and at most [`crate::ipc_limits::MAX_IPC_AGENTS`] UAVs with one
/// process each.
fn validate_transport(raw: &RawConfig, agents: u32) -> Result<Transport, ConfigError> {
    let transport = match raw.transport.as_deref().unwrap_or("ipc") {
        "inproc" => Transport::Inproc,
        "ipc" => Transport::Ipc,
        "zenoh" => Transport::Zenoh,
        other => {
            return Err(invalid(
                "transport",
                format!("{other:?}"),
                "ipc, zenoh or inproc",
            ));
        }
    };
    if transport.is_multi_process() && agents > crate::ipc_limits::MAX_IPC_AGENTS {
        return Err(invalid(
            "agents",
            agents,
            format!(
                "at most {} with --transport {} (use inproc for more)",
                crate::ipc_limits::MAX_IPC_AGENTS,
                transport.name()
            ),
        ));
    }
    Ok(transport)
}

/// `in-flight`: 1 to [`MAX_IN_FLIGHT`] runs, within the peer queues' depth and the shared
/// memory they reserve ([`crate::ipc_limits::MAX_PEER_QUEUE_BYTES`]); more than the runs is the
/// runs. In-process it must be 1 (or unset).
fn validate_in_flight(given: Option<i64>, cfg: &RunConfig) -> Result<u32, ConfigError> {
    let peer_buffer = cfg.peer_buffer();
    let Some(k) = given else {
        return Ok(default_in_flight(
            cfg.transport,
            cfg.agents,
            cfg.runs,
            peer_buffer,
            &cfg.faults,
        ));
    };
    let by_queue = (crate::ipc_limits::MAX_PEER_BUFFER / peer_buffer.max(1)).max(1) as i64;
    let max_bytes = crate::ipc_limits::MAX_PEER_QUEUE_BYTES;
    let by_memory = crate::ipc_limits::in_flight_within(cfg.agents, peer_buffer, max_bytes)
        .min(i64::MAX as u64) as i64;
    let most = i64::from(MAX_IN_FLIGHT).min(by_queue).min(by_memory);
    if !(1..=most).contains(&k) {
        return Err(invalid(
            "in-flight",
            k,
            format!(
                "1 to {most} runs (at most {MAX_IN_FLIGHT}; {by_queue} for this grid, whose \
                 peer queues hold {peer_buffer} packets of each run; {by_memory} for {} UAVs, \
                 whose peer queues reserve {} MiB of shared memory a run, at most {} GiB in \
                 all)",
                cfg.agents,
                crate::ipc_limits::peer_queue_bytes(cfg.agents, peer_buffer, 1) >> 20,
                max_bytes >> 30
            ),
        ));
    }
    if k > 1 && !cfg.transport.is_multi_process() {
        return Err(invalid(
            "in-flight",
            k,
            "1 with --transport inproc (runs spread over the cores there); more with ipc or zenoh",
        ));
    }
    Ok((k as u64).min(cfg.runs) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw() -> RawConfig {
        RawConfig::default()
    }

    #[test]
    fn a_prior_map_is_read_checked_against_the_fire_map_and_round_trips() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let write = |name: &str, text: &str| {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
            path.to_string_lossy().into_owned()
        };
        // 3x2: the north row first; cell (1, 1) is 0.
        let prior = write("prior.csv", "0.1,0.2,0.3\n0,0.2,0.2\n");
        let fire = write("fire.csv", "0.5,0,0\n0,0,0.5\n");
        let bad_fire = write("bad.csv", "0,0,0\n0.5,0,0\n");
        let with = |prior_map: Option<&str>, fire_map: Option<&str>| RawConfig {
            grid: Some("3x2".into()),
            prior_map: prior_map.map(str::to_string),
            fire_map: fire_map.map(str::to_string),
            ..raw()
        };
        let c = validate(&with(Some(&prior), Some(&fire))).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            (c.sensor.prior - 1.0 / 6.0).abs() < 1e-15,
            "the mean: {}",
            c.sensor.prior
        );
        let map = c.prior_map.as_ref().map(|m| m.map.values().to_vec());
        assert_eq!(map, Some(vec![0.0, 0.2, 0.2, 0.1, 0.2, 0.3]));
        assert_eq!(validate(&c.to_raw()), Ok(c.clone()));
        assert_eq!(c.to_raw().prior, None);
        // Fires only where the fire map weighs a cell: (1, 2) and (3, 1).
        for run in 0..50 {
            let fires = c.draw_world(run).fires().to_vec();
            assert!(fires == [2] || fires == [3], "{fires:?}");
        }
        let e = validate(&with(Some(&prior), Some(&bad_fire))).err();
        assert!(
            e.as_ref()
                .is_some_and(|e| e.to_string().contains("cell (1, 1) has weight 0.5")),
            "{e:?}"
        );
        // A fire map alone: the belief stays uniform at fires / (A B).
        let c = validate(&with(None, Some(&bad_fire))).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (c.sensor.prior, c.draw_world(7).fires()),
            (1.0 / 6.0, &[0][..])
        );
        let e = validate(&RawConfig {
            p_sure: Some(0.25),
            ..with(Some(&prior), None)
        });
        assert!(e.is_err_and(|e| e.to_string().contains("the prior map's largest is 0.3")));
    }

    /// Every option away from its default, and the awkward values: a seed above TOML's signed
    /// integers, a kill time that is not a whole number of seconds, a derived prior.
    fn unusual() -> RawConfig {
        toml::from_str(
            r#"
            agents = 3
            policy = "odds-time"
            grid = "7x5"
            cell-m = 80.5
            speed = 17.25
            circle-m = 63.0
            ptp = 0.8
            pfp = 0.1
            fires = 2
            p-sure = 0.97
            plan-len = 4
            replan-every = 2
            pso-particles = 11
            pso-iterations = 12
            pso-w = 0.5
            pso-c1 = 1.25
            pso-c2 = 1.75
            runs = 17
            seed = "18446744073709551615"
            max-time-h = "90min"
            transport = "inproc"
            kill = "2@300.125s,0@20min"
            kill-random = 1
            kill-window = "2h"
            restart-after = "5min"
            drop = 0.25
            range-m = 450.0
            latency-s = "2min"
            bandwidth = 0.5
            bandwidth-queue = 9
            lockstep = true
            "#,
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn runs_in_flight_default_to_every_run_up_to_the_cap_and_one_with_faults_or_in_process() {
        let of = |raw: RawConfig| validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let runs = |n| RawConfig {
            runs: Some(n),
            ..RawConfig::default()
        };
        assert_eq!(of(runs(5)).in_flight, 5);
        assert_eq!(of(runs(1000)).in_flight, DEFAULT_IN_FLIGHT_CAP);
        let inproc = RawConfig {
            transport: Some("inproc".into()),
            ..runs(50)
        };
        assert_eq!(of(inproc).in_flight, 1);
        let killed = RawConfig {
            agents: Some(3),
            kill: Some("1@5min".into()),
            ..runs(50)
        };
        assert_eq!(of(killed).in_flight, 1);
        let restarted = RawConfig {
            restart_after: Some(TimeValue::Text("5min".into())),
            ..runs(50)
        };
        assert_eq!(of(restarted).in_flight, 1);
        // More than the runs is the runs.
        let many = RawConfig {
            in_flight: Some(10),
            ..runs(3)
        };
        assert_eq!(of(many).in_flight, 3);
        // Every run in flight leaves up to a peer buffer of packets in each queue: at most
        // MAX_PEER_BUFFER in all.
        let big = RawConfig {
            grid: Some("50x50".into()),
            ..runs(1000)
        };
        let most = (crate::ipc_limits::MAX_PEER_BUFFER / of(big.clone()).peer_buffer()) as i64;
        assert!(most < i64::from(DEFAULT_IN_FLIGHT_CAP) * 2, "{most}");
        let at_most = RawConfig {
            in_flight: Some(most),
            ..big.clone()
        };
        assert_eq!(i64::from(of(at_most).in_flight), most);
        let beyond = RawConfig {
            in_flight: Some(most + 1),
            ..big
        };
        let e = validate(&beyond)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains("in-flight") && e.contains(&format!("1 to {most}")),
            "{e}"
        );
    }

    /// Regression (issue 31): the default put 20 runs in flight for 256 UAVs on 50x50, whose
    /// peer queues then reserved 37 GB of shared memory, and the kernel killed agents for want
    /// of memory on a 24 GiB machine. The default now keeps the reservation within 2 GiB, and a
    /// given number within 16 GiB.
    #[test]
    fn runs_in_flight_are_bounded_by_the_shared_memory_of_the_peer_queues() {
        use crate::ipc_limits::{DEFAULT_PEER_QUEUE_BYTES, MAX_PEER_QUEUE_BYTES, peer_queue_bytes};
        let of = |agents: i64, grid: &str, in_flight: Option<i64>| {
            validate(&RawConfig {
                agents: Some(agents),
                grid: Some(grid.into()),
                runs: Some(1000),
                in_flight,
                ..RawConfig::default()
            })
        };
        let swarm = of(256, "50x50", None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(swarm.in_flight, 1);
        // A small swarm keeps the cap; the reservation of each default is within its budget.
        for (agents, grid) in [(4, "10x10"), (16, "20x20"), (64, "20x20"), (128, "20x20")] {
            let cfg = of(agents, grid, None).unwrap_or_else(|e| panic!("{e}"));
            let bytes = peer_queue_bytes(cfg.agents, cfg.peer_buffer(), cfg.in_flight);
            assert!(bytes <= DEFAULT_PEER_QUEUE_BYTES, "M={agents}: {bytes}");
            let one_more = peer_queue_bytes(cfg.agents, cfg.peer_buffer(), cfg.in_flight + 1);
            assert!(
                cfg.in_flight == DEFAULT_IN_FLIGHT_CAP || one_more > DEFAULT_PEER_QUEUE_BYTES,
                "M={agents}: {} in flight, room for more",
                cfg.in_flight
            );
        }
        assert_eq!(
            of(16, "20x20", None).map(|c| c.in_flight).ok(),
            Some(DEFAULT_IN_FLIGHT_CAP)
        );
        // Given: up to 16 GiB, then an error that names the limit.
        let most = MAX_PEER_QUEUE_BYTES / peer_queue_bytes(256, swarm.peer_buffer(), 1);
        let most = i64::try_from(most).unwrap_or(i64::MAX);
        assert!(of(256, "50x50", Some(most)).is_ok());
        let e = of(256, "50x50", Some(most + 1))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains(&format!("1 to {most} runs")) && e.contains("shared memory"),
            "{e}"
        );
    }

    #[test]
    fn a_configuration_reads_back_from_its_toml_to_itself() {
        for raw in [raw(), unusual()] {
            let cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
            let text = cfg.to_toml();
            let again: RawConfig = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(validate(&again), Ok(cfg.clone()), "{text}");
            assert_eq!(validate(&cfg.to_raw()), Ok(cfg));
        }
        let cfg = validate(&unusual()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(cfg.seed, u64::MAX);
        assert_eq!(
            cfg.sensor.prior,
            2.0 / 35.0,
            "the derived prior is printed resolved"
        );
        assert!(cfg.to_toml().contains("seed = \"18446744073709551615\""));
        assert!(
            raw().seed.is_none()
                && validate(&raw()).is_ok_and(|c| c.to_toml().contains("seed = 0\n"))
        );
    }

    #[test]
    fn keys_are_the_fields_of_a_config_file() {
        let v = serde_json::to_value(RawConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        let mut fields: Vec<&str> = v
            .as_object()
            .map_or(vec![], |o| o.keys().map(String::as_str).collect());
        let mut keys = RawConfig::keys();
        fields.sort_unstable();
        keys.sort_unstable();
        assert_eq!(fields, keys);
    }

    /// The default an option's help states is the one validation gives: an option's default
    /// is written where its group reads it, and the help that shows it cannot drift from it.
    #[test]
    fn every_default_the_help_states_is_the_default_given() {
        use clap::Args as _;
        let given =
            toml::Table::try_from(RunConfig::defaults().to_raw()).unwrap_or_else(|e| panic!("{e}"));
        let command = RawConfig::augment_args(clap::Command::new("defaults"));
        let mut checked = 0;
        for arg in command.get_arguments() {
            let (Some(key), Some(help)) = (arg.get_long(), arg.get_help()) else {
                continue;
            };
            let help = help.to_string().replace('\n', " ");
            let Some((_, rest)) = help.split_once("[default: ") else {
                continue;
            };
            let stated = rest.split(']').next().unwrap_or_default().trim();
            let Ok(number) = stated.parse::<f64>() else {
                if stated.contains('x') {
                    assert_eq!(
                        given.get(key).and_then(|v| v.as_str()),
                        Some(stated),
                        "{key}"
                    );
                    checked += 1;
                }
                continue;
            };
            let value = match given.get(key) {
                Some(toml::Value::Integer(i)) => *i as f64,
                Some(toml::Value::Float(f)) => *f,
                other => panic!("{key}: the help says {stated}, the default is {other:?}"),
            };
            assert_eq!(value, number, "{key}: the help says {stated}");
            checked += 1;
        }
        assert!(checked >= 20, "only {checked} defaults checked");
    }

    #[test]
    fn the_json_config_uses_the_option_names() {
        let cfg = validate(&unusual()).unwrap_or_else(|e| panic!("{e}"));
        let v = serde_json::to_value(&cfg).unwrap_or_else(|e| panic!("{e}"));
        let keys: Vec<&str> = v
            .as_object()
            .map_or(vec![], |o| o.keys().map(String::as_str).collect());
        for key in [
            "ptp",
            "pfp",
            "cell-m",
            "grid",
            "speed",
            "drop",
            "latency-s",
            "kill",
            "max-time-h",
        ] {
            assert!(keys.contains(&key), "{key} missing from {keys:?}");
        }
        for old in ["p_tp", "grid_a", "cell_m", "speed_mps", "channel", "faults"] {
            assert!(!keys.contains(&old), "{old} still in {keys:?}");
        }
        assert_eq!(v["grid"], "7x5");
        assert_eq!(v["max-time-h"], 1.5);
        assert_eq!(v["latency-s"], 120.0);
    }

    fn key_of(r: Result<RunConfig, ConfigError>) -> &'static str {
        match r {
            Err(ConfigError::Invalid { key, .. }) => key,
            other => panic!("expected an invalid parameter, got {other:?}"),
        }
    }

    #[test]
    fn huge_and_tiny_numbers_are_named_as_written_not_in_full() {
        assert_eq!(readable_number(format!("{}", 1e308)), "1e308");
        assert_eq!(readable_number(format!("{}", 2.5e-300)), "2.5e-300");
        assert_eq!(readable_number("0.25".into()), "0.25");
        assert_eq!(readable_number("clever".into()), "clever");
    }

    #[test]
    fn defaults_follow_spec_section_9() {
        let c = RunConfig::defaults();
        assert_eq!((c.grid_a, c.grid_b, c.agents, c.fires), (10, 10, 1, 1));
        assert_eq!((c.cell_m, c.speed_mps, c.circle_m), (100.0, 22.0, 100.0));
        assert_eq!(
            (
                c.sensor.p_tp,
                c.sensor.p_fp,
                c.sensor.prior,
                c.sensor.p_sure
            ),
            (0.9, 0.05, 0.01, 0.95)
        );
        assert_eq!(
            (
                c.runs,
                c.planner.plan_len,
                c.planner.replan_every,
                c.max_time_h
            ),
            (100, 5, 5, 100.0)
        );
    }

    #[test]
    fn every_bad_value_names_its_parameter() {
        let cases: Vec<(RawConfig, &str)> = vec![
            (
                RawConfig {
                    ptp: Some(1.5),
                    ..raw()
                },
                "ptp",
            ),
            (
                RawConfig {
                    ptp: Some(f64::NAN),
                    ..raw()
                },
                "ptp",
            ),
            (
                RawConfig {
                    pfp: Some(-0.1),
                    ..raw()
                },
                "pfp",
            ),
            (
                RawConfig {
                    ptp: Some(0.3),
                    pfp: Some(0.3),
                    ..raw()
                },
                "ptp",
            ),
            (
                RawConfig {
                    prior: Some(0.0),
                    ..raw()
                },
                "prior",
            ),
            (
                RawConfig {
                    prior: Some(1.0),
                    ..raw()
                },
                "prior",
            ),
            (
                RawConfig {
                    p_sure: Some(1.0),
                    ..raw()
                },
                "p-sure",
            ),
            (
                RawConfig {
                    p_sure: Some(0.005),
                    ..raw()
                },
                "p-sure",
            ),
            (
                RawConfig {
                    grid: Some("10by10".into()),
                    ..raw()
                },
                "grid",
            ),
            (
                RawConfig {
                    grid: Some("0x10".into()),
                    ..raw()
                },
                "grid",
            ),
            (
                RawConfig {
                    grid: Some("-3x10".into()),
                    ..raw()
                },
                "grid",
            ),
            (
                RawConfig {
                    grid: Some("100000x100000".into()),
                    ..raw()
                },
                "grid",
            ),
            (
                RawConfig {
                    cell_m: Some(0.0),
                    ..raw()
                },
                "cell-m",
            ),
            (
                RawConfig {
                    speed: Some(-22.0),
                    ..raw()
                },
                "speed",
            ),
            (
                RawConfig {
                    circle_m: Some(f64::INFINITY),
                    ..raw()
                },
                "circle-m",
            ),
            (
                RawConfig {
                    agents: Some(0),
                    ..raw()
                },
                "agents",
            ),
            (
                RawConfig {
                    runs: Some(-1),
                    ..raw()
                },
                "runs",
            ),
            (
                RawConfig {
                    fires: Some(101),
                    ..raw()
                },
                "fires",
            ),
            (
                RawConfig {
                    plan_len: Some(0),
                    ..raw()
                },
                "plan-len",
            ),
            (
                RawConfig {
                    plan_len: Some(65),
                    ..raw()
                },
                "plan-len",
            ),
            (
                RawConfig {
                    replan_every: Some(6),
                    ..raw()
                },
                "replan-every",
            ),
            (
                RawConfig {
                    max_time_h: Some(0.0),
                    ..raw()
                },
                "max-time-h",
            ),
            (
                RawConfig {
                    policy: Some("smart".into()),
                    ..raw()
                },
                "policy",
            ),
            (
                RawConfig {
                    transport: Some("tcp".into()),
                    ..raw()
                },
                "transport",
            ),
            (
                RawConfig {
                    policy: Some("coverage".into()),
                    agents: Some(11),
                    ..raw()
                },
                "agents",
            ),
        ];
        for (cfg, key) in cases {
            assert_eq!(key_of(validate(&cfg)), key, "{cfg:?}");
        }
    }

    #[test]
    fn prior_defaults_to_fires_over_cells_and_file_is_overridden_by_flags() {
        let c = validate(&RawConfig {
            grid: Some("20x5".into()),
            fires: Some(4),
            ..raw()
        });
        assert_eq!(c.map(|c| c.sensor.prior).ok(), Some(0.04));
        let file = RawConfig {
            ptp: Some(0.75),
            runs: Some(7),
            ..raw()
        };
        let flags = RawConfig {
            ptp: Some(0.5),
            ..raw()
        };
        let merged = file.overlaid_with(&flags).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((merged.ptp, merged.runs), (Some(0.5), Some(7)));
    }

    #[test]
    fn grid_parsing() {
        assert_eq!(parse_grid("10x12").ok(), Some((10, 12)));
        assert_eq!(parse_grid(" 3X4 ").ok(), Some((3, 4)));
        for bad in ["", "10", "x", "10x", "ax3", "1.5x2", "3x4x5"] {
            assert!(parse_grid(bad).is_err(), "{bad}");
        }
    }
}

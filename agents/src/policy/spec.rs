//! The policy seam: the trait every search policy implements ([`SearchPolicy`]), the
//! description it is registered under ([`PolicySpec`]), and the handle a configuration holds
//! ([`Policy`]).

use std::collections::VecDeque;
use std::fmt;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::context::DecisionContext;
use super::params::PolicyParams;
use crate::grid::Grid;

/// What a policy is told when a run starts.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    /// The run's seed: a policy that draws random numbers reseeds its stream from it (keyed by
    /// its UAV and a purpose of its own, see `arson_protocol::keys`), so that runs are
    /// reproducible one by one.
    pub run_seed: u64,
    /// The fire cells of the run, in the order the world drew them: only for a policy whose
    /// [`PolicySpec::needs_fires`] is set (the psychic oracle); empty for every other.
    pub fires: &'a [u32],
}

impl RunInfo<'static> {
    /// A run of seed `run_seed` told no fires.
    pub fn seeded(run_seed: u64) -> Self {
        Self {
            run_seed,
            fires: &[],
        }
    }
}

/// One UAV's search policy: its private state and how it decides.
///
/// The agent calls [`SearchPolicy::start_run`] at each run start and
/// [`SearchPolicy::decide`] at each arrival (and at `t = 0`), after the sample there and every
/// message delivered by then have been applied to the belief. The policy's whole state is its
/// serde form: a checkpoint holds it, a restarted agent process gets it back and must then
/// decide exactly as the policy would have (mark scratch buffers `#[serde(skip)]`).
///
/// A policy is pure: no I/O, no clock, no randomness but from [`RunInfo::run_seed`].
pub trait SearchPolicy: Clone + fmt::Debug + Send + Serialize + DeserializeOwned + 'static {
    /// A run begins: forget the last one, reseed any random stream. Nothing by default.
    fn start_run(&mut self, run: &RunInfo<'_>) {
        let _ = run;
    }

    /// Chooses where to fly: on return `route` holds the waypoints to fly, the next one first
    /// (on entry it holds what is left of the last ones). The first one is the UAV's next
    /// target; the first [`super::odds_time::CLAIM_DEPTH`] are announced to the other UAVs as
    /// its plan. Left empty, the UAV loiters where it is.
    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>);
}

/// A [`SearchPolicy`] behind a pointer: what the agent holds. Implemented for every
/// `SearchPolicy`; not to be implemented by hand.
pub trait DynPolicy: fmt::Debug + Send {
    /// [`SearchPolicy::start_run`].
    fn start_run(&mut self, run: &RunInfo<'_>);
    /// [`SearchPolicy::decide`].
    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>);
    /// The policy's state as bytes (postcard).
    fn save(&self) -> Result<Vec<u8>, postcard::Error>;
    /// Takes back a state [`DynPolicy::save`] made.
    fn load(&mut self, bytes: &[u8]) -> Result<(), postcard::Error>;
    /// A copy.
    fn clone_box(&self) -> Box<dyn DynPolicy>;
}

impl<T: SearchPolicy> DynPolicy for T {
    fn start_run(&mut self, run: &RunInfo<'_>) {
        SearchPolicy::start_run(self, run);
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        SearchPolicy::decide(self, ctx, route);
    }

    fn save(&self) -> Result<Vec<u8>, postcard::Error> {
        postcard::to_stdvec(self)
    }

    fn load(&mut self, bytes: &[u8]) -> Result<(), postcard::Error> {
        *self = postcard::from_bytes(bytes)?;
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn DynPolicy> {
        Box::new(self.clone())
    }
}

impl Clone for Box<dyn DynPolicy> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// A limit a policy puts on the experiment, broken: which option, its value, what is allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{option} = {value}: {allowed}")]
pub struct PolicyLimit {
    /// The option (as the command line names it: `agents`, `grid`).
    pub option: &'static str,
    /// Its value, printed.
    pub value: String,
    /// What the policy allows.
    pub allowed: String,
}

/// A registered policy: its name, what it needs, and how to make one for a UAV.
///
/// Made with [`PolicySpec::new`] and the `with_` methods, as a `static`, and listed in the
/// registry (see [`super::registry`]).
pub struct PolicySpec {
    /// The name on the command line, in config files, on the wire and in every output:
    /// 1 to 32 characters of `a-z`, `0-9` and `-`.
    pub name: &'static str,
    /// One line for `--help` and `arson policies`.
    pub summary: &'static str,
    /// Whether the agent keeps future evidence estimates from the other UAVs' plans for it
    /// ([`DecisionContext::fee`] is then `Some`).
    pub uses_fee: bool,
    /// Whether it is told the run's fire cells ([`RunInfo::fires`]): the psychic oracle, a
    /// lower bound, not a search.
    pub needs_fires: bool,
    /// The policy that this one is, run for run, when there is one UAV (`greedy-split` is
    /// `greedy` alone): tables leave it out at M = 1, and a test holds it to that.
    pub alone_as: Option<&'static str>,
    /// Whether a decision costs far more than a scan of the grid (a PSO plan): long tables run
    /// it over fewer runs, and the equality tests over fewer runs and iterations.
    pub costly: bool,
    /// What it asks of the experiment beyond the model's own limits (`Ok` by default): checked
    /// with the rest of the configuration before anything runs, and by every agent at setup.
    pub check: fn(agents: u32, grid: &Grid) -> Result<(), PolicyLimit>,
    /// The policy of UAV `params.uav_id`, before its first run.
    pub make: fn(params: &PolicyParams<'_>) -> Box<dyn DynPolicy>,
}

fn any_experiment(_agents: u32, _grid: &Grid) -> Result<(), PolicyLimit> {
    Ok(())
}

impl PolicySpec {
    /// A policy `name` that `make` makes for each UAV; no future evidence, no oracle, no limit.
    pub const fn new(
        name: &'static str,
        summary: &'static str,
        make: fn(params: &PolicyParams<'_>) -> Box<dyn DynPolicy>,
    ) -> Self {
        Self {
            name,
            summary,
            uses_fee: false,
            needs_fires: false,
            alone_as: None,
            costly: false,
            check: any_experiment,
            make,
        }
    }

    /// The policy reads future evidence estimates ([`PolicySpec::uses_fee`]).
    pub const fn with_fee(mut self) -> Self {
        self.uses_fee = true;
        self
    }

    /// The policy is told the fires ([`PolicySpec::needs_fires`]).
    pub const fn with_fires(mut self) -> Self {
        self.needs_fires = true;
        self
    }

    /// With one UAV the policy is `policy`, run for run ([`PolicySpec::alone_as`]).
    pub const fn alone_as(mut self, policy: &'static str) -> Self {
        self.alone_as = Some(policy);
        self
    }

    /// The policy's decisions are costly ([`PolicySpec::costly`]).
    pub const fn costly(mut self) -> Self {
        self.costly = true;
        self
    }

    /// The policy's limit on the experiment ([`PolicySpec::check`]).
    pub const fn with_check(
        mut self,
        check: fn(agents: u32, grid: &Grid) -> Result<(), PolicyLimit>,
    ) -> Self {
        self.check = check;
        self
    }
}

impl fmt::Debug for PolicySpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PolicySpec")
            .field("name", &self.name)
            .field("uses_fee", &self.uses_fee)
            .field("needs_fires", &self.needs_fires)
            .field("alone_as", &self.alone_as)
            .field("costly", &self.costly)
            .finish_non_exhaustive()
    }
}

/// A registered policy, as a configuration holds it: compares, prints and serializes as its
/// name.
#[derive(Clone, Copy)]
pub struct Policy(&'static PolicySpec);

impl Policy {
    /// The policy `spec` (registered or not: the registry is consulted by name, at the edges).
    pub const fn of(spec: &'static PolicySpec) -> Self {
        Self(spec)
    }

    /// Its description.
    pub fn spec(self) -> &'static PolicySpec {
        self.0
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        self.0.name
    }

    /// [`PolicySpec::uses_fee`].
    pub fn uses_fee(self) -> bool {
        self.0.uses_fee
    }

    /// [`PolicySpec::needs_fires`].
    pub fn needs_fires(self) -> bool {
        self.0.needs_fires
    }

    /// [`PolicySpec::check`].
    pub fn check(self, agents: u32, grid: &Grid) -> Result<(), PolicyLimit> {
        (self.0.check)(agents, grid)
    }

    /// [`PolicySpec::make`].
    pub fn make(self, params: &PolicyParams<'_>) -> Box<dyn DynPolicy> {
        (self.0.make)(params)
    }
}

impl PartialEq for Policy {
    fn eq(&self, other: &Self) -> bool {
        self.0.name == other.0.name
    }
}

impl Eq for Policy {}

impl fmt::Debug for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Policy({})", self.0.name)
    }
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name)
    }
}

impl Serialize for Policy {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.0.name)
    }
}

//! The options of an experiment as given ([`RawConfig`]): each defined once, as a field with its
//! flag, config-file and `--set` key, JSON name and help; the command line, config files,
//! `--set` and every JSON `config` object read and write these fields.

use std::path::Path;

use arson_agents::policy::registry;
use serde::{Deserialize, Serialize};

use super::error::{ConfigError, invalid};
use crate::faults::parse_duration_s;

/// Options as given, before validation: every field optional, from flags or a TOML file.
///
/// TOML keys are the flag names without the leading dashes (`cell-m = 100.0`).
/// The same names are used in the `config` object of every JSON output (`arson run --json`,
/// manifests): a validated [`RunConfig`](super::RunConfig) serializes as the `RawConfig` that gives it
/// ([`RunConfig::to_raw`](super::RunConfig::to_raw)), and `arson run --print-config` prints that as TOML.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawConfig {
    /// Number of UAVs M: 1 to 1024 in-process, at most 256 with one process each (ipc,
    /// zenoh), and at most one per cell [default: 1].
    #[arg(
        long,
        value_name = "UAVS",
        visible_alias = "uavs",
        allow_negative_numbers = true
    )]
    pub agents: Option<i64>,
    #[arg(
        long,
        value_name = "NAME",
        help = policy_help(),
        value_parser = Offered(policy_names),
        hide_possible_values = true
    )]
    /// The policy's name (the help lists the registered ones).
    pub policy: Option<String>,
    /// Grid of A x B cells [default: 10x10].
    #[arg(long, value_name = "AxB", allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Cell width d_cell, metres [default: 100].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub cell_m: Option<f64>,
    /// UAV speed v, metres per second [default: 22].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Loiter circle length d_circle, metres [default: 100].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub circle_m: Option<f64>,
    /// Sensor true-positive rate P_TP [default: 0.9].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub ptp: Option<f64>,
    /// Sensor false-positive rate P_FP [default: 0.05].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub pfp: Option<f64>,
    /// Prior fire probability of every cell [default: fires / (A B)].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub prior: Option<f64>,
    /// A per-cell prior: a text file of B lines of A comma-separated probabilities in 0..1, the
    /// first line the northern row (arson prior-map makes one from GeoJSON zones). A cell of 0
    /// is never flown to; the fires are drawn from this map unless --fire-map [default: none,
    /// every cell at --prior].
    #[arg(long, value_name = "FILE")]
    pub prior_map: Option<String>,
    /// The map the fires are drawn from, in the format of --prior-map (each cell's weight), to
    /// study a wrong prior [default: the prior map, else uniform].
    #[arg(long, value_name = "FILE")]
    pub fire_map: Option<String>,
    /// Posterior that confirms a cell [default: 0.95].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub p_sure: Option<f64>,
    /// Fires per run [default: 1].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub fires: Option<i64>,
    /// Waypoints per plan L of the planned policies [default: 5].
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub plan_len: Option<i64>,
    /// Waypoints flown before replanning, 1..=L [default: L].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub replan_every: Option<i64>,
    /// PSO particles [default: 30].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub pso_particles: Option<i64>,
    /// PSO iterations [default: 50].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub pso_iterations: Option<i64>,
    /// PSO inertia weight w [default: 0.72].
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub pso_w: Option<f64>,
    /// PSO cognitive coefficient c1 [default: 1.49].
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    pub pso_c1: Option<f64>,
    /// PSO social coefficient c2 [default: 1.49].
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    pub pso_c2: Option<f64>,
    /// Monte Carlo runs [default: 100].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub runs: Option<i64>,
    /// Experiment seed, 0 to 2^64 - 1; run i is seeded from (seed, i) [default: 0].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = parse_seed)]
    #[serde(default, deserialize_with = "de_seed", serialize_with = "ser_seed")]
    pub seed: Option<u64>,
    /// Censoring time of simulation time: hours, or with a unit (90min, 5400s) [default: 100].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = hours)]
    #[serde(default, deserialize_with = "de_hours")]
    pub max_time_h: Option<f64>,
    /// Engine: ipc (one process per UAV, iceoryx2: for faults and real processes), zenoh (one
    /// process per UAV, over Zenoh, across hosts; see --listen) or inproc (one process, every
    /// core: the same runs, several times faster) [default: ipc].
    #[arg(
        long,
        value_name = "NAME",
        value_parser = Offered(transport_names),
        hide_possible_values = true
    )]
    pub transport: Option<String>,
    /// Lose UAVs at simulation times, e.g. 2@300s,5@20min (under ipc: SIGKILL to the agent).
    #[arg(long, value_name = "UAV@T,...")]
    pub kill: Option<String>,
    /// Lose K distinct UAVs per run at times drawn from the run seed, in (0, --kill-window]
    /// [default: 0].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub kill_random: Option<i64>,
    /// Window of the random losses, simulation time (300, 300s, 5min, 1h) [default: 1h].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = TimeValue::from_flag)]
    pub kill_window: Option<TimeValue>,
    /// Start a lost UAV again this much simulation time later; it goes on from its last
    /// waypoint with every piece of evidence (journal plus catch-up) [default: never].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = TimeValue::from_flag)]
    pub restart_after: Option<TimeValue>,
    /// Probability that a message is lost on its way to one receiver [default: 0].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub drop: Option<f64>,
    /// Radio range: sender and receiver within this distance at send time, metres [default:
    /// unlimited].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub range_m: Option<f64>,
    /// Delay from sending to delivery, simulation time: seconds, or with a unit (5s, 2min)
    /// [default: 0].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = seconds)]
    #[serde(default, deserialize_with = "de_seconds")]
    pub latency_s: Option<f64>,
    /// Messages one UAV can send per second of simulation time; the rest wait in its queue,
    /// oldest first [default: unlimited].
    #[arg(long, value_name = "N/S", allow_negative_numbers = true)]
    pub bandwidth: Option<f64>,
    /// Messages that can wait in a sender's queue under --bandwidth; one more is dropped
    /// [default: 64].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub bandwidth_queue: Option<i64>,
    /// Take decisions one at a time even when --latency-s lets several run at once (for
    /// measuring the lookahead; the results are the same).
    #[arg(
        long,
        value_name = "BOOL",
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "true",
        hide_possible_values = true
    )]
    pub lockstep: Option<bool>,
    /// Runs under way at once in the agent processes (ipc, zenoh): each agent holds its UAV in
    /// each, and their decisions travel in batches; 1 runs them one after the other. The
    /// results are the same [default: the runs, at most 32; 1 with --kill, --kill-random or
    /// --restart-after].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub in_flight: Option<i64>,
}

/// `--policy`'s short help: the registered names.
pub fn policy_help() -> String {
    format!(
        "Policy: {} [default: greedy] (`arson policies` says what each does)",
        registry::names()
    )
}

/// Any text, with the values a shell's completion offers (the registered policies, the
/// engines): the value itself is checked by `validate`, with the words of every refusal, for
/// flags and config files alike.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Offered(pub(crate) fn() -> Vec<&'static str>);

impl clap::builder::TypedValueParser for Offered {
    type Value = String;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<String, clap::Error> {
        clap::builder::StringValueParser::new().parse_ref(cmd, arg, value)
    }

    fn possible_values(
        &self,
    ) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        Some(Box::new(
            (self.0)()
                .into_iter()
                .map(clap::builder::PossibleValue::new),
        ))
    }
}

/// The registered policies' names.
fn policy_names() -> Vec<&'static str> {
    registry::policies().map(|p| p.name()).collect()
}

/// The engines' names.
fn transport_names() -> Vec<&'static str> {
    vec!["ipc", "zenoh", "inproc"]
}

/// A time option named in hours (`--max-time-h`): hours, or a duration with a unit.
fn hours(text: &str) -> Result<f64, String> {
    duration_in_unit(text, 3600.0)
}

/// A time option named in seconds: seconds, or a duration with a unit.
pub fn seconds(text: &str) -> Result<f64, String> {
    duration_in_unit(text, 1.0)
}

/// A seed as the user wrote it: a whole number 0 to 2^64 - 1, refused by name otherwise.
pub fn parse_seed(text: &str) -> Result<u64, String> {
    text.trim().parse().map_err(|_| {
        format!(
            "invalid seed = {text}: a whole number from 0 to {} (2^64 - 1)",
            u64::MAX
        )
    })
}

/// The value of a time option in its own unit (`unit_s` seconds each: 3600 for an option named
/// `-h`, 1 for `-s`). One syntax for every time option: a bare number is in the unit the
/// option's name says (`--max-time-h 2` is 2 h), a number with a unit is converted (`300s`,
/// `5min`, `1.5h`). Negative bare numbers pass through, for validation to refuse by name.
pub fn duration_in_unit(text: &str, unit_s: f64) -> Result<f64, String> {
    let t = text.trim();
    if let Ok(v) = t.parse::<f64>() {
        return Ok(v);
    }
    parse_duration_s(t).map(|s| s / unit_s).map_err(|_| {
        format!(
            "{text:?} is not a duration: a number in the option's unit, or one with a unit: \
             300s, 5min, 1.5h"
        )
    })
}

#[derive(Deserialize)]
#[serde(untagged)]
enum NumberOrText {
    Number(f64),
    Text(String),
}

fn de_duration<'de, D: serde::Deserializer<'de>>(
    d: D,
    unit_s: f64,
) -> Result<Option<f64>, D::Error> {
    match Option::<NumberOrText>::deserialize(d)? {
        None => Ok(None),
        Some(NumberOrText::Number(v)) => Ok(Some(v)),
        Some(NumberOrText::Text(t)) => duration_in_unit(&t, unit_s)
            .map(Some)
            .map_err(serde::de::Error::custom),
    }
}

fn de_hours<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    de_duration(d, 3600.0)
}

fn de_seconds<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    de_duration(d, 1.0)
}

#[derive(Deserialize)]
#[serde(untagged)]
enum IntegerOrText {
    Integer(u64),
    Text(String),
}

fn de_seed<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
    match Option::<IntegerOrText>::deserialize(d)? {
        None => Ok(None),
        Some(IntegerOrText::Integer(v)) => Ok(Some(v)),
        Some(IntegerOrText::Text(t)) => t.trim().parse().map(Some).map_err(|_| {
            serde::de::Error::custom(format!(
                "{t:?} is not a seed: a whole number from 0 to {}",
                u64::MAX
            ))
        }),
    }
}

fn ser_seed<S: serde::Serializer>(seed: &Option<u64>, s: S) -> Result<S::Ok, S::Error> {
    match seed {
        None => s.serialize_none(),
        Some(v) if i64::try_from(*v).is_ok() => s.serialize_some(v),
        Some(v) => s.serialize_some(&v.to_string()),
    }
}

/// A time option as given: seconds, or a text with a unit (`"5min"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TimeValue {
    /// Seconds.
    Seconds(f64),
    /// A duration text, see [`crate::faults::parse_duration_s`].
    Text(String),
}

impl TimeValue {
    /// A time given on the command line: its text, read at validation like a config file's.
    pub fn from_flag(text: &str) -> Result<TimeValue, String> {
        Ok(TimeValue::Text(text.to_string()))
    }

    pub(super) fn seconds(&self, key: &'static str) -> Result<f64, ConfigError> {
        match self {
            TimeValue::Seconds(v) if v.is_finite() && *v >= 0.0 => Ok(*v),
            TimeValue::Seconds(v) => Err(invalid(
                key,
                v,
                "a duration >= 0, e.g. 300, 300s, 5min, 1.5h",
            )),
            TimeValue::Text(t) => {
                parse_duration_s(t).map_err(|e| invalid(key, format!("{t:?}"), e.to_string()))
            }
        }
    }
}

impl RawConfig {
    /// Every key of a config file (and of `--set`), in the order of the fields: the long
    /// names of the flags, which are the serde names of the fields.
    pub fn keys() -> Vec<String> {
        use clap::Args as _;
        RawConfig::augment_args(clap::Command::new("keys"))
            .get_arguments()
            .filter_map(|a| a.get_long().map(str::to_string))
            .collect()
    }

    /// `self` with every option that `top` sets replaced by `top`'s value.
    ///
    /// Through the TOML form of both, which holds every value a field can (a NaN, an infinity,
    /// a seed above 2^63 - 1 as text) and leaves out the options not set; the error is not
    /// expected (tested over arbitrary options), but reported if it comes.
    pub fn overlaid_with(self, top: &RawConfig) -> Result<RawConfig, ConfigError> {
        let overlay = |what: &str, e: &dyn std::fmt::Display| ConfigError::Overlay {
            message: format!("{what}: {e}"),
        };
        let mut base = toml::Table::try_from(&self).map_err(|e| overlay("encoding", &e))?;
        let over = toml::Table::try_from(top).map_err(|e| overlay("encoding", &e))?;
        base.extend(over);
        RawConfig::deserialize(toml::Value::Table(base)).map_err(|e| overlay("decoding", &e))
    }

    /// Reads a TOML file of options.
    pub fn from_file(path: &Path) -> Result<RawConfig, ConfigError> {
        let text = crate::input::read_text(path, crate::input::MAX_CONFIG_BYTES, "config file")
            .map_err(|e| ConfigError::Read {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: describe_toml_error(&text, &e),
        })
    }
}

/// `KEY=VALUE` assignments (`--set`) as a TOML table: KEY is any config-file key, VALUE is read
/// as a TOML value (`0.75`, `true`, `"20x20"`) or else taken as text (`20x20`, `greedy`).
pub fn assignments(list: &[String]) -> Result<toml::Table, ConfigError> {
    let mut table = toml::Table::new();
    for assignment in list {
        let refuse = |message: &str| ConfigError::Set {
            assignment: assignment.clone(),
            message: message.to_string(),
        };
        let Some((key, value)) = assignment.split_once('=') else {
            return Err(refuse(
                "write KEY=VALUE, e.g. --set ptp=0.75 or --set grid=20x20",
            ));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || value.is_empty() {
            return Err(refuse(
                "write KEY=VALUE, e.g. --set ptp=0.75 or --set grid=20x20",
            ));
        }
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        // Each key alone, so that a wrong one is named with what it should be.
        let mut one = toml::Table::new();
        one.insert(key.to_string(), parsed.clone());
        RawConfig::deserialize(toml::Value::Table(one)).map_err(|e| refuse(e.message()))?;
        table.insert(key.to_string(), parsed);
    }
    Ok(table)
}

impl RawConfig {
    /// The configuration `--set KEY=VALUE ...` gives ([`assignments`]).
    pub fn from_assignments(list: &[String]) -> Result<RawConfig, ConfigError> {
        let table = assignments(list)?;
        RawConfig::deserialize(toml::Value::Table(table)).map_err(|e| ConfigError::Set {
            assignment: list.join(" "),
            message: e.message().to_string(),
        })
    }
}

impl RawConfig {
    /// The options of `table`, keyed by config-file names (a program's way of giving them:
    /// ARSOn's Python package). A value of the wrong type is refused with its key, named as
    /// `name_of` names it.
    pub fn from_table(
        table: toml::Table,
        name_of: impl Fn(&str) -> String,
    ) -> Result<RawConfig, ConfigError> {
        for (key, value) in &table {
            let mut one = toml::Table::new();
            one.insert(key.clone(), value.clone());
            RawConfig::deserialize(toml::Value::Table(one)).map_err(|e| ConfigError::Typed {
                key: name_of(key),
                value: value.to_string(),
                message: e.message().to_string(),
            })?;
        }
        RawConfig::deserialize(toml::Value::Table(table)).map_err(|e| ConfigError::Overlay {
            message: e.message().to_string(),
        })
    }
}

/// The TOML parser's message, with the line and the key it is about.
pub fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return e.message().to_string();
    };
    let start = span.start.min(text.len());
    let line_no = text[..start].matches('\n').count() + 1;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    match line.split_once('=') {
        Some((key, _)) if !key.trim().is_empty() && !key.contains('[') => {
            format!("line {line_no}, key `{}`: {}", key.trim(), e.message())
        }
        _ => format!("line {line_no}: {}", e.message()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn time_value() -> impl Strategy<Value = TimeValue> {
        prop_oneof![
            any::<f64>().prop_map(TimeValue::Seconds),
            "[ -~]{0,8}".prop_map(TimeValue::Text)
        ]
    }

    prop_compose! {
        fn some_options()(
            agents in any::<Option<i64>>(),
            ptp in any::<Option<f64>>(),
            seed in any::<Option<u64>>(),
            grid in proptest::option::of("[ -~]{0,12}"),
            max_time_h in any::<Option<f64>>(),
            latency_s in any::<Option<f64>>(),
            kill_window in proptest::option::of(time_value()),
            lockstep in any::<Option<bool>>(),
        ) -> RawConfig {
            RawConfig { agents, ptp, seed, grid, max_time_h, latency_s, kill_window, lockstep, ..RawConfig::default() }
        }
    }

    fn text(c: &RawConfig) -> String {
        toml::to_string(c).unwrap_or_else(|e| panic!("{e}"))
    }

    proptest! {
        /// Regression of the overlay's design: through JSON a NaN became null, which is "not
        /// set", and the default took its place unseen. Through TOML every value survives.
        #[test]
        fn the_overlay_keeps_every_value_and_lets_the_top_win(
            base in some_options(),
            top in some_options(),
        ) {
            let lone = RawConfig::default().overlaid_with(&base).unwrap_or_else(|e| panic!("{e}"));
            prop_assert_eq!(text(&lone), text(&base));
            let kept = base.clone().overlaid_with(&RawConfig::default()).unwrap_or_else(|e| panic!("{e}"));
            prop_assert_eq!(text(&kept), text(&base));
            let both = base.clone().overlaid_with(&top).unwrap_or_else(|e| panic!("{e}"));
            let expect = RawConfig {
                agents: top.agents.or(base.agents),
                ptp: top.ptp.or(base.ptp),
                seed: top.seed.or(base.seed),
                grid: top.grid.clone().or(base.grid.clone()),
                max_time_h: top.max_time_h.or(base.max_time_h),
                latency_s: top.latency_s.or(base.latency_s),
                kill_window: top.kill_window.clone().or(base.kill_window.clone()),
                lockstep: top.lockstep.or(base.lockstep),
                ..RawConfig::default()
            };
            prop_assert_eq!(text(&both), text(&expect));
        }
    }

    #[test]
    fn the_keys_are_the_flags_in_field_order() {
        let keys = RawConfig::keys();
        assert_eq!(keys.first().map(String::as_str), Some("agents"));
        assert_eq!(keys.last().map(String::as_str), Some("in-flight"));
        let mut unique = keys.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), keys.len(), "a key twice in {keys:?}");
    }
}

//! The option groups that reach every agent: the sensor ([`SensorModel`]), the planner
//! ([`PlannerParams`]) and the radio link ([`ChannelParams`]). Each is read from the options
//! as given, with its defaults ([`Group::read`]), and written back ([`Group::write`]); its
//! checks are the wire group's own `check`, which every agent calls again on the setup it
//! receives, so a group is validated by one piece of code on both sides of the wire.
//!
//! A new option of a group is three places: its field of [`RawConfig`] (flag, config key,
//! help with the default), its field and check in the wire group (`arson_protocol::params`,
//! `arson_protocol::channel`), and its line in `read` and in `write` here. The setup, the
//! agent's configuration and [`RunConfig`](super::RunConfig) carry the group whole.

use arson_protocol::channel::ChannelParams;
use arson_protocol::params::{ParamError, PlannerParams, PsoParams, SensorModel};

use super::error::{ConfigError, readable_number};
use super::options::RawConfig;

/// A group of options that reaches every agent.
pub(super) trait Group: Sized {
    /// The group `raw` gives, each option not given at its default; not yet checked.
    fn read(raw: &RawConfig) -> Self;
    /// Sets the group's options of `raw` to this group's values.
    fn write(&self, raw: &mut RawConfig);
    /// The wire group's own check.
    fn check(&self) -> Result<(), ParamError>;
}

/// The group of `raw`, checked.
pub(super) fn validated<G: Group>(raw: &RawConfig) -> Result<G, ConfigError> {
    let group = G::read(raw);
    group.check().map_err(|e| refused(raw, e))?;
    Ok(group)
}

/// A group's refusal as a configuration's, the value as it was given: a whole number that
/// does not fit the wire's type (a negative count) is read as one that the check refuses, and
/// shown here as written.
pub(super) fn refused(raw: &RawConfig, e: ParamError) -> ConfigError {
    let given = toml::Table::try_from(raw)
        .ok()
        .and_then(|t| t.get(e.option).and_then(toml::Value::as_integer))
        .map(|v| v.to_string());
    ConfigError::Invalid {
        key: e.option,
        value: readable_number(given.unwrap_or(e.value)),
        allowed: e.allowed,
    }
}

/// A count as the wire holds it: out of `u32`'s range, the nearest end of it (which every
/// check refuses: each count is from 1 to far below `u32::MAX`).
fn count(v: i64) -> u32 {
    v.clamp(0, i64::from(u32::MAX)) as u32
}

impl Group for SensorModel {
    /// The prior here is only the one given (NaN when not): validation resolves it.
    fn read(raw: &RawConfig) -> Self {
        SensorModel {
            p_tp: raw.ptp.unwrap_or(0.9),
            p_fp: raw.pfp.unwrap_or(0.05),
            prior: raw.prior.unwrap_or(f64::NAN),
            p_sure: raw.p_sure.unwrap_or(0.95),
        }
    }

    fn write(&self, raw: &mut RawConfig) {
        raw.ptp = Some(self.p_tp);
        raw.pfp = Some(self.p_fp);
        raw.prior = Some(self.prior);
        raw.p_sure = Some(self.p_sure);
    }

    fn check(&self) -> Result<(), ParamError> {
        SensorModel::check(self)
    }
}

impl Group for PlannerParams {
    fn read(raw: &RawConfig) -> Self {
        let d = PlannerParams::default();
        let plan_len = raw.plan_len.map_or(d.plan_len, count);
        PlannerParams {
            plan_len,
            replan_every: raw.replan_every.map_or(plan_len, count),
            pso: PsoParams {
                particles: raw.pso_particles.map_or(d.pso.particles, count),
                iterations: raw.pso_iterations.map_or(d.pso.iterations, count),
                w: raw.pso_w.unwrap_or(d.pso.w),
                c1: raw.pso_c1.unwrap_or(d.pso.c1),
                c2: raw.pso_c2.unwrap_or(d.pso.c2),
            },
        }
    }

    fn write(&self, raw: &mut RawConfig) {
        raw.plan_len = Some(i64::from(self.plan_len));
        raw.replan_every = Some(i64::from(self.replan_every));
        raw.pso_particles = Some(i64::from(self.pso.particles));
        raw.pso_iterations = Some(i64::from(self.pso.iterations));
        raw.pso_w = Some(self.pso.w);
        raw.pso_c1 = Some(self.pso.c1);
        raw.pso_c2 = Some(self.pso.c2);
    }

    fn check(&self) -> Result<(), ParamError> {
        PlannerParams::check(self)
    }
}

impl Group for ChannelParams {
    /// An unlimited range or bandwidth is infinite on the wire.
    fn read(raw: &RawConfig) -> Self {
        let d = ChannelParams::PERFECT;
        ChannelParams {
            drop_p: raw.drop.unwrap_or(d.drop_p),
            range_m: raw.range_m.unwrap_or(d.range_m),
            latency_s: raw.latency_s.unwrap_or(d.latency_s),
            bandwidth_per_s: raw.bandwidth.unwrap_or(d.bandwidth_per_s),
            queue_len: raw.bandwidth_queue.map_or(d.queue_len, count),
            reserved: 0,
        }
    }

    /// An unlimited range or bandwidth is left unset.
    fn write(&self, raw: &mut RawConfig) {
        raw.drop = Some(self.drop_p);
        raw.range_m = self.range_m.is_finite().then_some(self.range_m);
        raw.latency_s = Some(self.latency_s);
        raw.bandwidth = self
            .bandwidth_per_s
            .is_finite()
            .then_some(self.bandwidth_per_s);
        raw.bandwidth_queue = Some(i64::from(self.queue_len));
    }

    fn check(&self) -> Result<(), ParamError> {
        ChannelParams::check(self)
    }
}

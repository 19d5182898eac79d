//! The experiment's parameters that reach every agent, in groups the wire carries whole: the
//! sensor ([`SensorModel`]), the planner ([`PlannerParams`]) and the radio link
//! ([`crate::channel::ChannelParams`]).
//!
//! Each group checks itself (`check`), naming the option of the command line that is wrong and
//! what it allows ([`ParamError`]): the orchestrator calls the check when it validates a
//! configuration, and every agent calls it again on the setup it receives, because the wire may
//! carry anything. So a group's validation is written once, here.

use bytemuck::{Pod, Zeroable};

use crate::MAX_PLAN_LEN;

/// A parameter of a group outside what it allows, named by its option (`bandwidth-queue`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{option} = {value} is invalid: {allowed}")]
pub struct ParamError {
    /// The option, as the command line and config files name it.
    pub option: &'static str,
    /// The value, printed.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

fn refuse(option: &'static str, value: impl ToString, allowed: impl ToString) -> ParamError {
    ParamError {
        option,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

pub(crate) fn probability(option: &'static str, p: f64) -> Result<(), ParamError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(refuse(option, p, "a probability in [0, 1]"))
    }
}

pub(crate) fn whole(option: &'static str, n: u32, most: u32) -> Result<(), ParamError> {
    if (1..=most).contains(&n) {
        Ok(())
    } else {
        Err(refuse(
            option,
            n,
            format!("a whole number from 1 to {most}"),
        ))
    }
}

fn coefficient(option: &'static str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(refuse(option, v, "a finite number >= 0"))
    }
}

/// The sensor and the belief thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct SensorModel {
    /// True-positive rate `P_TP` (`--ptp`), in `(P_FP, 1]`.
    pub p_tp: f64,
    /// False-positive rate `P_FP` (`--pfp`), in `[0, P_TP)`.
    pub p_fp: f64,
    /// Prior fire probability of every cell (`--prior`), in `(0, 1)` (with a per-cell prior
    /// map, the map's mean; the belief then starts each cell at its own prior).
    pub prior: f64,
    /// Posterior at which a cell is confirmed (`--p-sure`), in `(prior, 1)`.
    pub p_sure: f64,
}

impl SensorModel {
    /// Probabilities in `[0, 1]` with `P_TP` above `P_FP` (an informative sensor), the prior
    /// strictly between 0 and 1, and `p_sure` above it and below 1.
    pub fn check(&self) -> Result<(), ParamError> {
        probability("ptp", self.p_tp)?;
        probability("pfp", self.p_fp)?;
        if self.p_tp <= self.p_fp {
            return Err(refuse(
                "ptp",
                self.p_tp,
                format!(
                    "it must be above pfp = {} (a sensor must be informative)",
                    self.p_fp
                ),
            ));
        }
        if !(self.prior > 0.0 && self.prior < 1.0) {
            return Err(refuse("prior", self.prior, "strictly between 0 and 1"));
        }
        if !(self.p_sure > self.prior && self.p_sure < 1.0) {
            return Err(refuse(
                "p-sure",
                self.p_sure,
                format!("it must be above the prior ({}) and below 1", self.prior),
            ));
        }
        Ok(())
    }

    fn logit(p: f64) -> f64 {
        (p / (1.0 - p)).ln()
    }

    /// The log-likelihood ratio of a positive sample, `ln(P_TP / P_FP)` (infinite for `P_FP = 0`).
    pub fn llr_positive(&self) -> f64 {
        (self.p_tp / self.p_fp).ln()
    }

    /// The log-likelihood ratio of a negative sample, `ln((1 - P_TP) / (1 - P_FP))`.
    pub fn llr_negative(&self) -> f64 {
        ((1.0 - self.p_tp) / (1.0 - self.p_fp)).ln()
    }

    /// The posterior of a cell after `n_pos` positive and `n_neg` negative samples.
    ///
    /// With `P_FP = 0` one positive gives 1; with `P_TP = 1` one negative gives 0 (a sensor that
    /// is both cannot produce both, so the positive is taken first).
    pub fn posterior(&self, n_pos: u32, n_neg: u32) -> f64 {
        self.posterior_from(self.prior, n_pos, n_neg)
    }

    /// The posterior of a cell of prior `prior` after `n_pos` positive and `n_neg` negative
    /// samples ([`SensorModel::posterior`] of that prior; 0 for a prior of 0, whatever the
    /// samples).
    pub fn posterior_from(&self, prior: f64, n_pos: u32, n_neg: u32) -> f64 {
        if prior <= 0.0 {
            return 0.0;
        }
        if self.p_fp == 0.0 && n_pos > 0 {
            return 1.0;
        }
        if self.p_tp == 1.0 && n_neg > 0 {
            return 0.0;
        }
        let mut logit = Self::logit(prior);
        if n_pos > 0 {
            logit += f64::from(n_pos) * self.llr_positive();
        }
        if n_neg > 0 {
            logit += f64::from(n_neg) * self.llr_negative();
        }
        sigmoid(logit)
    }
}

/// `1 / (1 + e^-x)`, accurate for large negative `x`.
pub fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// Parameters of the particle swarm (`--pso-*`).
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct PsoParams {
    /// Particles in the swarm (`--pso-particles`), `1..=100000`. Default 30.
    pub particles: u32,
    /// Iterations (`--pso-iterations`), `1..=100000`. Default 50.
    pub iterations: u32,
    /// Inertia weight `w` (`--pso-w`), finite and `>= 0`. Default 0.72.
    pub w: f64,
    /// Cognitive coefficient `c1` (`--pso-c1`), finite and `>= 0`. Default 1.49.
    pub c1: f64,
    /// Social coefficient `c2` (`--pso-c2`), finite and `>= 0`. Default 1.49.
    pub c2: f64,
}

impl Default for PsoParams {
    fn default() -> Self {
        Self {
            particles: 30,
            iterations: 50,
            w: 0.72,
            c1: 1.49,
            c2: 1.49,
        }
    }
}

/// Most particles, and most iterations, of the swarm.
pub const MAX_PSO_STEPS: u32 = 100_000;

/// What the policies that plan ahead are given: the plan's length, when to replan and the
/// particle swarm.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct PlannerParams {
    /// Waypoints per plan `L` (`--plan-len`), `1..=MAX_PLAN_LEN`. Default 5.
    pub plan_len: u32,
    /// Waypoints flown before replanning (`--replan-every`), `1..=plan_len`. Default `plan_len`.
    pub replan_every: u32,
    /// The particle swarm.
    pub pso: PsoParams,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            plan_len: 5,
            replan_every: 5,
            pso: PsoParams::default(),
        }
    }
}

impl PlannerParams {
    /// A plan of 1 to [`MAX_PLAN_LEN`] waypoints replanned after 1 to all of them, and a swarm
    /// of 1 to [`MAX_PSO_STEPS`] particles and iterations with finite coefficients `>= 0`.
    pub fn check(&self) -> Result<(), ParamError> {
        whole("plan-len", self.plan_len, MAX_PLAN_LEN as u32)?;
        whole("replan-every", self.replan_every, self.plan_len)?;
        whole("pso-particles", self.pso.particles, MAX_PSO_STEPS)?;
        whole("pso-iterations", self.pso.iterations, MAX_PSO_STEPS)?;
        coefficient("pso-w", self.pso.w)?;
        coefficient("pso-c1", self.pso.c1)?;
        coefficient("pso-c2", self.pso.c2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SENSOR: SensorModel = SensorModel {
        p_tp: 0.9,
        p_fp: 0.05,
        prior: 0.01,
        p_sure: 0.95,
    };

    /// Regression (issue 35, item 9): "invalid ptp = 0.05: above pfp = 0.1" read as if ptp
    /// were above pfp; the message says what it must be.
    #[test]
    fn a_sensor_no_better_than_its_false_positives_is_told_what_it_must_be() {
        let e = SensorModel {
            p_tp: 0.05,
            p_fp: 0.1,
            ..SENSOR
        }
        .check()
        .err()
        .map(|e| e.allowed);
        assert_eq!(
            e.as_deref(),
            Some("it must be above pfp = 0.1 (a sensor must be informative)")
        );
    }

    #[test]
    fn each_check_names_the_option_it_refuses() {
        assert_eq!(SENSOR.check(), Ok(()));
        let cases = [
            (
                SensorModel {
                    p_tp: 1.5,
                    ..SENSOR
                },
                "ptp",
            ),
            (
                SensorModel {
                    p_tp: f64::NAN,
                    ..SENSOR
                },
                "ptp",
            ),
            (
                SensorModel {
                    p_fp: -0.1,
                    ..SENSOR
                },
                "pfp",
            ),
            (
                SensorModel {
                    p_tp: 0.3,
                    p_fp: 0.3,
                    ..SENSOR
                },
                "ptp",
            ),
            (
                SensorModel {
                    prior: 0.0,
                    ..SENSOR
                },
                "prior",
            ),
            (
                SensorModel {
                    p_sure: 0.005,
                    ..SENSOR
                },
                "p-sure",
            ),
            (
                SensorModel {
                    p_sure: 1.0,
                    ..SENSOR
                },
                "p-sure",
            ),
        ];
        for (model, option) in cases {
            assert_eq!(
                model.check().map_err(|e| e.option),
                Err(option),
                "{model:?}"
            );
        }
        let planner = PlannerParams::default();
        assert_eq!(planner.check(), Ok(()));
        let cases = [
            (
                PlannerParams {
                    plan_len: 0,
                    ..planner
                },
                "plan-len",
            ),
            (
                PlannerParams {
                    plan_len: 65,
                    ..planner
                },
                "plan-len",
            ),
            (
                PlannerParams {
                    replan_every: 6,
                    ..planner
                },
                "replan-every",
            ),
            (
                PlannerParams {
                    pso: PsoParams {
                        particles: 0,
                        ..planner.pso
                    },
                    ..planner
                },
                "pso-particles",
            ),
            (
                PlannerParams {
                    pso: PsoParams {
                        c2: f64::INFINITY,
                        ..planner.pso
                    },
                    ..planner
                },
                "pso-c2",
            ),
        ];
        for (p, option) in cases {
            assert_eq!(p.check().map_err(|e| e.option), Err(option), "{p:?}");
        }
    }

    #[test]
    fn an_error_says_the_value_and_what_is_allowed() {
        let e = PlannerParams {
            replan_every: 9,
            ..PlannerParams::default()
        }
        .check();
        assert_eq!(
            e.map_err(|e| e.to_string()),
            Err("replan-every = 9 is invalid: a whole number from 1 to 5".to_string())
        );
    }
}

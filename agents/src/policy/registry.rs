//! The one list of policies: ARSOn's own ([`BUILTIN`]) and those a program built on ARSOn adds
//! ([`install`]). Every name, `--help` list, config check, wire name and per-policy test comes
//! from here.
//!
//! The registry is the one piece of global state of the model: set once, before anything runs,
//! and read-only after that. A program that never installs one has [`BUILTIN`].

use std::sync::OnceLock;

use arson_protocol::orchestrator_to_agent::PolicyName;

use super::spec::{Policy, PolicySpec};
use super::{coverage, greedy, odds_time, planned, psychic, random};

/// ARSOn's policies, in the order every list shows them. A new policy is one line here.
pub const BUILTIN: &[&PolicySpec] = &[
    &psychic::PSYCHIC,
    &random::RANDOM,
    &coverage::COVERAGE,
    &greedy::GREEDY,
    &greedy::GREEDY_FEE,
    &planned::PLANNED,
    &planned::PLANNED_FEE,
    &odds_time::ODDS_TIME,
    &odds_time::ODDS_TIME_CLAIM,
    &greedy::GREEDY_SPLIT,
    &odds_time::ODDS_TIME_SPLIT,
    &odds_time::ODDS_TIME_MASS,
    &odds_time::ODDS_TIME_PAIR,
];

/// Why [`install`] refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegistryError {
    /// A name the wire cannot carry.
    #[error("policy name {0:?}: 1 to 32 characters of a-z, 0-9 and '-' are allowed")]
    BadName(&'static str),
    /// Two policies of one name (an added one may not take a built-in name either).
    #[error("two policies are named {0:?}")]
    Duplicate(&'static str),
    /// The registry was already in use (read, or installed) with other policies.
    #[error("the policy registry is already in use with other policies (install it first)")]
    AlreadyInUse,
}

static REGISTRY: OnceLock<Vec<&'static PolicySpec>> = OnceLock::new();

/// Makes the registry [`BUILTIN`] followed by `extra`, in that order. Call it first thing in
/// `main`; installing the same policies again is allowed (and does nothing).
pub fn install(extra: &[&'static PolicySpec]) -> Result<(), RegistryError> {
    let mut all: Vec<&'static PolicySpec> = BUILTIN.to_vec();
    for spec in extra {
        if PolicyName::new(spec.name).is_err() {
            return Err(RegistryError::BadName(spec.name));
        }
        if all.iter().any(|s| s.name == spec.name) {
            return Err(RegistryError::Duplicate(spec.name));
        }
        all.push(spec);
    }
    let installed = REGISTRY.get_or_init(|| all.clone());
    let same = installed.len() == all.len()
        && installed
            .iter()
            .zip(&all)
            .all(|(a, b)| std::ptr::eq(*a, *b));
    if same {
        Ok(())
    } else {
        Err(RegistryError::AlreadyInUse)
    }
}

/// Every registered policy, in order.
pub fn policies() -> impl ExactSizeIterator<Item = Policy> + Clone {
    REGISTRY
        .get_or_init(|| BUILTIN.to_vec())
        .iter()
        .map(|spec| Policy::of(spec))
}

/// The registered policy of that name.
pub fn find(name: &str) -> Option<Policy> {
    policies().find(|p| p.name() == name)
}

/// The registered names, comma-separated, for an error that lists what is allowed.
pub fn names() -> String {
    policies().map(Policy::name).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_name_is_one_the_wire_carries_and_unique() {
        for (i, spec) in BUILTIN.iter().enumerate() {
            assert!(PolicyName::new(spec.name).is_ok(), "{}", spec.name);
            assert!(
                BUILTIN[..i].iter().all(|s| s.name != spec.name),
                "{} twice",
                spec.name
            );
            assert!(!spec.summary.is_empty(), "{} has no summary", spec.name);
        }
    }

    #[test]
    fn only_the_psychic_is_told_the_fires_and_the_fee_policies_use_fee() {
        let fires: Vec<&str> = BUILTIN
            .iter()
            .filter(|s| s.needs_fires)
            .map(|s| s.name)
            .collect();
        assert_eq!(fires, ["psychic"]);
        let fee: Vec<&str> = BUILTIN
            .iter()
            .filter(|s| s.uses_fee)
            .map(|s| s.name)
            .collect();
        assert_eq!(fee, ["greedy-fee", "planned-fee"]);
    }

    #[test]
    fn find_knows_the_builtins_and_nothing_else() {
        assert_eq!(
            find("odds-time-pair").map(Policy::name),
            Some("odds-time-pair")
        );
        assert!(find("smart").is_none());
        assert!(names().starts_with("psychic, random, coverage, greedy, greedy-fee"));
    }

    static BAD: PolicySpec = PolicySpec::new("Nearest Likely", "bad name", |_| {
        Box::new(super::super::greedy::Greedy::new(false, None))
    });
    static TAKEN: PolicySpec = PolicySpec::new("greedy", "a built-in name", |_| {
        Box::new(super::super::greedy::Greedy::new(false, None))
    });

    #[test]
    fn install_refuses_a_bad_or_taken_name_before_it_takes_anything() {
        assert_eq!(
            install(&[&BAD]),
            Err(RegistryError::BadName("Nearest Likely"))
        );
        assert_eq!(install(&[&TAKEN]), Err(RegistryError::Duplicate("greedy")));
        assert_eq!(install(&[]), Ok(()));
        assert_eq!(policies().len(), BUILTIN.len());
    }
}

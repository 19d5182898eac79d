//! What the multi-process engine reports of an agent process beside the runs: that it hung or
//! crashed. Apart from the engine, so that reports read it in builds without one.

/// What happened to an agent process that is not a fault the user scheduled or caused from
/// outside with a kill: it hung, or it crashed.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Incident {
    /// The UAV.
    pub uav: u32,
    /// Hung or crashed.
    pub kind: IncidentKind,
    /// In words: how long it was waited for, or the signal.
    pub detail: String,
}

/// The kind of an [`Incident`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IncidentKind {
    /// It did not answer within `--ipc-timeout-s` and was killed (then lost like any UAV).
    Hung,
    /// It died of SIGSEGV, SIGBUS or SIGABRT (then lost like any UAV).
    Crashed,
}

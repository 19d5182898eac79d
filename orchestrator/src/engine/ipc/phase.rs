//! What the multi-process engine was doing when a wait ended without a reply, and why.

use arson_protocol::agent_to_orchestrator::{Reply, reply};
use arson_transport::ipc::TransportError;

use super::options::IpcError;

/// What the engine was doing when something went wrong (for error messages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Phase {
    Starting,
    WaitingForAgents,
    Configuring,
    Restarting { run: u32 },
    Deciding { t_s: f64, run: u32 },
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Starting => write!(f, "while starting"),
            Phase::WaitingForAgents => write!(
                f,
                "while waiting for the hand-started agents (each started with arson-agent \
                 --connect ENDPOINT --experiment NAME --uav ID)"
            ),
            Phase::Configuring => write!(f, "while configuring"),
            Phase::Restarting { run } => write!(f, "while restarting in run {run}"),
            Phase::Deciding { t_s, run } => write!(f, "deciding at t = {t_s} s in run {run}"),
        }
    }
}

/// Why a wait for a reply ended without one.
pub(super) enum WaitError {
    /// The agent waited for died.
    Died,
    /// Anything else.
    Failed(IpcError),
}

impl From<IpcError> for WaitError {
    fn from(e: IpcError) -> Self {
        WaitError::Failed(e)
    }
}

impl From<TransportError> for WaitError {
    fn from(e: TransportError) -> Self {
        WaitError::Failed(e.into())
    }
}

/// `r` must be of `kind`: an error reply is the agent's refusal, another kind breaks the protocol.
pub(super) fn expect_kind(r: &Reply, kind: u32, during: &Phase) -> Result<(), IpcError> {
    let uav = r.header.sender;
    if r.kind == reply::ERROR {
        return Err(IpcError::Refused {
            uav,
            code: r.error,
            detail: r.detail,
        });
    }
    if r.kind != kind {
        return Err(IpcError::Protocol {
            uav,
            message: format!("reply kind {} {during}, expected {kind}", r.kind),
        });
    }
    Ok(())
}

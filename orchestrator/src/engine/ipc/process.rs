//! An agent's process as the fleet sees it: a child it started (directly or through the
//! `--agent-launch` template), or one started by hand on another host, known only through its
//! Zenoh session.

use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// Longest wait for a SIGKILLed agent process to be reaped.
const REAP_BOUND: Duration = Duration::from_secs(2);

/// One UAV's agent process.
#[derive(Debug)]
pub(super) enum AgentProcess {
    /// Started by the fleet, leader of its own process group (with the launch template, the
    /// group holds the shell, `ssh` or `ip netns exec` and the agent they start).
    Child(Child),
    /// Started by hand (`--wait-for-agents`): the fleet cannot signal it; it is alive while its
    /// Zenoh session is.
    Remote,
}

impl AgentProcess {
    /// The process id (0 for a hand-started agent, whose process is on another host).
    pub(super) fn id(&self) -> u32 {
        match self {
            AgentProcess::Child(c) => c.id(),
            AgentProcess::Remote => 0,
        }
    }

    /// The exit status if the child ended (never for a hand-started agent).
    pub(super) fn try_wait(&mut self) -> std::io::Result<Option<ExitStatus>> {
        match self {
            AgentProcess::Child(c) => c.try_wait(),
            AgentProcess::Remote => Ok(None),
        }
    }

    /// Whether the fleet started it (and so can kill it and start it again).
    pub(super) fn is_child(&self) -> bool {
        matches!(self, AgentProcess::Child(_))
    }

    /// Sends SIGKILL to the child's process group and reaps the child, waiting at most
    /// [`REAP_BOUND`] (a process stuck in the kernel is left to the system rather than waited
    /// for). Nothing for a hand-started agent (the fleet tells it to shut down instead).
    pub(super) fn kill_and_reap(&mut self) {
        let AgentProcess::Child(child) = self else {
            return;
        };
        // The whole group: with a launch template the child is the shell or `ip netns exec`,
        // and the agent below it must die with it.
        let group = rustix::process::Pid::from_raw(child.id() as i32);
        match group {
            Some(pgid) => {
                if rustix::process::kill_process_group(pgid, rustix::process::Signal::KILL).is_err()
                {
                    let _ = child.kill();
                }
            }
            None => {
                let _ = child.kill();
            }
        }
        let deadline = Instant::now() + REAP_BOUND;
        while matches!(child.try_wait(), Ok(None)) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

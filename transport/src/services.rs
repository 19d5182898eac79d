//! Every iceoryx2 name of an experiment, made only here.
//!
//! An experiment is identified by a short name (e.g. `arson3`, or a test's own prefix). It is the
//! iceoryx2 file prefix (`arson3.`), the name of its root folder, and the first part of every
//! service name, so two experiments never share a resource.

/// The longest experiment name. The name stands twice in the path of iceoryx2's event sockets,
/// `<root>/<name>/<name>.<node id, up to 39 digits>.event`, and a Unix socket path has at most
/// 107 bytes: with the 14-byte root `/dev/shm/arson`, 22 is the most that fits. (It was 40, and
/// names of more than about 27 bytes failed with iceoryx2's `ResourceCreationFailed`.)
pub const MAX_EXPERIMENT_NAME_LEN: usize = 22;

/// Whether `name` can name an experiment: 1 to [`MAX_EXPERIMENT_NAME_LEN`] ASCII letters, digits,
/// `-` or `_`.
pub fn is_valid_experiment_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_EXPERIMENT_NAME_LEN
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// The iceoryx2 file prefix of the experiment's shared memory and files: the name and a `.`,
/// which no name contains, so a file belongs to exactly one experiment (the text before its first
/// `.`). With `_` as the end of the prefix, the files of `isoq_b` started with `isoq`'s prefix
/// and a cleanup of `isoq` removed the live memory of `isoq_b`.
pub fn file_prefix(experiment: &str) -> String {
    format!("{experiment}.")
}

/// Whether the file `file_name` (in `/dev/shm` or a root folder) belongs to `experiment`.
pub fn belongs_to(file_name: &str, experiment: &str) -> bool {
    file_name
        .split_once('.')
        .is_some_and(|(owner, _)| owner == experiment)
}

/// The command topic (and its event) of one UAV: orchestrator to agent.
pub fn command(experiment: &str, uav: u32) -> String {
    format!("arson/{experiment}/uav/{uav}/command")
}

/// The control topic of one UAV: the large part of `SETUP`, `RUN_START` and `RESUME`
/// (orchestrator to agent, read when the command names it; no event of its own).
pub fn control(experiment: &str, uav: u32) -> String {
    format!("arson/{experiment}/uav/{uav}/control")
}

/// The catch-up service of one UAV (request-response): a restarted UAV asks it for the messages
/// it missed. Its requests wake the UAV through its command event.
pub fn catchup(experiment: &str, uav: u32) -> String {
    format!("arson/{experiment}/uav/{uav}/catchup")
}

/// The reply topic (and its event): every agent to the orchestrator.
pub fn reply(experiment: &str) -> String {
    format!("arson/{experiment}/reply")
}

/// The peer topic: every agent's evidence and plans, read by every other agent.
pub fn peers(experiment: &str) -> String {
    format!("arson/{experiment}/peers")
}

/// One agent's liveliness token (Zenoh): held while its session lives.
pub fn agent_alive(experiment: &str, uav: u32) -> String {
    format!("{}{uav}/alive", agent_alive_prefix(experiment))
}

/// What every agent's liveliness token starts with (then its UAV id and `/alive`).
pub fn agent_alive_prefix(experiment: &str) -> String {
    format!("arson/{experiment}/uav/")
}

/// The orchestrator's liveliness token (Zenoh).
pub fn orchestrator_alive(experiment: &str) -> String {
    format!("arson/{experiment}/orchestrator/alive")
}

/// The orchestrator's node name.
pub fn orchestrator_node() -> String {
    "arson-orchestrator".to_string()
}

/// One agent's node name.
pub fn agent_node(uav: u32) -> String {
    format!("arson-uav-{uav}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert!(is_valid_experiment_name("arson3"));
        assert!(is_valid_experiment_name("t-ipc_01"));
        assert!(is_valid_experiment_name(
            &"a".repeat(MAX_EXPERIMENT_NAME_LEN)
        ));
        for bad in [
            "",
            "a/b",
            "a b",
            "x.y",
            &"a".repeat(MAX_EXPERIMENT_NAME_LEN + 1),
        ] {
            assert!(!is_valid_experiment_name(bad), "{bad}");
        }
        assert_eq!(command("e1", 7), "arson/e1/uav/7/command");
        assert_ne!(peers("e1"), peers("e2"));
    }
}

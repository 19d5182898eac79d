//! The agents' standard error, passed on line by line.
//!
//! An agent that inherited the orchestrator's standard error wrote to it directly, so the last
//! words of two agents that failed together ("memory allocation of 41 bytes failed", written by
//! the Rust runtime in pieces) could interleave mid-line. Each agent now writes into a pipe of
//! its own, read by a small thread that writes every whole line at once, so lines never mix;
//! a line that does not already name its agent (`arson-agent N: ...`) is prefixed with it.

use std::io::{BufRead as _, BufReader, PipeReader, Read as _, Write as _};
use std::process::Stdio;

/// Stack of a forwarding thread: it only reads and writes lines.
const STACK_BYTES: usize = 64 * 1024;

/// The longest line passed on whole; a longer one is passed on in pieces of this size.
const MAX_LINE_BYTES: usize = 64 * 1024;

/// The standard error to give agent `uav`'s process: a pipe whose lines a thread passes on to
/// this process's standard error, or (when no pipe or thread can be made, say under a tight
/// `ulimit`) this process's standard error itself, as before.
pub(super) fn for_agent(uav: u32) -> Stdio {
    let Ok((reader, writer)) = std::io::pipe() else {
        return Stdio::inherit();
    };
    let forwarding = std::thread::Builder::new()
        .name(format!("uav-{uav}-stderr"))
        .stack_size(STACK_BYTES)
        .spawn(move || forward(uav, reader, &std::io::stderr()));
    match forwarding {
        Ok(_) => Stdio::from(writer),
        Err(_) => Stdio::inherit(),
    }
}

/// Passes on every line of `reader` to `out`, each in one write, until every writer of the
/// pipe has closed it (the agent, and what its launch template started, ended).
fn forward(uav: u32, reader: PipeReader, out: &impl Lines) {
    let mut reader = BufReader::new(reader);
    let mut line = Vec::new();
    loop {
        line.clear();
        match (&mut reader)
            .take(MAX_LINE_BYTES as u64)
            .read_until(b'\n', &mut line)
        {
            Ok(0) | Err(_) => return,
            Ok(_) => {
                // One write of the whole line; a closed standard error loses only the line.
                let _ = out.write_line(&with_name(uav, &line));
            }
        }
    }
}

/// Where whole lines go: this process's standard error, locked for each line.
trait Lines {
    /// Writes `line` at once.
    fn write_line(&self, line: &[u8]) -> std::io::Result<()>;
}

impl Lines for std::io::Stderr {
    fn write_line(&self, line: &[u8]) -> std::io::Result<()> {
        self.lock().write_all(line)
    }
}

/// `line` as it is passed on: prefixed with `arson-agent UAV: ` unless it names an agent
/// already, and ending with a newline.
fn with_name(uav: u32, line: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(line.len() + 24);
    if !line.starts_with(b"arson-agent ") {
        out.extend_from_slice(format!("arson-agent {uav}: ").as_bytes());
    }
    out.extend_from_slice(line);
    if !out.ends_with(b"\n") {
        out.push(b'\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_named_once_and_ends_with_a_newline() {
        assert_eq!(
            with_name(3, b"memory allocation of 41 bytes failed"),
            b"arson-agent 3: memory allocation of 41 bytes failed\n"
        );
        assert_eq!(
            with_name(3, b"arson-agent 3: error: the journal\n"),
            b"arson-agent 3: error: the journal\n"
        );
    }

    /// The lines written, each write one entry.
    #[derive(Default)]
    struct Written(std::sync::Mutex<Vec<Vec<u8>>>);

    impl Lines for Written {
        fn write_line(&self, line: &[u8]) -> std::io::Result<()> {
            self.0
                .lock()
                .unwrap_or_else(|e| panic!("{e}"))
                .push(line.to_vec());
            Ok(())
        }
    }

    #[test]
    fn every_line_of_the_pipe_is_passed_on_whole_until_it_closes() {
        let (reader, mut writer) = std::io::pipe().unwrap_or_else(|e| panic!("{e}"));
        let written = std::sync::Arc::new(Written::default());
        let out = std::sync::Arc::clone(&written);
        let thread = std::thread::spawn(move || forward(1, reader, &*out));
        // Written in pieces, as the runtime writes its last words.
        for piece in [
            &b"memory allocation of "[..],
            b"41",
            b" bytes failed\n",
            b"last",
        ] {
            writer.write_all(piece).unwrap_or_else(|e| panic!("{e}"));
        }
        drop(writer);
        thread
            .join()
            .unwrap_or_else(|_| panic!("the forwarder panicked"));
        let lines = written.0.lock().unwrap_or_else(|e| panic!("{e}")).clone();
        assert_eq!(
            lines,
            [
                b"arson-agent 1: memory allocation of 41 bytes failed\n".to_vec(),
                b"arson-agent 1: last\n".to_vec(),
            ]
        );
    }
}

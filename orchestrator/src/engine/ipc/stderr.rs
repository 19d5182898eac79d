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
        .spawn(move || forward(uav, reader));
    match forwarding {
        Ok(_) => Stdio::from(writer),
        Err(_) => Stdio::inherit(),
    }
}

/// Passes on every line of `reader` until every writer of the pipe has closed it (the agent,
/// and what its launch template started, ended).
fn forward(uav: u32, reader: PipeReader) {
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
                let whole = with_name(uav, &line);
                // One write of the whole line; a closed standard error loses only the line.
                let _ = std::io::stderr().lock().write_all(&whole);
            }
        }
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

    #[test]
    fn every_line_of_the_pipe_is_passed_on_until_it_closes() {
        let (reader, mut writer) = std::io::pipe().unwrap_or_else(|e| panic!("{e}"));
        let thread = std::thread::spawn(move || forward(1, reader));
        writer
            .write_all(b"one\ntwo without end")
            .unwrap_or_else(|e| panic!("{e}"));
        drop(writer);
        thread
            .join()
            .unwrap_or_else(|_| panic!("the forwarder panicked"));
    }
}

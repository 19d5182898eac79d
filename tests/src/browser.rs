//! A real browser for tests of the pages ARSOn writes: headless Chromium (Debian's `chromium`,
//! which `.ci/run` installs), each call with its own profile folder and a bounded wait.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The longest a page gets to load and draw, seconds (`timeout` kills the browser after it).
pub const PAGE_BOUND_S: u32 = 60;

/// What the browser logged: one entry per console message, the message's text.
pub fn console_messages(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter_map(|l| l.split_once(":CONSOLE"))
        .filter_map(|(_, rest)| rest.split_once("] \""))
        .map(|(_, msg)| {
            msg.rsplit_once("\", source:")
                .map_or(msg, |m| m.0)
                .to_string()
        })
        .collect()
}

/// The Chromium program: `$ARSON_CHROMIUM` if set, else `chromium` on the path. Panics naming
/// what to install when there is none.
pub fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("ARSON_CHROMIUM") {
        return PathBuf::from(p);
    }
    let found = std::env::var_os("PATH").and_then(|path| {
        std::env::split_paths(&path)
            .map(|d| d.join("chromium"))
            .find(|p| p.is_file())
    });
    found.unwrap_or_else(|| {
        panic!(
            "no chromium on the path: the replay page is tested in a real browser \
             (apt-get install chromium, as .ci/run does; or set ARSON_CHROMIUM)"
        )
    })
}

/// Headless Chromium on `url` with `args` (after the common ones), its own profile in
/// `profile`, killed after [`PAGE_BOUND_S`].
fn headless(profile: &Path, url: &str, args: &[String]) -> Output {
    let mut cmd = Command::new("timeout");
    cmd.args(["--kill-after=5", &PAGE_BOUND_S.to_string()]);
    cmd.arg(chromium());
    cmd.args([
        "--headless",
        // Tests run as root in CI, where Chromium's sandbox cannot start.
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=10000",
    ]);
    cmd.arg(format!("--user-data-dir={}", profile.display()));
    cmd.args(args);
    cmd.arg(url);
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot start chromium through timeout: {e}"))
}

/// A screenshot of `url` in a `width` x `height` window into `png`; the browser's output.
pub fn screenshot(profile: &Path, url: &str, png: &Path, width: u32, height: u32) -> Output {
    headless(
        profile,
        url,
        &[
            format!("--window-size={width},{height}"),
            format!("--screenshot={}", png.display()),
        ],
    )
}

/// The page's document after its scripts ran (`--dump-dom`), and the browser's output.
pub fn dom(profile: &Path, url: &str) -> Output {
    headless(profile, url, &["--dump-dom".to_string()])
}

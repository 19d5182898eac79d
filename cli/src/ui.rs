//! What `arson` tells the person at the terminal besides its results: progress bars and logs.
//!
//! `-q`/`--quiet` hides the progress bars; `-v` shows arson's own `info` logs, `-vv` its `debug`
//! logs. Third-party crates stay at `warn` whatever the verbosity (iceoryx2's and Zenoh's debug
//! output is theirs, not the user's), and `RUST_LOG`, when set, wins over all of it. A bar is
//! drawn only when standard error is a terminal: piped or redirected output never holds one.

use std::io::IsTerminal as _;

use clap::Args;

/// The options every subcommand takes (before or after its name).
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct Ui {
    /// No progress bar (results, warnings and errors are still printed).
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// More logs on standard error: -v for arson's info, -vv for its debug messages
    /// (RUST_LOG, when set, wins).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

/// arson's own crates: the targets `-v` and `-vv` open up.
const OWN_CRATES: [&str; 9] = [
    "arson",
    "arson_cli",
    "arson_orchestrator",
    "arson_agents",
    "arson_lab",
    "arson_coverage",
    "arson_field",
    "arson_protocol",
    "arson_transport",
];

/// Third-party targets kept quieter than `warn`: usvg and tiny-skia warn of fonts while drawing
/// figures; Zenoh's TLS listener logs each refused connection with a misleading hint (the count
/// and reasons are reported with the experiment instead, `refusal_layer`).
const QUIETER: &str = "usvg=error,tiny_skia=error,zenoh_link_commons::quic=error";

impl Ui {
    /// The log filter this verbosity gives when `RUST_LOG` is not set.
    pub fn log_filter(&self) -> String {
        let own = match self.verbose {
            0 => None,
            1 => Some("info"),
            _ => Some("debug"),
        };
        let mut filter = String::from("warn,");
        if let Some(level) = own {
            for krate in OWN_CRATES {
                filter.push_str(&format!("{krate}={level},"));
            }
        }
        filter.push_str(QUIETER);
        filter
    }

    /// Installs the logger on standard error: `RUST_LOG` if set, else [`Ui::log_filter`].
    pub fn init_logging(&self) {
        use tracing_subscriber::prelude::*;
        let filter = tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(self.log_filter()));
        tracing_subscriber::registry()
            .with(
                tracing_subscriber::fmt::layer()
                    .with_writer(std::io::stderr)
                    .with_ansi(std::io::stderr().is_terminal())
                    .with_filter(filter),
            )
            .with(arson_transport::zenoh_link::refusal_layer())
            .init();
    }

    /// A progress bar over `total` items, drawn on a terminal unless `--quiet`, else hidden.
    /// `template` is indicatif's (`{pos}`, `{len}`, `{msg}`, `{eta}`, ...).
    pub fn bar(&self, total: u64, template: &str) -> indicatif::ProgressBar {
        if self.quiet || !std::io::stderr().is_terminal() {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        bar
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verbosity_opens_only_arsons_own_logs() {
        let quiet = Ui::default().log_filter();
        assert!(quiet.starts_with("warn,usvg=error"), "{quiet}");
        let v = Ui {
            verbose: 1,
            ..Ui::default()
        }
        .log_filter();
        assert!(
            v.contains("arson_orchestrator=info") && !v.contains("debug"),
            "{v}"
        );
        let vv = Ui {
            verbose: 2,
            ..Ui::default()
        }
        .log_filter();
        assert!(
            vv.starts_with("warn,")
                && vv.contains("arson_protocol=debug")
                && vv.contains("arson_transport=debug"),
            "{vv}"
        );
        assert!(!vv.contains("iceoryx2") && !vv.contains("zenoh="), "{vv}");
        for filter in [quiet, v, vv] {
            assert!(
                tracing_subscriber::EnvFilter::try_new(&filter).is_ok(),
                "{filter}"
            );
        }
    }
}

//! `arson completions SHELL` and `arson man`: shell completions and a man page, both made from
//! the clap definitions, so they never drift from `--help`.

use std::io::Write as _;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Args, CommandFactory as _, ValueEnum};

/// A shell whose completions `arson completions` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Shell {
    /// Bash: `source <(arson completions bash)`, or save it in
    /// ~/.local/share/bash-completion/completions/arson.
    Bash,
    /// Zsh: save it as `_arson` in a folder of `$fpath`.
    Zsh,
    /// Fish: save it in ~/.config/fish/completions/arson.fish.
    Fish,
    /// Elvish.
    Elvish,
    /// PowerShell.
    Powershell,
}

/// Options of `arson completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Options of `arson man`.
#[derive(Debug, Args)]
pub struct ManArgs {}

/// Writes the completions of `arson` for a shell to standard output.
pub(crate) fn completions_command(args: &CompletionsArgs) -> anyhow::Result<ExitCode> {
    use clap_complete::Shell as S;
    let shell = match args.shell {
        Shell::Bash => S::Bash,
        Shell::Zsh => S::Zsh,
        Shell::Fish => S::Fish,
        Shell::Elvish => S::Elvish,
        Shell::Powershell => S::PowerShell,
    };
    let mut text = Vec::new();
    clap_complete::generate(shell, &mut crate::Cli::command(), "arson", &mut text);
    crate::run::print_out(&String::from_utf8_lossy(&text), "the completions")?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the man page of `arson` (roff, section 1) to standard output, its subcommands' pages
/// after it.
pub(crate) fn man_command(_args: &ManArgs) -> anyhow::Result<ExitCode> {
    let command = crate::Cli::command();
    let mut page = Vec::new();
    clap_mangen::Man::new(command.clone())
        .render(&mut page)
        .context("rendering the man page")?;
    for sub in command.get_subcommands().filter(|s| !s.is_hide_set()) {
        clap_mangen::Man::new(sub.clone())
            .title(format!("arson-{}", sub.get_name()))
            .render(&mut page)
            .context("rendering a subcommand's man page")?;
    }
    let mut stdout = std::io::stdout().lock();
    match stdout.write_all(&page).and_then(|()| stdout.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(e).context("writing the man page")
        }
        _ => Ok(ExitCode::SUCCESS),
    }
}

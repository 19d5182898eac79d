//! `arson.sweep`: `arson sweep` run from Python, into its output folder.

use std::path::PathBuf;

use arson_cli::refuse::Stop;
use arson_cli::sweep::{SweepArgs, run_sweep};
use arson_cli::ui::Ui;
use arson_orchestrator::engine::ipc::AgentCommand;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::experiment::blocking;
use crate::options::{refused, toml_value};

/// A Python dict as a TOML table (a sweep file's text).
fn table(name: &str, dict: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut out = toml::Table::new();
    for (key, value) in dict.iter() {
        let key: String = key.extract()?;
        let path = if name.is_empty() {
            key.clone()
        } else {
            format!("{name}.{key}")
        };
        out.insert(key, value_of(&path, &value)?);
    }
    Ok(out)
}

fn value_of(path: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(dict) = value.cast::<PyDict>() {
        return Ok(toml::Value::Table(table(path, dict)?));
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(list) = value.cast::<PyList>() {
        Some(list.iter().collect())
    } else if let Ok(tuple) = value.cast::<PyTuple>() {
        Some(tuple.iter().collect())
    } else {
        None
    };
    if let Some(items) = items {
        return items
            .iter()
            .map(|v| value_of(path, v))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    toml_value(path, value)
}

/// Runs the sweep of `file` (a sweep file) or of `spec` (the same as a dict, written to
/// `out/sweep.toml`) into `out`.
#[pyfunction]
#[pyo3(signature = (out, file=None, spec=None, runs=None, seed=None, transport=None,
                    resume=false, shard=None, set=Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep(
    py: Python<'_>,
    out: PathBuf,
    file: Option<PathBuf>,
    spec: Option<&Bound<'_, PyDict>>,
    runs: Option<i64>,
    seed: Option<u64>,
    transport: Option<String>,
    resume: bool,
    shard: Option<String>,
    set: Vec<String>,
) -> PyResult<()> {
    let file = match (file, spec) {
        (Some(f), None) => f,
        (None, Some(spec)) => {
            let text = toml::to_string(&table("", spec)?)
                .map_err(|e| refused(format!("the sweep as TOML: {e}")))?;
            std::fs::create_dir_all(&out)
                .map_err(|e| PyRuntimeError::new_err(format!("creating {}: {e}", out.display())))?;
            let path = out.join("sweep.toml");
            std::fs::write(&path, text)
                .map_err(|e| PyRuntimeError::new_err(format!("writing {}: {e}", path.display())))?;
            path
        }
        _ => {
            return Err(refused(
                "give the sweep as a file or as a dict, one of them",
            ));
        }
    };
    let python: String = py.import("sys")?.getattr("executable")?.extract()?;
    let args = SweepArgs {
        file,
        out: Some(out),
        dry_run: false,
        transport,
        runs,
        seed,
        set,
        resume,
        shard,
        agent_bin: None,
        agent_command: Some(AgentCommand {
            program: PathBuf::from(python),
            leading_args: vec!["-m".into(), "arson.agent".into()],
        }),
        reference: Vec::new(),
        ..SweepArgs::default()
    };
    let ui = Ui {
        quiet: true,
        verbose: 0,
    };
    match blocking(py, 0, None, |_| run_sweep(&args, &ui))? {
        Ok(()) => Ok(()),
        Err(Stop::Refused(message)) => Err(refused(message)),
        Err(Stop::Failed(e)) if format!("{e:#}").contains("interrupted") => {
            Err(PyKeyboardInterrupt::new_err(format!("{e:#}")))
        }
        Err(Stop::Failed(e)) => Err(PyRuntimeError::new_err(format!("{e:#}"))),
    }
}

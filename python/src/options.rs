//! Python keyword options to the orchestrator's: `cell_m=100` is `--cell-m 100`. Every option
//! of `arson run` is one, under its long name in snake case; the values are read as a config
//! file's (`grid="20x20"`, `latency="2s"`, `ptp=0.75`), then validated by the orchestrator's
//! own `validate`, so a refusal says what `arson run` says.

use std::path::PathBuf;

use arson_orchestrator::config::engine_options::{EngineArgs, ipc_options};
use arson_orchestrator::config::{RawConfig, RunConfig, validate};
use arson_orchestrator::engine::ipc::{AgentCommand, IpcOptions};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use crate::ConfigError;

/// The options of the engines of agent processes (command-line options of `arson run` that are
/// not in config files), by their Python names.
const ENGINE_OPTIONS: &[&str] = &[
    "listen",
    "agent_launch",
    "wait_for_agents",
    "key_file",
    "agent_bin",
    "ipc_name",
    "experiment",
    "ipc_timeout_s",
    "journal_dir",
];

/// Every option's Python name: the experiment's (as `arson run --help` lists them), then the
/// engines'.
#[pyfunction]
pub(crate) fn option_names() -> Vec<String> {
    RawConfig::keys()
        .iter()
        .map(|k| k.replace('-', "_"))
        .chain(ENGINE_OPTIONS.iter().map(|s| s.to_string()))
        .collect()
}

/// A refusal, as `arson.ConfigError`.
pub(crate) fn refused(message: impl std::fmt::Display) -> PyErr {
    ConfigError::new_err(message.to_string())
}

/// A Python value as the TOML value a config file would hold.
pub(crate) fn toml_value(name: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        // A seed above 2^63 - 1 does not fit TOML's integers: as text, as a config file holds
        // it.
        return Ok(match value.extract::<i64>() {
            Ok(i) => toml::Value::Integer(i),
            Err(_) => toml::Value::String(value.str()?.to_string()),
        });
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    // numpy scalars, paths: by what they convert to.
    if value.hasattr("__fspath__")? {
        let os = value.py().import("os")?;
        return Ok(toml::Value::String(
            os.call_method1("fspath", (value,))?.extract()?,
        ));
    }
    if value.hasattr("dtype")? && value.hasattr("item")? {
        return toml_value(name, &value.call_method0("item")?);
    }
    Err(refused(format!(
        "{name}: a number, text, true or false, or a path is allowed, not a {}",
        value.get_type().name()?
    )))
}

/// The options of `kwargs`: the experiment's and the engines'.
pub(crate) fn parse(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<(RawConfig, EngineArgs)> {
    let keys = RawConfig::keys();
    let mut table = toml::Table::new();
    let mut engine = EngineArgs::default();
    let Some(kwargs) = kwargs else {
        return Ok((RawConfig::default(), engine));
    };
    for (key, value) in kwargs.iter() {
        let name: String = key.extract()?;
        if value.is_none() {
            continue;
        }
        let text = || -> PyResult<String> {
            if value.is_instance_of::<PyString>() {
                value.extract()
            } else if value.hasattr("__fspath__")? {
                let os = value.py().import("os")?;
                os.call_method1("fspath", (&value,))?.extract()
            } else {
                Ok(value.str()?.to_string())
            }
        };
        match name.as_str() {
            "listen" => engine.listen = Some(text()?),
            "agent_launch" => engine.agent_launch = Some(text()?),
            "wait_for_agents" => engine.wait_for_agents = Some(text()?),
            "key_file" => engine.key_file = Some(PathBuf::from(text()?)),
            "agent_bin" => engine.agent_bin = Some(PathBuf::from(text()?)),
            "ipc_name" | "experiment" => engine.ipc_name = Some(text()?),
            "journal_dir" => engine.journal_dir = Some(PathBuf::from(text()?)),
            "ipc_timeout_s" => {
                let given = text()?;
                let s = arson_orchestrator::config::seconds(&given)
                    .map_err(|e| refused(format!("ipc_timeout_s = {given}: {e}")))?;
                engine.ipc_timeout_s = Some(s);
            }
            _ => {
                let file_key = name.replace('_', "-");
                if !keys.contains(&file_key) || name.contains('-') {
                    return Err(refused(format!(
                        "unknown option {name:?}; the options are: {}",
                        option_names().join(", ")
                    )));
                }
                table.insert(file_key, toml_value(&name, &value)?);
            }
        }
    }
    let raw = RawConfig::from_table(table, |k| k.replace('-', "_")).map_err(refused)?;
    Ok((raw, engine))
}

/// The validated configuration and engine options of `kwargs`. Agents of processes are this
/// Python running `arson.agent` unless `agent_bin` (or `$ARSON_AGENT_BIN`) names a program.
pub(crate) fn configured(
    py: Python<'_>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<(RunConfig, IpcOptions)> {
    let (raw, engine) = parse(kwargs)?;
    let cfg = validate(&raw).map_err(refused)?;
    let explicit = engine.agent_bin.is_some() || std::env::var_os("ARSON_AGENT_BIN").is_some();
    let mut options = ipc_options(&engine, &cfg).map_err(refused)?;
    if !explicit {
        let python: String = py.import("sys")?.getattr("executable")?.extract()?;
        options.agent = AgentCommand {
            program: PathBuf::from(python),
            leading_args: vec!["-m".into(), "arson.agent".into()],
        };
    }
    Ok((cfg, options))
}

/// Validates the options without running anything: the configuration as the TOML `arson run
/// --print-config` prints (every option set, derived defaults resolved).
#[pyfunction]
#[pyo3(signature = (**kwargs))]
pub(crate) fn check(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    let (cfg, _) = configured(py, kwargs)?;
    Ok(cfg.to_toml())
}

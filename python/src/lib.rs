//! `arson._arson`: the extension module of ARSOn's Python package (`python/arson`). A thin layer
//! over the workspace's crates, as the `arson` binary is: options are read and validated by the
//! orchestrator's own code (`options`), experiments run on its engines (`experiment`), the
//! environments step its event loop (`stepper`), and an agent process can be this module
//! (`agent_main`, `python -m arson.agent`).
//!
//! Every error of bad input is `arson.ConfigError` (a `ValueError`) with the command line's
//! words; long calls release the interpreter and answer Ctrl-C.

mod coverage;
mod experiment;
mod observation;
mod options;
mod policy;
mod stepper;
mod sweep;
mod vector;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    arson,
    ConfigError,
    PyValueError,
    "An option or input ARSOn refuses: the message names it and says what is allowed."
);

/// The version of ARSOn this module was built from, with its commit.
#[pyfunction]
fn version() -> &'static str {
    arson_cli::build_info::LONG_VERSION
}

/// The registered policies: (name, one-line summary), in the order `arson policies` lists them.
#[pyfunction]
fn policies() -> Vec<(&'static str, &'static str)> {
    arson_agents::policy::registry::policies()
        .map(|p| (p.name(), p.spec().summary))
        .collect()
}

/// Serves as one agent process (`python -m arson.agent`, started by an experiment of
/// `transport="ipc"` or `"zenoh"`): `argv` is its command line, the program first. Returns the
/// exit code.
#[pyfunction]
fn agent_main(py: Python<'_>, argv: Vec<String>) -> u8 {
    let argv = argv.into_iter().map(Into::into).collect();
    policy::in_agent_process();
    py.detach(|| {
        arson_agents::process::entry::main_from(
            &[&policy::PYTHON],
            argv,
            Some(arson_cli::build_info::LONG_VERSION),
        )
    })
}

#[pymodule]
fn _arson(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // ARSOn's policies and the one written in Python, before anything reads the registry.
    arson_agents::policy::registry::install(&[&policy::PYTHON])
        .map_err(|e| pyo3::exceptions::PyImportError::new_err(e.to_string()))?;
    m.add("PROTOTYPE_VAR", policy::PROTOTYPE_VAR)?;
    m.add_function(wrap_pyfunction!(policy::set_policy, m)?)?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(policies, m)?)?;
    m.add_function(wrap_pyfunction!(agent_main, m)?)?;
    m.add_function(wrap_pyfunction!(options::option_names, m)?)?;
    m.add_function(wrap_pyfunction!(options::check, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::run, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::bound, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::compare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(coverage::coverage, m)?)?;
    m.add_class::<experiment::Experiment>()?;
    m.add_class::<stepper::Stepper>()?;
    m.add_class::<vector::VectorStepper>()?;
    Ok(())
}

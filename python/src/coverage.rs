//! `arson.coverage`: chapter 3's deterministic coverage (`arson coverage --json`) from Python.

use arson_cli::coverage::{CoverageArgs, coverage_to};
use arson_cli::coverage_area::area_to;
use arson_cli::refuse::Stop;
use clap::{Args as _, FromArgMatches as _};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use crate::experiment::blocking;
use crate::options::refused;

/// Plans coverage with `arson coverage`'s options in snake case (`hex="12x9"`, `uavs=3`,
/// `area="2000x1500", radius=60`, `area_file=...`, `method=...`, `svg=...`); returns its JSON
/// report (the certificate, paths and checks) as a dict.
#[pyfunction]
#[pyo3(signature = (**kwargs))]
pub(crate) fn coverage<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut argv = vec!["coverage".to_string(), "--json".to_string()];
    for (key, value) in kwargs.into_iter().flat_map(|k| k.iter()) {
        let name: String = key.extract()?;
        if name == "json" {
            continue;
        }
        let flag = format!("--{}", name.replace('_', "-"));
        if value.is_none() {
            continue;
        }
        if value.is_instance_of::<PyBool>() {
            if value.extract::<bool>()? {
                argv.push(flag);
            }
            continue;
        }
        let text = if value.hasattr("__fspath__")? {
            py.import("os")?
                .call_method1("fspath", (&value,))?
                .extract::<String>()?
        } else {
            value.str()?.to_string()
        };
        argv.push(format!("{flag}={text}"));
    }
    let command = CoverageArgs::augment_args(clap::Command::new("coverage").no_binary_name(false));
    // clap's message, its first line: what is wrong, in the command line's words.
    let clap_error = |e: clap::Error| {
        let text = e.render().to_string();
        let first = text
            .lines()
            .next()
            .unwrap_or("")
            .trim_start_matches("error: ");
        refused(first.to_string())
    };
    let matches = command.try_get_matches_from(&argv).map_err(clap_error)?;
    let args = CoverageArgs::from_arg_matches(&matches).map_err(clap_error)?;
    let mut out = Vec::new();
    let end = blocking(py, 0, None, |_| match &args.area_file {
        Some(file) => area_to(&args, file, &mut out),
        None => coverage_to(&args, &mut out),
    })?;
    match end {
        Ok(_) => {
            let text = String::from_utf8_lossy(&out);
            py.import("json")?.call_method1("loads", (text.as_ref(),))
        }
        Err(Stop::Refused(message)) => Err(refused(message)),
        Err(Stop::Failed(e)) => Err(PyRuntimeError::new_err(format!("{e:#}"))),
    }
}

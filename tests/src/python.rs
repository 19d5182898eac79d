//! The Python that checks exported missions with outside parsers (pymavlink, shapely, geojson),
//! made by `scripts/python-env.sh`.

use std::path::PathBuf;

/// `ARSON_TEST_PYTHON`, else the checkout's `target/py/bin/python3`; panics, saying how to make
/// it, if neither exists (the field tests cannot run without it, and must not pass without it).
pub fn field_python() -> PathBuf {
    if let Some(p) = std::env::var_os("ARSON_TEST_PYTHON") {
        return PathBuf::from(p);
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let venv = root
        .parent()
        .map(|w| w.join("target/py/bin/python3"))
        .unwrap_or_default();
    assert!(
        venv.exists(),
        "no Python with pymavlink, shapely and geojson at {}: run scripts/python-env.sh (or set \
         ARSON_TEST_PYTHON)",
        venv.display()
    );
    venv
}

/// The mission checker, `tests/python/check_mission.py`.
pub fn mission_checker() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/check_mission.py")
}

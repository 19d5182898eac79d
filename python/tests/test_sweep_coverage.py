"""arson.sweep and arson.coverage: the command line's outputs, from Python."""

import json

import pytest

import arson

SWEEP = {
    "runs": 6,
    "seed": 3,
    "policies": ["greedy", "random"],
    "base": {"grid": "6x6"},
    "axes": {"ptp": [0.9, 0.75]},
}


def test_a_sweep_from_a_dict_writes_what_arson_sweep_writes(tmp_path, cli):
    got = arson.sweep(SWEEP, tmp_path / "py")
    (tmp_path / "sweep.toml").write_text((tmp_path / "py" / "sweep.toml").read_text())
    cli("-q", "sweep", str(tmp_path / "sweep.toml"), "--out", str(tmp_path / "cli"))
    want = json.loads((tmp_path / "cli" / "manifest.json").read_text())
    assert got.manifest["fingerprint"] == want["fingerprint"]
    assert got.manifest["jobs_in_folder"] == 4
    assert (tmp_path / "py" / "summary.csv").read_text() == (
        tmp_path / "cli" / "summary.csv"
    ).read_text()
    pytest.importorskip("pandas")
    assert len(got.summary()) == 4 and len(got.runs()) == 24
    assert all(path.exists() for path in got.figures)


def test_a_bad_sweep_is_refused_with_its_words(tmp_path):
    with pytest.raises(arson.ConfigError, match="ptp"):
        arson.sweep(dict(SWEEP, axes={"ptp": [1.5]}), tmp_path / "bad")
    arson.sweep(SWEEP, tmp_path / "twice")
    with pytest.raises(arson.ConfigError, match="--resume"):
        arson.sweep(SWEEP, tmp_path / "twice")


def test_coverage_is_the_command_lines(cli):
    got = arson.coverage(hex="8x6", uavs=3)
    want = json.loads(cli("coverage", "--hex", "8x6", "--uavs", "3", "--json"))
    got.pop("arson"), want.pop("arson")
    assert got == want
    assert got["valid"] is True
    with pytest.raises(arson.ConfigError, match="uavs"):
        arson.coverage(hex="3x3", uavs=0)
    with pytest.raises(arson.ConfigError, match="unexpected argument"):
        arson.coverage(hex="3x3", colour="red")

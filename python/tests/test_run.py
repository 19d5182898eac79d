"""arson.run, bound, compare and the refusals: the numbers are the command line's."""

import json

import numpy as np
import pytest

import arson


def test_run_gives_the_runs_of_the_command_line_run_for_run(cli):
    options = dict(policy="greedy-fee", agents=3, ptp=0.75, pfp=0.1, runs=40, seed=7, grid="8x6")
    result = arson.run(**options)
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in options.items()]
    want = json.loads(cli("run", "--json", *flags))
    assert result.records() == want["runs"]
    assert result.summary == want["summary"]
    assert result.config == want["config"]
    times = result.runs["search_time_s"]
    assert times.dtype == np.float64 and times.shape == (40,)
    assert list(times) == [r["search_time_s"] for r in want["runs"]]
    assert result.runs["distance_m"].shape == (40, 3)
    assert list(result.runs["found"]) == [r["found"] for r in want["runs"]]
    assert list(result.runs["messages_delivered"]) == [
        r["messages"]["delivered"] for r in want["runs"]
    ]
    assert result.version == arson.version and "commit" in result.version


def test_run_over_agent_processes_equals_the_in_process_run():
    options = dict(policy="odds-time-claim", agents=3, runs=6, seed=3, grid="6x6")
    inproc = arson.run(**options)
    ipc = arson.run(transport="ipc", ipc_name=f"pyt{__import__('os').getpid() % 100000}", **options)
    assert ipc.records() == inproc.records()


def test_to_pandas_has_a_row_a_run_and_a_column_per_uav():
    pd = pytest.importorskip("pandas")
    frame = arson.run(agents=2, runs=12, grid="5x5").to_pandas()
    assert isinstance(frame, pd.DataFrame)
    assert len(frame) == 12
    assert {"search_time_s", "distance_m_0", "distance_m_1", "found"} <= set(frame.columns)


@pytest.mark.parametrize(
    "options, words",
    [
        (dict(ptp=1.5), "ptp = 1.5"),
        (dict(agents=0), "agents = 0"),
        (dict(grid="0x3"), "grid"),
        (dict(policy="smart"), "smart"),
        (dict(ptpp=0.5), 'unknown option "ptpp"'),
        (dict(bandwidth_queue=0), "bandwidth-queue = 0"),
        (dict(runs="many"), "runs"),
        (dict(seed=[1, 2]), "seed: a number, text, true or false, or a path is allowed"),
    ],
)
def test_bad_input_is_a_config_error_in_the_command_lines_words(options, words):
    with pytest.raises(arson.ConfigError) as e:
        arson.run(**options)
    assert isinstance(e.value, ValueError)
    assert words in str(e.value), str(e.value)


def test_the_options_are_the_command_lines():
    names = arson.option_names()
    assert {"agents", "policy", "ptp", "pfp", "prior_map", "latency_s", "transport"} <= set(names)
    assert "bandwidth_queue" in names
    assert "ptp = 0.75" in arson.check(ptp=0.75)


def test_bound_and_compare_are_the_command_lines(cli):
    options = dict(agents=2, runs=30, seed=1, grid="6x5")
    flags = [f"--{k}={v}" for k, v in options.items()]
    got = arson.bound(**options)
    want = json.loads(cli("bound", "--json", *flags))
    got.pop("arson"), want.pop("arson")
    assert got == want
    got = arson.compare("greedy", "random", **options)
    want = json.loads(cli("compare", "greedy", "random", "--json", *flags))
    got.pop("arson"), want.pop("arson")
    assert got == want
    with pytest.raises(arson.ConfigError):
        arson.compare("greedy", "random", policy="psychic")


def test_progress_is_reported_up_to_the_total():
    seen = []
    arson.run(runs=200, grid="6x6", progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (200, 200)
    assert all(total == 200 and 0 <= done <= 200 for done, total in seen)


def test_a_progress_function_that_raises_stops_the_experiment():
    def boom(done, total):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        arson.run(runs=200000, grid="30x30", progress=boom)
    # The engine runs again afterwards.
    assert len(arson.run(runs=3)) == 3


def _flat(record, prefix=""):
    out = {}
    for key, value in record.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}_"))
        else:
            out[f"{prefix}{key}"] = value
    return out


def test_the_columns_are_every_field_of_the_json_runs_with_their_values():
    # Faults, so that lost and restarted are not empty; two fires, so fires is (runs, 2, 2).
    result = arson.run(agents=3, runs=10, seed=2, grid="6x6", fires=2, kill="1@100",
                       restart_after="50", drop=0.2, transport="inproc")
    records = [_flat(r) for r in result.records()]
    assert sorted(result.runs) == sorted(records[0])
    for name, column in result.runs.items():
        for i, record in enumerate(records):
            got = column[i].tolist() if hasattr(column[i], "tolist") else column[i]
            got = list(got) if isinstance(got, tuple) else got
            want = record[name]
            if name == "fires":
                # The column holds each fire's (a, b); the record names them.
                want = [[f["a"], f["b"]] for f in want]
            assert got == want, (name, i)
    assert result.runs["fires"].shape == (10, 2, 2)
    assert any(result.runs["lost"])

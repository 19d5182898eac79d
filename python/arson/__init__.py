"""ARSOn from Python: multi-UAV search with stochastic sensors.

Experiments run on ARSOn's own engines (the in-process one, or one process per UAV over
iceoryx2 or Zenoh), with the options of ``arson run`` in snake case::

    import arson
    result = arson.run(policy="greedy-fee", agents=4, ptp=0.75, pfp=0.1, runs=1000)
    result.summary["mean_search_time_s"]
    result.runs["search_time_s"]          # a numpy array, run by run
    result.to_pandas()                    # with pandas installed

``arson.env`` holds the Gymnasium and PettingZoo environments. Bad input raises
:class:`ConfigError` (a ``ValueError``) with the command line's words.
"""

import json

from arson import _arson
from arson._arson import ConfigError
from arson._progress import reporter as _reporter
from arson._result import Result

__all__ = [
    "ConfigError",
    "Result",
    "bound",
    "check",
    "compare",
    "coverage",
    "option_names",
    "policies",
    "run",
    "sweep",
    "SweepResult",
    "version",
]

#: The version of ARSOn this package was built from, with its commit.
version = _arson.version()


def policies():
    """The registered policies as ``{name: summary}``, in the order ``arson policies`` lists
    them."""
    return dict(_arson.policies())


def option_names():
    """Every option's name, as the functions here take them."""
    return list(_arson.option_names())


def check(**options):
    """Validates ``options`` without running anything; returns the configuration as the TOML
    ``arson run --print-config`` prints (every option set)."""
    return _arson.check(**options)


class _PythonPolicy:
    """Sets a policy object as the ``python`` policy for one call (and for the agent processes
    it starts: pickled into their environment, with this interpreter's import path)."""

    def __init__(self, options):
        self.options = options
        self.policy = options.get("policy")
        self.saved = None

    def __enter__(self):
        import os
        import sys

        policy = self.policy
        if policy is None or isinstance(policy, str):
            return self.options
        if not callable(getattr(policy, "decide", None)):
            raise ConfigError(
                f"policy = {policy!r}: a policy name (arson.policies()) or an object with a "
                "decide(observation) -> cell method is allowed"
            )
        options = dict(self.options, policy="python")
        _arson.set_policy(policy)
        if str(options.get("transport", "ipc")) != "inproc":
            import base64
            import pickle

            try:
                pickled = pickle.dumps(policy)
            except Exception as e:
                _arson.set_policy(None)
                raise ConfigError(
                    f"policy = {policy!r}: with agent processes (transport "
                    f"{options.get('transport', 'ipc')}) the policy object must pickle, its "
                    f"class importable from a module ({e}); or run with transport='inproc'"
                ) from e
            self.saved = {k: os.environ.get(k) for k in (_arson.PROTOTYPE_VAR, "PYTHONPATH")}
            os.environ[_arson.PROTOTYPE_VAR] = base64.b64encode(pickled).decode("ascii")
            os.environ["PYTHONPATH"] = os.pathsep.join(p or os.getcwd() for p in sys.path)
        return options

    def __exit__(self, *exc):
        import os

        if self.policy is not None and not isinstance(self.policy, str):
            _arson.set_policy(None)
        for key, value in (self.saved or {}).items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        return False


def run(*, progress=False, **options):
    """Runs one experiment: ``options`` are those of ``arson run`` in snake case
    (``policy="greedy-fee", agents=4, ptp=0.75, runs=1000, seed=0, transport="ipc"``,
    ``prior_map="map.csv"``, faults, channel). The runs are those ``arson run --json`` gives
    for the same options, run for run.

    ``progress``: ``True`` for a progress bar (tqdm's, in Jupyter too, when installed), or a
    function called with ``(done, total)``. Ctrl-C interrupts the experiment
    (``KeyboardInterrupt``); the agent processes of ``transport="ipc"`` are shut down.

    ``policy`` may be an object of your own instead of a name: its ``decide(observation)``
    returns the next cell (the observation of :mod:`arson.env`), ``start_run(uav=, agents=,
    run_seed=)`` is called at each run's start if it has one, and ``state()``/``restore(s)``
    (if it has them) make and take back its checkpoints. Each UAV gets its own deep copy.
    In-process it runs on this interpreter; with agent processes (``transport="ipc"``) each
    UAV's process hosts it (its class must be importable from a module), with the same runs."""
    with _PythonPolicy(options) as options:
        name = options.get("policy") or "greedy"
        update, close = _reporter(progress, name)
        try:
            return Result(_arson.run(progress=update, **options))
        finally:
            close()


def coverage(**options):
    """Plans deterministic coverage (thesis chapter 3, ``arson coverage --json``): options
    in snake case, ``hex="12x9"`` or ``area="2000x1500", radius=60`` or ``area_file=...``,
    ``uavs=3``, ``method=...``, ``svg=...``, ``csv=...``, ``export=..., origin=...``. Returns
    the JSON report as a dict: the certificate (``valid``, ``paths``, ...) and its checks."""
    return _arson.coverage(**options)


def bound(**options):
    """The lower bound on the mean search time of any policy that acts on the evidence, for
    the options (``arson bound --json``), as a dict (``bound_s``, ``bound_se_s``, ...)."""
    return _arson.bound(**options)


def compare(a, b, *, progress=False, **options):
    """Policies ``a`` and ``b`` over the same runs, paired run by run (``arson compare A B
    --json``), as a dict: the mean difference with its standard error and 95% interval, the
    share of runs A wins, the bound and the psychic time beside them."""
    update, close = _reporter(progress, f"{a} vs {b}")
    try:
        return _arson.compare(a, b, progress=update, **options)
    finally:
        close()


class SweepResult:
    """What :func:`sweep` wrote: the folder ``out`` (what ``arson sweep --out`` writes) with
    its ``manifest`` (a dict), its tables as ``pandas`` DataFrames (:meth:`summary`,
    :meth:`runs`, :meth:`baselines`) and its ``figures`` (paths)."""

    def __init__(self, out):
        import pathlib

        self.out = pathlib.Path(out)
        manifest = self.out / "manifest.json"
        #: Whether every job of the sweep is in the folder (a shard's folder alone is not:
        #: its tables are written once the last shard ends, or by ``arson merge``).
        self.complete = manifest.exists()
        self.manifest = {}
        if self.complete:
            with open(manifest, encoding="utf-8") as f:
                self.manifest = json.load(f)
        self.figures = [self.out / p for p in self.manifest.get("figures", [])]

    def _table(self, name):
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError(f"the sweep's {name}.csv as a DataFrame needs pandas") from e
        if not self.complete:
            raise FileNotFoundError(
                f"{self.out}: the sweep is not complete here (the folder of a shard): its "
                f"tables are written when every job is there, by the last shard to finish or "
                f"by `arson merge`"
            )
        return pd.read_csv(self.out / f"{name}.csv")

    def summary(self):
        """One row per job: the policy, the axes' values, the mean search time and its
        interval, ..."""
        return self._table("summary")

    def runs(self):
        """One row per run of every job."""
        return self._table("runs")

    def baselines(self):
        """Per cell of the axes: the psychic time and the lower bound."""
        return self._table("baselines")

    def __repr__(self):
        return f"SweepResult({str(self.out)!r}, {self.manifest.get('jobs_in_folder')} jobs)"


def sweep(sweep, out, *, runs=None, seed=None, transport=None, resume=False, shard=None,
          set=None):
    """Runs a sweep (``arson sweep``) into the folder ``out``: ``sweep`` is a sweep file's
    path, or the same as a dict (``{"runs": 100, "policies": [...], "base": {...},
    "axes": {...}}``, written to ``out/sweep.toml``). ``runs``, ``seed``, ``transport``,
    ``resume``, ``shard`` (``"0/4"``) and ``set`` (``["grid=10x10"]``) are ``arson sweep``'s
    options. Returns a :class:`SweepResult`; with ``shard``, its tables are there only once
    every shard's jobs are in ``out`` (``SweepResult.complete``)."""
    import os

    if isinstance(sweep, dict):
        _arson.sweep(os.fspath(out), spec=sweep, runs=runs, seed=seed, transport=transport,
                     resume=resume, shard=shard, set=list(set or []))
    else:
        _arson.sweep(os.fspath(out), file=os.fspath(sweep), runs=runs, seed=seed,
                     transport=transport, resume=resume, shard=shard, set=list(set or []))
    return SweepResult(out)

"""The result of :func:`arson.run`: its runs as numpy columns, its summary and configuration."""

import json
from collections.abc import Mapping


class Runs(Mapping):
    """The runs of an experiment as columns: ``runs["search_time_s"]`` is a numpy array with
    one value per run; a field with one value per UAV (``distance_m``) is a 2-D array, runs by
    UAVs. Nested fields are joined with ``_`` (``messages_delivered``). Fields of varying
    length (``lost``, ``restarted``) are object arrays of tuples (of ``{"uav", "t_s"}``)."""

    def __init__(self, columns):
        import numpy as np

        self._columns = {}
        for name, dtype, shape, data in columns:
            if dtype == "array":
                array = data
            elif dtype == "O":
                array = np.empty(len(data), dtype=object)
                array[:] = data
            else:
                array = np.frombuffer(data, dtype=np.dtype(dtype)).reshape(shape)
            array.flags.writeable = False
            self._columns[name] = array
        self._len = len(next(iter(self._columns.values()))) if self._columns else 0

    def __getitem__(self, name):
        return self._columns[name]

    def __iter__(self):
        return iter(self._columns)

    def __len__(self):
        return len(self._columns)

    @property
    def count(self):
        """Number of runs."""
        return self._len

    def to_pandas(self):
        """The runs as a ``pandas.DataFrame``, one row a run: a 2-D column becomes one column
        per UAV (``distance_m_0``, ...); deeper ones (the fires' cells) stay one column of
        arrays."""
        import pandas as pd

        frame = {}
        for name, array in self._columns.items():
            if array.ndim == 2:
                for j in range(array.shape[1]):
                    frame[f"{name}_{j}"] = array[:, j]
            elif array.ndim > 2:
                frame[name] = list(array)
            else:
                frame[name] = array
        return pd.DataFrame(frame)

    def __repr__(self):
        return f"Runs({self._len} runs: {', '.join(self._columns)})"


class Result:
    """What an experiment produced (what ``arson run --json`` prints):

    - ``runs``: the runs as numpy columns (:class:`Runs`);
    - ``summary``: the statistics over them (a dict: ``mean_search_time_s``, ...);
    - ``config``: the effective configuration, every option set (a dict);
    - ``version``: the build of ARSOn that ran it;
    - ``stopped``, ``incidents``: why it ended early, and agent processes that hung or crashed.
    """

    def __init__(self, experiment):
        self._experiment = experiment
        self._runs = None
        self.summary = experiment.summary()
        self.config = experiment.config()
        extra = experiment.incidents()
        self.stopped = extra["stopped"]
        self.incidents = extra["incidents"]
        from arson import version

        self.version = version

    @property
    def runs(self):
        """The runs as numpy columns (made on first use)."""
        if self._runs is None:
            self._runs = Runs(self._experiment.columns())
        return self._runs

    def to_pandas(self):
        """The runs as a ``pandas.DataFrame`` (see :meth:`Runs.to_pandas`)."""
        return self.runs.to_pandas()

    def json(self):
        """The JSON text ``arson run --json`` prints for the same options."""
        return self._experiment.json()

    def records(self):
        """The runs as ``arson run --json`` lists them: one dict a run."""
        return json.loads(self._experiment.json())["runs"]

    def __len__(self):
        return len(self._experiment)

    def __repr__(self):
        mean = self.summary.get("mean_search_time_s")
        return (
            f"Result({self.config.get('policy')}, {len(self)} runs, "
            f"mean search time {mean:.1f} s)"
            if isinstance(mean, (int, float))
            else f"Result({self.config.get('policy')}, {len(self)} runs)"
        )

"""Progress of long calls: a bar in Jupyter or a terminal (tqdm when installed), else a line
on standard error; or the caller's own function."""

import sys


def reporter(progress, what):
    """The ``progress(done, total)`` callback for ``progress`` (``None``/``False``: none;
    ``True``: a bar; a callable: itself), and a function that closes it."""
    if not progress:
        return None, lambda: None
    if callable(progress):
        return progress, lambda: None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        tqdm = None
    if tqdm is not None:
        bar = tqdm(total=None, desc=what, unit="run")

        def update(done, total):
            if bar.total != total:
                bar.total = total
            bar.n = done
            bar.refresh()

        return update, bar.close
    last = [-1]

    def line(done, total):
        percent = 100 * done // max(total, 1)
        if percent != last[0]:
            last[0] = percent
            print(f"\r{what}: {done}/{total} runs", end="", file=sys.stderr, flush=True)

    return line, lambda: print(file=sys.stderr) if last[0] >= 0 else None

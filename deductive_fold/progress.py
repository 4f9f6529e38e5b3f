"""Progress bars for long loops: tqdm on stderr, shown only when stderr is a terminal, so
pipes, logs and tests stay clean (``TQDM_DISABLE=1`` hides them everywhere)."""

from tqdm.auto import tqdm


def progress(iterable=None, desc=None, total=None, unit="it", enabled=True, **kwargs):
    """A tqdm bar that disappears when done; ``enabled=False`` hides it."""
    return tqdm(iterable, desc=desc, total=total, unit=unit, leave=False,
                disable=None if enabled else True, **kwargs)

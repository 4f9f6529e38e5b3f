"""Matplotlib on the Agg backend, with figures written atomically as PNG, PDF or SVG.

The format comes from ``fmt`` if given, else from the file's suffix (.png, .pdf, .svg),
else PNG; the bytes are the format's own (matplotlib's pdf and svg backends), and a
suffix that names another format is an error rather than a misnamed file.
"""

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .artifacts import atomic_write_bytes  # noqa: E402
from .errors import DataError  # noqa: E402
from .figure_formats import DPI, DPI_RANGE, FORMATS  # noqa: E402


def figure_path(path, fmt=None):
    """(path, format) of a figure: ``fmt`` replaces the suffix; else the suffix decides."""
    path = Path(path)
    suffix = path.suffix.lower().lstrip(".")
    if fmt is not None:
        if fmt not in FORMATS:
            raise DataError(f"figure format {fmt!r} is not one of {', '.join(FORMATS)}")
        if suffix and suffix != fmt and suffix in FORMATS + ("jpg", "jpeg", "eps", "ps", "tif"):
            raise DataError(f"figure {path} has suffix .{suffix} but the format asked is {fmt}")
        return (path if suffix == fmt else path.with_name(path.name + "." + fmt)), fmt
    if suffix in FORMATS:
        return path, suffix
    if suffix in ("jpg", "jpeg", "eps", "ps", "tif", "tiff", "gif", "bmp"):
        raise DataError(f"figure {path}: .{suffix} is not a supported format "
                        f"({', '.join(FORMATS)})")
    return path.with_name(path.name + ".png"), "png"


def save_figure(fig, path, fmt=None, dpi=DPI):
    """Write ``fig`` to ``path`` in ``fmt`` (see ``figure_path``); returns the path."""
    path, fmt = figure_path(path, fmt)
    lo, hi = DPI_RANGE
    if not (isinstance(dpi, (int, float)) and lo <= dpi <= hi):
        raise DataError(f"dpi must be a number between {lo} and {hi}, got {dpi!r}")
    buf = io.BytesIO()
    # no creation date in pdf/svg: the same figure gives the same bytes
    meta = {"pdf": {"Creator": "deductive-fold", "CreationDate": None},
            "svg": {"Creator": "deductive-fold", "Date": None}}.get(fmt)
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight", metadata=meta)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def save_png(fig, path, dpi=120):
    return save_figure(fig, path, "png", dpi)


__all__ = ["plt", "save_figure", "save_png", "figure_path", "FORMATS", "DPI", "DPI_RANGE"]

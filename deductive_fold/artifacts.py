"""Plain-file artifacts: JSON with a ``schema`` field and version, written atomically.

Writers go through a temporary file in the target directory and ``os.replace``, so a
crash never leaves half a model. Readers check the schema and say what is wrong.
"""

import json
import math
import os
import tempfile
from pathlib import Path

from .errors import SchemaError


def atomic_write_bytes(path, data: bytes):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str):
    return atomic_write_bytes(path, text.encode("utf-8"))


def _check_finite(obj, where="$"):
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"non-finite number at {where}")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")


def read_text(path, what="file", error=None, encoding="utf-8"):
    """The text of ``path``, or a DataError (or ``error``) naming the file and the cause."""
    from .errors import DataError

    error = error or DataError
    try:
        return Path(path).read_text(encoding=encoding)
    except FileNotFoundError:
        raise error(f"{what} not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what}: {exc}", path) from None


def write_json(path, payload: dict, schema: str, version: int):
    """Write ``payload`` with ``{"schema": schema, "version": version}`` first."""
    doc = {"schema": schema, "version": version}
    doc.update(payload)
    _check_finite(doc)
    return atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=False) + "\n")


def read_json(path, schema: str, versions=(1,)):
    """Read an artifact and check its schema name and version."""
    path = Path(path)
    text = read_text(path, "file", SchemaError)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SchemaError(f"not valid JSON ({exc.msg})", path, exc.lineno) from None
    if not isinstance(doc, dict) or "schema" not in doc:
        raise SchemaError(f"not a {schema} artifact (no 'schema' field)", path)
    if doc["schema"] != schema:
        raise SchemaError(f"expected schema {schema!r}, found {doc['schema']!r}", path)
    if doc.get("version") not in versions:
        raise SchemaError(
            f"{schema} version {doc.get('version')!r} is not supported "
            f"(supported: {', '.join(map(str, versions))})", path)
    return doc


# -- readers check each field, naming the file and the field ------------------------------
def field_error(source, where, what):
    """Raise the SchemaError of a malformed field ``where`` of the artifact ``source``."""
    raise SchemaError(f"{where}: {what}", source)


def finite_number(v, source, where):
    """``v`` as a float, or the SchemaError of field ``where``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        field_error(source, where, f"expected a finite number, got {v!r}")
    return float(v)


def fluent_values(d, names, source, where):
    """``d``, checked to be {fluent: finite number} holding every one of ``names``."""
    if not isinstance(d, dict):
        field_error(source, where, f"expected {{fluent: value}}, got {type(d).__name__}")
    missing = [n for n in names if n not in d]
    if missing:
        field_error(source, where, f"missing fluents {missing}")
    for n in names:
        finite_number(d[n], source, f"{where}.{n}")
    return d

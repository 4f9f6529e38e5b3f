"""Plain-file artifacts: JSON with a ``schema`` field and version, written atomically.

Writers check the target first (a regular file or a new path in a folder one can write
in; never a directory, symlink, FIFO or device), write a temporary file beside it named
``.NAME.PID.RANDOM.tmp`` and rename it into place with SIGINT/SIGTERM held back for that
moment, so a crash or an interrupt never leaves half an artifact. A folder artifact (a
recording) is built in a temporary folder of the same naming and exchanged with the old one
in one step. A new file gets the umask's mode, a replaced one keeps its mode. Temporary
files of this naming whose process is gone (a run killed with SIGKILL) are swept on the
next write of the same target.

Readers check the size, the nesting and the numbers of the JSON before its schema, and
say exactly what is wrong and where.
"""

import contextlib
import ctypes
import json
import math
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
import time
from pathlib import Path

from . import fields
from .errors import DataError, SchemaError

MAX_JSON_BYTES = 64 * 2 ** 20   # largest JSON artifact read (ours are well under 1 MiB)
MAX_JSON_DEPTH = 64             # deepest nesting read (ours are at most about 8 deep)
STALE_TEMP_AGE_S = 3600         # a temp file without a PID in its name is stale after this
_DEFERRED = tuple(getattr(signal, s) for s in ("SIGINT", "SIGTERM", "SIGHUP")
                  if hasattr(signal, s))


# -- output paths ------------------------------------------------------------------------
def _lstat(path):
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):    # the parent check says which
        return None
    except OSError as exc:
        raise DataError(f"cannot use as output: {exc.strerror or exc}", path) from None


def _check_parent(path):
    """The nearest existing ancestor of ``path`` must be a folder one can write in."""
    p = Path(os.path.abspath(path)).parent
    while True:
        try:
            st = os.stat(p)
        except (FileNotFoundError, NotADirectoryError):
            p = p.parent
            continue
        except OSError as exc:
            raise DataError(f"cannot use as output: {p}: {exc.strerror or exc}", path) from None
        if not stat.S_ISDIR(st.st_mode):
            raise DataError(f"cannot write here: {p} is a file, not a folder", path)
        if not os.access(p, os.W_OK | os.X_OK):
            raise DataError(f"cannot write in folder {p}: permission denied", path)
        return


def check_output_file(path):
    """``path`` as a Path if a writer may (re)place it: a regular file, or a new path whose
    nearest existing folder is writable. Otherwise a DataError naming it."""
    path = Path(path)
    if not str(path) or str(path).endswith(os.sep):
        raise DataError("output needs a file name, not a folder", path)
    st = _lstat(path)
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise DataError("is a symbolic link; refusing to replace it (give a regular file "
                            "or a new path)", path)
        if stat.S_ISDIR(st.st_mode):
            raise DataError("is a directory; give a file name", path)
        if not stat.S_ISREG(st.st_mode):
            raise DataError("is not a regular file (a device, FIFO or socket); refusing to "
                            "replace it", path)
    _check_parent(path)
    return path


def check_output_dir(path, replace=False):
    """``path`` as a Path if files may be written into it (or, with ``replace``, if it may be
    replaced as a whole): an existing folder (not a symlink when replaced) one can write
    in, or a new path in a writable folder. Otherwise a DataError naming it."""
    path = Path(path)
    st = _lstat(path)
    if st is not None:
        if stat.S_ISLNK(st.st_mode) and replace:
            raise DataError("is a symbolic link; refusing to replace it (give a folder or a "
                            "new path)", path)
        try:
            st = os.stat(path)
        except OSError as exc:
            raise DataError(f"cannot use as output: {exc.strerror or exc}", path) from None
        if not stat.S_ISDIR(st.st_mode):
            raise DataError("output exists and is not a directory", path)
        if not os.access(path, os.W_OK | os.X_OK):
            raise DataError("cannot write in this folder: permission denied", path)
    if st is None or replace:
        _check_parent(path)
    return path


# -- modes, signals, temporary names -----------------------------------------------------
def umask():
    """The process's umask (read without changing it where /proc allows)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _mode_for(path, default):
    """The mode a written ``path`` gets: its own if it exists, else ``default`` & ~umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return default & ~umask()


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT, SIGTERM and SIGHUP back for a short critical step (a rename): a signal
    that arrives meanwhile is handled right after it, as it would have been. Python runs
    signal handlers in the main thread only, so elsewhere there is nothing to hold back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught, old = [], {}
    for s in _DEFERRED:
        old[s] = signal.signal(s, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for signum in caught[:1]:
            handler = old[signum]
            if callable(handler):
                handler(signum, None)
            elif handler in (signal.SIG_DFL, None):
                os.kill(os.getpid(), signum)


def _temp_prefix(path):
    return f".{path.name}.{os.getpid()}."


def _alive(pid):
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except PermissionError:      # another user's process
        return True
    except (ProcessLookupError, OverflowError, ValueError):
        return False
    return True


def _remove(p):
    try:
        if os.path.isdir(p) and not os.path.islink(p):
            shutil.rmtree(p)
        else:
            os.unlink(p)
    except FileNotFoundError:
        pass


def sweep_stale(path):
    """Remove the temporary files and folders of ``path``'s writes that no live process
    owns (``.NAME.PID.RANDOM.tmp`` of a dead PID; without a PID, or ``.NAME.old``, when
    older than STALE_TEMP_AGE_S). Returns the names removed."""
    path = Path(path)
    name = re.escape(path.name)
    with_pid = re.compile(rf"^\.{name}\.(\d+)\.[a-z0-9_]{{8}}\.tmp(\.[a-z0-9]+)?$")
    legacy = re.compile(rf"^\.{name}(\.[a-z0-9_]{{8}}\.tmp|\.old)$")
    removed = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    now = time.time()
    for e in entries:
        m = with_pid.match(e.name)
        try:
            stale = ((m and not _alive(int(m.group(1))))
                     or (legacy.match(e.name)
                         and now - e.stat(follow_symlinks=False).st_mtime > STALE_TEMP_AGE_S))
        except OSError:
            continue
        if stale:
            try:
                _remove(e.path)
                removed.append(e.name)
            except OSError:
                pass
    return removed


def _os_error(exc, path):
    return DataError(f"cannot write: {exc.strerror or exc}", path)


# -- writing -----------------------------------------------------------------------------
def atomic_write_bytes(path, data: bytes, sweep=True):
    """Write ``data`` to ``path`` through a temporary file and a rename (see the module);
    ``sweep``: first remove stale temporary files of ``path`` (``sweep_stale``)."""
    with atomic_file(path, sweep=sweep) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path, text: str):
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_file(path, extension="", sweep=True):
    """Yields a temporary path beside ``path`` (ending in ``extension``, which may choose
    the format of a library that writes by name, like open3d); when the block ends
    normally the file is renamed onto ``path``, otherwise removed. ``sweep``: first remove
    stale temporary files of ``path``."""
    path = check_output_file(path)
    tmp = None
    try:
        with signals_deferred():      # no signal between making the temp file and the try
            path.parent.mkdir(parents=True, exist_ok=True)
            if sweep:
                sweep_stale(path)
            fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), suffix=".tmp" + extension,
                                       dir=path.parent)
            os.close(fd)
        yield tmp
        with signals_deferred():
            os.chmod(tmp, _mode_for(path, 0o666))
            check_output_file(path)          # still a regular file or nothing
            os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            _remove(tmp)
        if isinstance(exc, OSError):
            raise _os_error(exc, path) from None
        raise


_RENAME_EXCHANGE = 2


def _exchange(a, b):
    """Swap two paths in one step (Linux renameat2 RENAME_EXCHANGE); False if this system
    or file system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):     # EINVAL, ENOSYS, EOPNOTSUPP: not supported here
        return False
    raise OSError(err, os.strerror(err), str(b))


def temp_dir_for(path):
    """A new temporary folder beside ``path`` (``.NAME.PID.RANDOM.tmp``, the mode
    ``path`` has or the umask gives), after sweeping ``path``'s stale ones."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        sweep_stale(path)
        tmp = Path(tempfile.mkdtemp(prefix=_temp_prefix(path), suffix=".tmp",
                                    dir=path.parent))
        os.chmod(tmp, _mode_for(path, 0o777))
    except OSError as exc:
        raise _os_error(exc, path) from None
    return tmp


@contextlib.contextmanager
def atomic_directory(path):
    """Build a folder artifact: yields a temporary folder beside ``path`` to fill; when the
    block ends normally it takes ``path``'s place in one step (exchanged with the old
    folder, which is then removed), otherwise it is removed and ``path`` is untouched."""
    path = check_output_dir(path, replace=True)
    tmp = None
    try:
        with signals_deferred():      # no signal between making the folder and the try
            tmp = temp_dir_for(path)
        yield tmp
        with signals_deferred():   # held for the renames only, not for removing the old folder
            if path.is_dir():
                if not _exchange(tmp, path):       # two renames: a short window
                    old = Path(tempfile.mkdtemp(prefix=_temp_prefix(path), suffix=".tmp",
                                                dir=path.parent))
                    os.replace(path, old / "old")
                    os.replace(tmp, path)
                    tmp = old
            else:
                os.replace(tmp, path)
                tmp = None
        if tmp is not None:     # the old folder, now under the temporary name
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException as exc:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise _os_error(exc, path) from None
        raise


def _check_finite(obj, where="$", path=None):
    """A DataError (a ValueError) at the first NaN or infinity: JSON has none, and a
    computation that made one must not leave it in a file."""
    stack = [(obj, where)]
    while stack:
        obj, where = stack.pop()
        if isinstance(obj, float) and not math.isfinite(obj):
            raise DataError(f"non-finite number {obj} at {where}; nothing written", path)
        if isinstance(obj, dict):
            stack.extend((v, f"{where}.{k}") for k, v in obj.items())
        elif isinstance(obj, (list, tuple)):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(obj))


def write_json(path, payload: dict, schema: str, version: int):
    """Write ``payload`` with ``{"schema": schema, "version": version}`` first."""
    doc = {"schema": schema, "version": version}
    doc.update(payload)
    _check_finite(doc, path=path)
    return atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=False) + "\n")


# -- reading -----------------------------------------------------------------------------
def read_text(path, what="file", error=None, encoding="utf-8", max_bytes=None):
    """The text of ``path`` (at most ``max_bytes``), or a DataError (or ``error``) naming
    the file and the cause."""
    error = error or DataError
    try:
        with open(path, "rb") as fh:
            data = fh.read(-1 if max_bytes is None else max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{what} not found", path) from None
    except IsADirectoryError:
        raise error(f"{what} is a directory, not a file", path) from None
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror or exc}", path) from None
    if max_bytes is not None and len(data) > max_bytes:
        raise error(f"{what} is larger than the limit of {max_bytes / 2 ** 20:g} MiB", path)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise error(f"cannot read {what}: not {encoding} text (byte {exc.start})",
                    path) from None


class _NonFinite(Exception):
    pass


def _finite_float(text):
    v = float(text)
    if not math.isfinite(v):
        raise _NonFinite(text)
    return v


def _constant(name):
    raise _NonFinite(name)


def _depth(doc):
    deepest, stack = 0, [(doc, 1)]
    while stack:
        obj, d = stack.pop()
        if isinstance(obj, (dict, list)):
            deepest = max(deepest, d)
            if d > MAX_JSON_DEPTH:
                return d
            stack.extend((v, d + 1) for v in (obj.values() if isinstance(obj, dict) else obj))
    return deepest


def json_error(exc):
    """The words of a JSONDecodeError with its column (its line goes in the message's
    place): "Unterminated string starting at column 5", "Expecting value (column 1)"."""
    return (f"{exc.msg} column {exc.colno}" if exc.msg.endswith(" at")
            else f"{exc.msg} (column {exc.colno})")


def parse_json(text, path, error=SchemaError):
    """JSON text -> object; ``error`` naming ``path`` if it is not JSON, holds NaN or an
    infinite (or overflowing) number, or nests deeper than MAX_JSON_DEPTH."""
    try:
        doc = json.loads(text, parse_float=_finite_float, parse_constant=_constant)
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON: {json_error(exc)}", path, exc.lineno) from None
    except _NonFinite as exc:
        raise error(f"non-finite number {exc} (JSON numbers must be finite)", path) from None
    except RecursionError:
        raise error(f"JSON nested more than {MAX_JSON_DEPTH} levels deep", path) from None
    except ValueError as exc:      # e.g. an integer of more than 4300 digits
        raise error(f"not valid JSON ({exc})", path) from None
    if _depth(doc) > MAX_JSON_DEPTH:
        raise error(f"JSON nested more than {MAX_JSON_DEPTH} levels deep", path)
    return doc


def read_json(path, schema: str, versions=(1,)):
    """Read an artifact and check its schema name and version."""
    path = Path(path)
    doc = parse_json(read_text(path, "file", SchemaError, max_bytes=MAX_JSON_BYTES), path)
    if not isinstance(doc, dict) or "schema" not in doc:
        raise SchemaError(f"not a {schema} artifact (no 'schema' field)", path)
    if doc["schema"] != schema:
        raise SchemaError(f"expected schema {schema!r}, found {_short(doc['schema'])}", path)
    if doc.get("version") not in versions or isinstance(doc.get("version"), bool):
        raise SchemaError(
            f"{schema} version {_short(doc.get('version'))} is not supported "
            f"(supported: {', '.join(map(str, versions))})", path)
    return doc


def _short(v, n=40):
    r = repr(v)
    return r if len(r) <= n else r[: n - 3] + "..."


# -- readers check each field, naming the file and the field ------------------------------
# (the typed readers live in ``fields.py``; these keep the (value, source, where) order
# the plan and execution readers call them with)
def field_error(source, where, what):
    """Raise the SchemaError of a malformed field ``where`` of the artifact ``source``."""
    fields.fail(source, where, what)


def finite_number(v, source, where):
    """``v`` as a float, or the SchemaError of field ``where``."""
    return fields.number(v, where, source)


def fluent_values(d, names, source, where):
    """``d``, checked to be {fluent: finite number} holding every one of ``names``."""
    if not isinstance(d, dict):
        field_error(source, where, f"expected {{fluent: value}}, got {fields.describe(d)}")
    missing = [n for n in names if n not in d]
    if missing:
        field_error(source, where, f"missing fluents {missing}")
    for n in names:
        finite_number(d[n], source, f"{where}.{n}")
    return d

"""A PCD or PLY file checked against its own header before open3d reads it.

open3d reads what it can and fills the rest: a file cut short, or whose header claims ten
times the points it holds, comes back padded with zeros, and a token like ``abc`` reads
as 0. Each of those would give fluents of a cloth that was never seen. So the header is
parsed here (PCD: FIELDS/SIZE/TYPE/COUNT/POINTS/DATA; PLY: format, the vertex element
and its properties) and the body must hold exactly the points it declares: every ASCII
line the declared number of numbers, every binary body the declared number of bytes. A
DataError names the file and, for ASCII, the line.

The largest cloud file read is ``MAX_CLOUD_BYTES``.
"""

import re

import numpy as np

from ..errors import DataError

MAX_CLOUD_BYTES = 256 * 2 ** 20   # a 512 x 424 Kinect frame as ASCII PCD is about 8 MB
_HEADER_BYTES = 64 * 1024
_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2,
              "int16": 2, "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4,
              "float": 4, "float32": 4, "double": 8, "float64": 8}


def check_cloud_file(path, data=None):
    """Raise a DataError unless the PCD/PLY file at ``path`` holds what its header says."""
    if data is None:
        with open(path, "rb") as fh:
            data = fh.read(MAX_CLOUD_BYTES + 1)
    if len(data) > MAX_CLOUD_BYTES:
        raise DataError(f"cloud file is larger than the limit of {MAX_CLOUD_BYTES // 2 ** 20} "
                        "MiB", path)
    if not data.strip():
        raise DataError("unreadable point cloud: the file is empty", path)
    if data[:3] == b"ply":
        return _check_ply(path, data)
    if str(path).lower().endswith(".ply"):
        raise DataError("unreadable point cloud: a PLY file starts with the line 'ply', this "
                        f"one with {data.splitlines()[0][:20].decode('latin-1')!r}", path)
    return _check_pcd(path, data)


def _header(path, data, end):
    """(header lines, offset of the body) of a header that ends with the line ``end``."""
    head = data[:_HEADER_BYTES]
    lines, offset = [], 0
    while offset < len(head):
        nl = head.find(b"\n", offset)
        if nl < 0:
            break
        line = head[offset:nl].decode("latin-1").strip()
        offset = nl + 1
        lines.append(line)
        if line.split()[:1] == [end]:
            return lines, offset
    raise DataError(f"unreadable point cloud: no '{end}' line ends its header", path)


def _int(tok, what, path):
    if not re.fullmatch(r"[0-9]{1,12}", tok):   # ASCII digits, short enough for int()
        raise DataError(f"header: {what} {tok[:20]!r} is not a whole number", path)
    return int(tok)


def _check_ascii(path, body, n, per_point, first_line):
    """``body`` (bytes after the header) holds n lines of ``per_point`` numbers."""
    lines = [s for s in body.decode("latin-1").splitlines()]
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) < n:
        raise DataError(f"header declares {n} points, the file holds {len(lines)} (cut short?)",
                        path)
    for i, line in enumerate(lines[:n]):
        tok = line.split()
        if len(tok) != per_point:
            raise DataError(f"{len(tok)} values on a point's line, the header declares "
                            f"{per_point}", path, first_line + i)
    try:
        np.array(" ".join(lines[:n]).split(), dtype=float)
    except ValueError:
        for i, line in enumerate(lines[:n]):
            for t in line.split():
                try:
                    float(t)
                except ValueError:
                    raise DataError(f"value {t[:20]!r} is not a number", path,
                                    first_line + i) from None
    return lines[n:]


def _check_pcd(path, data):
    lines, offset = _header(path, data, "DATA")
    keys = {}
    for line in lines:
        tok = line.split()
        if tok and not tok[0].startswith("#"):
            if tok[0].upper() in keys:
                raise DataError(f"header: {tok[0][:20]} is given twice", path)
            keys[tok[0].upper()] = tok[1:]
    fields = keys.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise DataError(f"header: FIELDS {' '.join(fields)[:40]!r} lack x y z", path)
    sizes = [_int(t, "SIZE", path) for t in keys.get("SIZE", [])]
    counts = [_int(t, "COUNT", path) for t in keys.get("COUNT", ["1"] * len(fields))]
    if not (len(sizes) == len(counts) == len(fields) == len(keys.get("TYPE", []))):
        raise DataError("header: FIELDS, SIZE, TYPE and COUNT differ in length", path)
    if "POINTS" in keys:
        n = _int((keys["POINTS"] or ["?"])[0], "POINTS", path)
    else:
        w, h = keys.get("WIDTH", ["?"]), keys.get("HEIGHT", ["1"])
        n = _int(w[0], "WIDTH", path) * _int(h[0], "HEIGHT", path)
    if n == 0:
        raise DataError("empty point cloud (the header declares 0 points)", path)
    kind = (keys["DATA"] or ["?"])[0].lower()
    body = data[offset:]
    if kind == "ascii":
        _check_ascii(path, body, n, sum(counts), len(lines) + 1)
    elif kind == "binary":
        need = n * sum(s * c for s, c in zip(sizes, counts))
        if len(body) < need:
            raise DataError(f"header declares {n} points ({need} bytes), the file holds "
                            f"{len(body)} bytes of them (cut short?)", path)
    elif kind == "binary_compressed":
        if len(body) < 8:
            raise DataError("compressed data is cut short", path)
        packed = int.from_bytes(body[:4], "little")
        if len(body) - 8 < packed:
            raise DataError(f"compressed data of {packed} bytes, the file holds "
                            f"{len(body) - 8} (cut short?)", path)
    else:
        raise DataError(f"header: DATA {kind[:20]!r} is not ascii, binary or "
                        "binary_compressed", path)


def _check_ply(path, data):
    lines, offset = _header(path, data, "end_header")
    fmt, elements = None, []
    for line in lines:
        tok = line.split()
        if tok[:1] == ["format"] and len(tok) >= 2:
            fmt = tok[1]
        elif tok[:1] == ["element"] and len(tok) == 3:
            elements.append([tok[1], _int(tok[2], f"element {tok[1]}", path), []])
        elif tok[:1] == ["property"] and elements:
            elements[-1][2].append(tok[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise DataError(f"unreadable point cloud: format {str(fmt)[:30]!r} is not a PLY format",
                        path)
    names = [e[0] for e in elements]
    if len(set(names)) != len(names):
        raise DataError("header: an element is declared twice", path)
    if "vertex" not in names:
        raise DataError("header: no vertex element", path)
    v = names.index("vertex")
    name, n, props = elements[v]
    if n == 0:
        raise DataError("empty point cloud (the header declares 0 points)", path)
    if not {"x", "y", "z"} <= {p[-1] for p in props}:
        raise DataError("header: the vertex element lacks x, y or z", path)
    if any(e[1] for e in elements[:v]):
        return          # other elements come first: their size is not known in advance
    if any(p[0] == "list" for p in props):
        return
    body = data[offset:]
    if fmt == "ascii":
        _check_ascii(path, body, n, len(props), len(lines) + 1)
        return
    try:
        need = n * sum(_PLY_SIZES[p[0]] for p in props)
    except KeyError:
        raise DataError(f"header: unknown property type in {props}", path) from None
    if len(body) < need:
        raise DataError(f"header declares {n} points ({need} bytes), the file holds "
                        f"{len(body)} bytes of them (cut short?)", path)

"""The artifact store: arrays as ``.npy`` files, summaries as ``.json``, exports as text.

Every file is written to a temporary name in its final directory, flushed, and renamed
into place (``os.replace`` is atomic on POSIX), so a reader or a crash never sees half a
file. Paths recorded in the database are relative to the store's root; a file is only
ever served by artifact id, and :func:`resolve` refuses any path that leaves the root.
Workers write files and return :class:`StoredFile` descriptors; only the API process
turns them into rows.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ripplelab.jsonable import jsonable

TMP_SUFFIX = ".part"


@dataclass(frozen=True, kw_only=True, slots=True)
class StoredFile:
    """A file in the store, as a worker reports it back to the API process."""

    name: str
    path: str  # relative to the store's root, POSIX separators
    media_type: str
    sha256: str
    size_bytes: int
    dtype: str | None = None
    shape: tuple[int, ...] | None = None

    def row_fields(self) -> dict[str, Any]:
        """The fields of an ``Artifact`` row."""
        return {
            "name": self.name,
            "path": self.path,
            "media_type": self.media_type,
            "sha256": self.sha256,
            "size_bytes": self.size_bytes,
            "dtype": self.dtype,
            "shape": list(self.shape) if self.shape is not None else None,
        }


def _safe_name(name: str) -> str:
    if not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise ValueError(f"artifact name {name!r} is not a plain file name")
    return name


def _write_atomic(root: Path, rel_dir: str, name: str, data: bytes, media_type: str, **meta):
    name = _safe_name(name)
    directory = resolve(root, rel_dir, must_exist=False)
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=TMP_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, directory / name)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    rel = (Path(rel_dir) / name).as_posix()
    return StoredFile(
        name=name,
        path=rel,
        media_type=media_type,
        sha256=hashlib.sha256(data).hexdigest(),
        size_bytes=len(data),
        **meta,
    )


def write_array(root: Path, rel_dir: str, name: str, array: np.ndarray) -> StoredFile:
    """Store one array as ``<name>.npy`` (``name`` without the suffix)."""
    a = np.ascontiguousarray(array)
    if a.dtype == object:
        raise ValueError(f"array {name!r}: object arrays cannot be stored")
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return _write_atomic(
        root,
        rel_dir,
        f"{name}.npy",
        buf.getvalue(),
        "application/x-npy",
        dtype=a.dtype.str,
        shape=tuple(int(n) for n in a.shape),
    )


def write_json(root: Path, rel_dir: str, name: str, obj: Any) -> StoredFile:
    """Store a JSON document (numpy values converted, NaN as null)."""
    data = json.dumps(jsonable(obj), allow_nan=False, indent=1).encode()
    return _write_atomic(root, rel_dir, name, data, "application/json")


def write_text(
    root: Path, rel_dir: str, name: str, text: str, media_type: str = "text/plain"
) -> StoredFile:
    """Store a text file (exports such as CSV)."""
    return _write_atomic(root, rel_dir, name, text.encode("utf-8"), media_type)


def resolve(root: Path, rel_path: str, *, must_exist: bool = True) -> Path:
    """The absolute path of ``rel_path`` under ``root``; refuses anything outside it."""
    root_abs = root.resolve()
    p = (root_abs / rel_path).resolve()
    if p != root_abs and root_abs not in p.parents:
        raise PermissionError(f"path {rel_path!r} leaves the artifact store")
    if must_exist and not p.is_file():
        raise FileNotFoundError(rel_path)
    return p


def load_array(root: Path, rel_path: str) -> np.ndarray:
    """Read a stored ``.npy`` (no pickles)."""
    return np.load(resolve(root, rel_path), allow_pickle=False)


def load_json(root: Path, rel_path: str) -> Any:
    return json.loads(resolve(root, rel_path).read_text())


def remove_dir(root: Path, rel_dir: str) -> None:
    """Delete a directory of the store (a failed or superseded attempt)."""
    try:
        p = resolve(root, rel_dir, must_exist=False)
    except PermissionError:
        return
    if p != root.resolve():
        shutil.rmtree(p, ignore_errors=True)


def remove_partial(root: Path) -> int:
    """Delete temporary files left by a crash; returns how many."""
    n = 0
    if root.is_dir():
        for p in root.rglob(f"*{TMP_SUFFIX}"):
            p.unlink(missing_ok=True)
            n += 1
    return n

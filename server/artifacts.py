"""The artifact store: arrays as ``.npy`` files, summaries as ``.json``, exports as text.

Every file is written to a temporary name in its final directory, flushed, and renamed
into place (``os.replace`` is atomic on POSIX), so a reader or a crash never sees half a
file. Paths recorded in the database are relative to the store's root; a file is only
ever served by artifact id, and :func:`resolve` refuses any path that leaves the root.
Workers write files and return :class:`StoredFile` descriptors; only the API process
turns them into rows.

What is served is verified first (:func:`verified_path`, :func:`verified_bytes`): the
file's size against its row always, its sha256 whenever the file is read whole anyway. A
file that is missing or does not match is a :class:`DamagedArtifact`, a 409 naming the
artifact; :func:`check_store` verifies the whole store (``ripplelab db check``). A write
that finds the disk full is a :class:`DiskFull` (``errno.ENOSPC``) saying how much it was
writing; :func:`disk_full_message` puts it in words.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from starlette.exceptions import HTTPException  # FastAPI answers it; workers never load FastAPI

from ripplelab.jsonable import jsonable

TMP_SUFFIX = ".part"
HASH_BOUND_BYTES = 64 * 2**20
"""Files up to this size are hashed also where they are not read whole (a download, a
memory-mapped replay): sha256 runs at about 1 GB/s, 0.1 ms for a 4096x3 float64 table,
2.5 ms for a default campaign's largest artifact (2.9 MB); larger ones are checked by
size there."""


class ArtifactRow(Protocol):
    """What verification reads of an ``Artifact`` row."""

    id: int | None
    name: str
    path: str
    size_bytes: int | None
    sha256: str


class DamagedArtifact(HTTPException):
    """A stored file that is missing or does not match its row: a 409 naming the artifact
    (id and file name, never a server path) and what is wrong.

    It is an ``HTTPException``, so a route that lets it through answers it as it is; its
    ``str`` is the message alone (the 3D viewer shows it). A row whose path leaves the
    store names no file of it: a 404, as for an id without a row.
    """

    def __init__(self, artifact_id: int | None, name: str, problem: str, status: int = 409):
        self.artifact_id, self.name, self.problem = artifact_id, name, problem
        detail = f"artifact {artifact_id} ({name}) {problem}"
        super().__init__(status_code=status, detail=detail)

    def __str__(self) -> str:
        return str(self.detail)

    def __reduce__(self):
        return (type(self), (self.artifact_id, self.name, self.problem, self.status_code))


class DiskFull(OSError):
    """ENOSPC while writing a file of the store; ``writing`` is the size of that file."""

    def __init__(self, name: str, writing: int) -> None:
        super().__init__(errno.ENOSPC, os.strerror(errno.ENOSPC), name)
        self.writing = writing

    def __reduce__(self):
        return (type(self), (self.filename, self.writing))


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
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=TMP_SUFFIX)
    except OSError as e:
        _raise_full(e, name, len(data))
        raise
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, directory / name)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        _raise_full(e, name, len(data))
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
    """Read a stored ``.npy`` (no pickles), unverified: what is served goes through
    :func:`verified_array`."""
    return np.load(resolve(root, rel_path), allow_pickle=False)


def load_json(root: Path, rel_path: str) -> Any:
    """Read a stored JSON document, unverified (what is served: :func:`verified_json`)."""
    return json.loads(resolve(root, rel_path).read_text())


# ----------------------------------------------------------------------------------------
# Verification: a file is served only as its row recorded it


def _stat_checked(root: Path, a: ArtifactRow) -> tuple[Path, int]:
    """The file's path and size, its size checked against the row's."""
    try:
        p = resolve(root, a.path, must_exist=False)
        size = p.stat().st_size
        if not p.is_file():
            raise FileNotFoundError(a.path)
    except PermissionError:
        raise DamagedArtifact(
            a.id, a.name, "is not in the store: its path leaves it", 404
        ) from None
    except FileNotFoundError:
        raise DamagedArtifact(a.id, a.name, "is missing from the store") from None
    except OSError as e:
        raise DamagedArtifact(a.id, a.name, f"cannot be read: {e.strerror}") from None
    if a.size_bytes is not None and size != a.size_bytes:
        raise DamagedArtifact(
            a.id, a.name, f"is damaged: {size} bytes on disk, {a.size_bytes} recorded"
        )
    return p, size


def _sha256_mismatch(a: ArtifactRow) -> DamagedArtifact:
    return DamagedArtifact(a.id, a.name, "is damaged: its sha256 does not match")


def verified_path(root: Path, a: ArtifactRow, *, whole: bool = False) -> Path:
    """The path of an artifact's file, checked against its row: present and of the
    recorded size always (one ``stat``), its sha256 too with ``whole`` (the file is read
    once, in chunks). Raises :class:`DamagedArtifact`."""
    p, _ = _stat_checked(root, a)
    if whole:
        try:
            with p.open("rb") as f:
                digest = hashlib.file_digest(f, "sha256").hexdigest()
        except OSError as e:
            raise DamagedArtifact(a.id, a.name, f"cannot be read: {e.strerror}") from None
        if digest != a.sha256:
            raise _sha256_mismatch(a)
    return p


def within_hash_bound(a: ArtifactRow) -> bool:
    """Whether ``a`` is hashed where it is not read whole (:data:`HASH_BOUND_BYTES`)."""
    return a.size_bytes is None or a.size_bytes <= HASH_BOUND_BYTES


def verified_bytes(root: Path, a: ArtifactRow) -> bytes:
    """An artifact's file read whole, its size and sha256 checked on the bytes read (what
    is checked is what is used). Raises :class:`DamagedArtifact`."""
    p, _ = _stat_checked(root, a)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise DamagedArtifact(a.id, a.name, f"cannot be read: {e.strerror}") from None
    if a.size_bytes is not None and len(data) != a.size_bytes:
        raise DamagedArtifact(
            a.id, a.name, f"is damaged: {len(data)} bytes on disk, {a.size_bytes} recorded"
        )
    if hashlib.sha256(data).hexdigest() != a.sha256:
        raise _sha256_mismatch(a)
    return data


def verified_array(root: Path, a: ArtifactRow) -> np.ndarray:
    """A stored ``.npy`` (no pickles) read whole and verified (:func:`verified_bytes`)."""
    return np.load(io.BytesIO(verified_bytes(root, a)), allow_pickle=False)


def verified_json(root: Path, a: ArtifactRow) -> Any:
    """A stored JSON document read whole and verified (:func:`verified_bytes`)."""
    return json.loads(verified_bytes(root, a))


@dataclass(kw_only=True, slots=True)
class StoreCheck:
    """What :func:`check_store` found."""

    checked: int = 0
    bytes: int = 0
    damaged: list[dict[str, Any]] = field(default_factory=list)
    """Per damaged artifact: ``id``, ``name``, ``path``, ``owner`` and ``problem``."""
    unreferenced: list[str] = field(default_factory=list)
    """Files of the store no artifact row names (paths relative to the root)."""
    partial: list[str] = field(default_factory=list)
    """Temporary files of an interrupted write (removed at the server's next start)."""

    @property
    def ok(self) -> bool:
        return not self.damaged


def _owner(a: Any) -> str | None:
    for what in ("job", "motor", "calibration"):
        if getattr(a, f"{what}_id", None) is not None:
            return f"{what} {getattr(a, f'{what}_id')}"
    return None


def check_store(root: Path, rows: Iterable[ArtifactRow]) -> StoreCheck:
    """Verify every artifact row's file (present, size, sha256), and list the files of
    the store that no row names (``partial`` for an interrupted write's temporary file)."""
    out = StoreCheck()
    named: set[str] = set()
    for a in rows:
        out.checked += 1
        named.add(Path(a.path).as_posix())
        try:
            verified_path(root, a, whole=True)
            out.bytes += int(a.size_bytes or 0)
        except DamagedArtifact as e:
            out.damaged.append(
                {
                    "id": a.id,
                    "name": a.name,
                    "path": a.path,
                    "owner": _owner(a),
                    "problem": e.problem,
                }
            )
    if root.is_dir():
        for p in sorted(root.rglob("*")):
            if not p.is_file():
                continue
            rel = p.relative_to(root).as_posix()
            if rel.endswith(TMP_SUFFIX):
                out.partial.append(rel)
            elif rel not in named:
                out.unreferenced.append(rel)
    return out


# ----------------------------------------------------------------------------------------
# A full disk


def _raise_full(e: BaseException, name: str, size: int) -> None:
    """A :class:`DiskFull` when ``e`` is ENOSPC: the file ``name`` of ``size`` bytes did
    not fit (the temporary file is already gone)."""
    if isinstance(e, OSError) and e.errno == errno.ENOSPC and not isinstance(e, DiskFull):
        raise DiskFull(name, size) from e


def disk_full(e: BaseException | None) -> OSError | None:
    """The ENOSPC error in ``e``'s chain (``__cause__``, ``__context__``), if any."""
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno == errno.ENOSPC:
            return e
        e = e.__cause__ or e.__context__
    return None


def dir_bytes(root: Path, rel_dir: str) -> int:
    """Bytes of the files under a directory of the store (0 if there is none)."""
    try:
        d = resolve(root, rel_dir, must_exist=False)
        return sum(p.stat().st_size for p in d.rglob("*") if p.is_file())
    except OSError:
        return 0


def free_bytes(root: Path) -> int:
    """Free bytes on the file system of ``root`` (its nearest existing parent)."""
    p = Path(root).resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    return shutil.disk_usage(p).free


def megabytes(n: int) -> str:
    """``n`` bytes in words: '3.2 MB', '0.04 MB'."""
    return f"{n / 1e6:.1f} MB" if n >= 1e5 or n == 0 else f"{n / 1e6:.2f} MB"


def disk_full_message(free: int, needed: int, basis: str) -> str:
    """'the data directory is full: 0.8 MB free, 13.7 MB needed (basis)'."""
    free_mb, needed_mb = megabytes(free), megabytes(needed)
    return f"the data directory is full: {free_mb} free, {needed_mb} needed ({basis})"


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

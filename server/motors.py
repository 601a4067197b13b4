"""Motors on the server: built by ``sim.spec``, stored as ``.npy`` tables, cached.

A stored motor is two artifacts, ``K.npy`` (n_enc, 3) and ``tau_cog.npy`` (n_enc,), and
a row with the description it came from. Motors are immutable once stored, so the
in-process cache is keyed by id, and by what a ``stat`` says of the two files (size,
modification time, inode): each use checks the files' sizes against their rows, and a
table whose file changed is read again, its size and sha256 verified
(:func:`~ripplelab.server.artifacts.verified_array`; a damaged one is a 409).
"""

from __future__ import annotations

import os
import threading
import uuid
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlmodel import Session

from ripplelab.sim.motor import Motor as SimMotor
from ripplelab.sim.motor import resample_periodic
from ripplelab.sim.spec import motor_from_spec, read_cogging_csv, read_emf_csv

from . import artifacts
from .db import writing
from .models import Artifact, Motor


class _LRU:
    def __init__(self, size: int) -> None:
        self.size = size
        self._d: OrderedDict[Any, SimMotor] = OrderedDict()
        self._lock = threading.Lock()

    def get_or_make(self, key: Any, make: Callable[[], SimMotor]) -> SimMotor:
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                return self._d[key]
        value = make()
        with self._lock:
            self._d[key] = value
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return value


def build(spec: dict[str, Any]) -> SimMotor:
    """A motor from a ``sim.spec`` document (ValueError naming the bad field)."""
    return motor_from_spec(spec)


def from_tables(
    *,
    emf_csv: bytes,
    cogging_csv: bytes | None,
    pole_pairs: int,
    name: str,
    encoder_states: int | None = None,
) -> SimMotor:
    """A motor from uploaded CSV tables (``sim.spec`` formats); ValueError if malformed."""
    K = read_emf_csv(bytes(emf_csv))
    tau = read_cogging_csv(bytes(cogging_csv)) if cogging_csv is not None else None
    if encoder_states is not None:
        if K.shape[0] != encoder_states:
            K = resample_periodic(K, encoder_states)
        if tau is not None and tau.shape[0] != encoder_states:
            tau = resample_periodic(tau, encoder_states)
    if tau is not None and tau.shape[0] != K.shape[0]:
        raise ValueError(
            f"cogging table: {tau.shape[0]} encoder states, but the back-EMF table has "
            f"{K.shape[0]}; give encoder_states to resample both"
        )
    return SimMotor(P=pole_pairs, K=K, tau_cog=tau, name=name)


class MotorStore:
    """Stored motors of one server (its database and artifact root) and their cache."""

    def __init__(self, *, engine, root: Path) -> None:
        self.engine = engine
        self.root = root
        self._stored = _LRU(64)
        self._inline = _LRU(32)

    def build_cached(self, spec: dict[str, Any], key: str) -> SimMotor:
        """:func:`build` for inline descriptions, cached by their canonical JSON."""
        return self._inline.get_or_make(key, lambda: build(spec))

    def store(self, *, motor: SimMotor, name: str, source: str, spec: dict[str, Any]) -> Motor:
        """Write the tables (atomic files), then the rows in one transaction."""
        rel_dir = f"motors/{uuid.uuid4().hex}"
        try:
            fk = artifacts.write_array(self.root, rel_dir, "K", motor.K)
            fc = artifacts.write_array(self.root, rel_dir, "tau_cog", motor.tau_cog)
            with writing(self.engine) as session:
                ak = Artifact(**fk.row_fields())
                ac = Artifact(**fc.row_fields())
                session.add(ak)
                session.add(ac)
                session.flush()
                row = Motor(
                    name=name,
                    pole_pairs=motor.P,
                    encoder_states=motor.n_enc,
                    source=source,
                    spec=spec,
                    emf_artifact_id=ak.id,
                    cogging_artifact_id=ac.id,
                )
                session.add(row)
                session.flush()
                ak.motor_id = row.id
                ac.motor_id = row.id
                session.add(ak)
                session.add(ac)
        except BaseException:
            artifacts.remove_dir(self.root, rel_dir)
            raise
        self._stored.get_or_make(self._key(row.id, (ak, ac)), lambda: motor)
        return row

    def _key(self, motor_id: int, tables: tuple[Artifact, Artifact]) -> tuple:
        """The cache key of a stored motor: its id and each table's file as ``stat`` sees
        it, its size checked against the row (DamagedArtifact)."""
        sig = []
        for a in tables:
            st = os.stat(artifacts.verified_path(self.root, a))
            sig.append((st.st_size, st.st_mtime_ns, st.st_ino))
        return (motor_id, *sig)

    def load(self, *, session: Session, motor_id: int) -> tuple[Motor, SimMotor] | None:
        """The row and the ``sim`` motor of a stored motor (None if there is none); a
        table that is missing or damaged raises DamagedArtifact (a 409)."""
        row = session.get(Motor, motor_id)
        if row is None:
            return None
        tables = []
        for art_id, name in (
            (row.emf_artifact_id, "K.npy"),
            (row.cogging_artifact_id, "tau_cog.npy"),
        ):
            a = session.get(Artifact, art_id)
            if a is None:
                raise artifacts.DamagedArtifact(art_id, name, f"of motor {motor_id} has no row")
            tables.append(a)
        ak, ac = tables

        def make() -> SimMotor:
            K = artifacts.verified_array(self.root, ak)
            tau = artifacts.verified_array(self.root, ac)
            return SimMotor(P=row.pole_pairs, K=K, tau_cog=tau, name=row.name)

        return row, self._stored.get_or_make(self._key(motor_id, (ak, ac)), make)

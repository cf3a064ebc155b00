"""Writing bags: contract bags message by message, and the recorder's crash-safe flushing writer.

Both write rosbag2 directories (metadata version 9, Jazzy) with ``rosbags``' Writer and the one
typestore of :mod:`soft_model.bags.typestore`, so they open in ``ros2 bag``, Foxglove and
PlotJuggler. No rclpy.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from soft_model import conversions as cv
from soft_model.bags.errors import BagError
from soft_model.bags.typestore import FLUID_PRESSURE, LATCHED_QOS, msgdef_and_hash, new_message, typestore
from soft_model.core.description import RobotDescription

__all__ = ["DEFAULT_CHUNK_SIZE", "ContractBagWriter", "IncrementalWriter"]

DEFAULT_CHUNK_SIZE = 256 * 1024
"""The recorder closes an mcap chunk above this many bytes [B] (rosbags' own default is 1 MiB)."""


class IncrementalWriter:
    """A rosbags ``Writer`` (mcap) whose pending chunk is closed and flushed often.

    rosbags closes an mcap chunk only at 1 MiB and writes the file through a buffered handle;
    after SIGKILL such a bag loses up to a MiB plus the buffer. This wrapper closes the pending
    chunk (``McapWriter.close_chunk``) when it holds more than ``chunk_size`` bytes or when
    :meth:`flush` is called, then flushes the file object (and ``os.fsync`` if ``fsync``). What a
    kill leaves behind is read by :func:`soft_model.bags.recovery.recover_mcap` (every flushed
    chunk) and closed by ``soft-bag reindex``.

    Args:
        path: bag directory to create (must not exist).
        chunk_size: close a chunk above this many bytes [B].
        fsync: also fsync after each flush (survives power loss, slower).
    """

    def __init__(self, path: Path, chunk_size: int = DEFAULT_CHUNK_SIZE, fsync: bool = False) -> None:
        self.path = Path(path)
        self.chunk_size = int(chunk_size)
        self.fsync = fsync
        self.writer = Writer(self.path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        storage = self.writer.storage
        if not (hasattr(storage, "close_chunk") and hasattr(storage, "chunk") and hasattr(storage, "bio")):
            raise BagError("this rosbags version's mcap writer has no close_chunk(): cannot flush often")
        self._storage: Any = storage
        self.typestore = typestore()
        self.count = 0
        self.bytes = 0

    def add_topic(self, topic: str, msgtype: str, offered: Sequence[Qos], msgdef: str = "") -> Any:
        """Add a connection (topic, type, offered QoS profiles as rosbags ``Qos``); returns it.

        ``msgdef``: the type's definition text when known (a recovered bag's schema); else the
        typestore's (an unknown type is registered from its installed ``.msg``, or BagError).
        """
        own, digest = msgdef_and_hash(msgtype, self.typestore)
        return self.writer.add_connection(
            topic, msgtype, msgdef=msgdef or own, rihs01=digest, offered_qos_profiles=list(offered)
        )

    def write(self, connection: Any, timestamp_ns: int, data: bytes) -> None:
        """Store one serialized message with its receive time [ns since epoch]."""
        self.writer.write(connection, timestamp_ns, data)
        self.count += 1
        self.bytes += len(data)
        if self._storage.chunk.bio.tell() > self.chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the pending chunk (if it holds anything) and push it to the file."""
        if self._storage.chunk.bio.tell():
            self._storage.close_chunk()
        self._storage.bio.flush()
        if self.fsync:
            os.fsync(self._storage.bio.fileno())

    def close(self) -> None:
        """Write the mcap summary and footer and ``metadata.yaml``."""
        self.writer.close()


class ContractBagWriter:
    """Write a contract bag (rosbag2 version 9, Jazzy typestore) message by message.

    Use as a context manager; the bag is closed (metadata.yaml written) on exit, also after an
    exception, so what was written stays readable::

        with ContractBagWriter(out_dir) as bag:
            bag.write_description(desc, t_ns)
            bag.write_joint_state(t_ns, desc.joint_names(), q, qd)

    Every ``write_*`` takes the receive (log) time ``t_ns`` [ns]; the header stamp is ``stamp_ns``
    (default: ``t_ns``; 0 writes an unstamped message).

    Args:
        path: bag directory to create (must not exist).
        storage: ``"mcap"`` (default) or ``"sqlite3"``.
        compression: None (default) or ``"zstd"``: mcap chunks compressed (standard mcap, read by
            ``ros2 bag``, Foxglove and ``read_experiment``; a cut file loses its last, partial chunk).
        custom_data: string pairs for the ``custom_data`` of metadata.yaml (e.g. ``simulated: "true"``).
    """

    def __init__(
        self,
        path: str | Path,
        storage: str = "mcap",
        *,
        compression: str | None = None,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise ValueError(f"storage: got {storage!r}, expected 'mcap' or 'sqlite3'")
        if compression not in (None, "zstd"):
            raise ValueError(f"compression: got {compression!r}, expected None or 'zstd'")
        self.path = Path(path)
        self.storage = storage
        self._writer = Writer(self.path, version=9, storage_plugin=plugins[storage])
        if compression == "zstd":
            mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.FILE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._connections: dict[str, Any] = {}
        self._store = typestore()
        self._open = False

    # context manager -------------------------------------------------------------------------
    def open(self) -> ContractBagWriter:
        """Create the bag directory and storage file."""
        self._writer.open()
        self._open = True
        return self

    def close(self) -> None:
        """Finish the storage file and write metadata.yaml (idempotent)."""
        if self._open:
            self._writer.close()
            self._open = False

    def __enter__(self) -> ContractBagWriter:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # generic ---------------------------------------------------------------------------------
    def set_custom_data(self, key: str, value: str) -> None:
        """A string pair in metadata.yaml's ``custom_data`` (written on close)."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f"custom_data: got {key!r}: {value!r}, expected strings")
        self._writer.set_custom_data(key, value)

    def connection(self, topic: str, msgtype: str, *, latched: bool = False) -> Any:
        """The bag connection of ``topic`` (created on first use with transient-local QoS if latched)."""
        conn = self._connections.get(topic)
        if conn is None:
            if not self._open:
                raise RuntimeError("ContractBagWriter is not open (use it as a context manager)")
            qos = (LATCHED_QOS,) if latched else ()
            conn = self._writer.add_connection(
                topic, msgtype, typestore=self._store, offered_qos_profiles=qos
            )
            self._connections[topic] = conn
        elif conn.msgtype != msgtype:
            raise ValueError(f"topic {topic}: already has type {conn.msgtype}, got {msgtype}")
        return conn

    def new(self, msgtype: str) -> Any:
        """A zero message of ``msgtype`` from the Jazzy typestore, to fill and ``write``."""
        return new_message(msgtype, self._store)

    def write(self, topic: str, msg: Any, t_ns: int, *, latched: bool = False) -> None:
        """Serialize a rosbags message object and write it at receive time ``t_ns`` [ns]."""
        msgtype = msg.__msgtype__
        conn = self.connection(topic, msgtype, latched=latched)
        self._writer.write(conn, int(t_ns), self._store.serialize_cdr(msg, msgtype))

    def write_raw(self, topic: str, msgtype: str, t_ns: int, data: bytes, *, latched: bool = False) -> None:
        """Write an already serialized (CDR) message, e.g. from an rclpy ``raw=True`` subscription."""
        conn = self.connection(topic, msgtype, latched=latched)
        self._writer.write(conn, int(t_ns), data)

    # contract topics -------------------------------------------------------------------------
    def write_description(self, description: RobotDescription | str, t_ns: int) -> None:
        """``/robot_description`` (std_msgs/String, latched): the YAML of CONTRACT section 3."""
        if isinstance(description, RobotDescription):
            text = yaml.safe_dump({"robot": description.to_dict()}, sort_keys=False)
        else:
            text = str(description)
        msg = cv.fill_string(self.new("std_msgs/msg/String"), text)
        self.write("/robot_description", msg, t_ns, latched=True)

    def write_joint_state(
        self,
        t_ns: int,
        names: Sequence[str],
        position: Any,
        velocity: Any | None = None,
        *,
        topic: str = "/joint_states",
        stamp_ns: int | None = None,
        skip_nan: bool = False,
    ) -> None:
        """``/joint_states`` (or ``/sim/joint_states``): positions (n,), velocities (n,) or None."""
        msg = cv.fill_joint_state(
            self.new("sensor_msgs/msg/JointState"),
            names,
            position,
            velocity,
            t_ns=t_ns if stamp_ns is None else stamp_ns,
            skip_nan=skip_nan,
        )
        self.write(topic, msg, t_ns)

    def write_pressures(
        self, t_ns: int, pressures: Any, variance: float = 0.0, *, stamp_ns: int | None = None
    ) -> None:
        """One ``/bellow<k>/pressure`` message per bellow: gauge pressures (n_bellows,) [Pa]."""
        values = np.asarray(pressures, dtype=np.float64).reshape(-1)
        stamp = t_ns if stamp_ns is None else stamp_ns
        for k, p in enumerate(values, start=1):
            msg = cv.fill_fluid_pressure(
                self.new(FLUID_PRESSURE), float(p), variance, t_ns=stamp, frame_id=cv.bellow_frame(k)
            )
            self.write(cv.bellow_topic(k), msg, t_ns)

    def write_command(self, t_ns: int, pressures: Any) -> None:
        """``/pressure/command`` (Float64MultiArray): set-points (n_bellows,) [Pa]; validated."""
        msg = cv.fill_pressure_command(self.new("std_msgs/msg/Float64MultiArray"), pressures)
        self.write("/pressure/command", msg, t_ns)

    def write_raw_command(self, t_ns: int, values: Sequence[float]) -> None:
        """``/pressure/command`` without validation (to record what a controller really sent)."""
        msg = self.new("std_msgs/msg/Float64MultiArray")
        msg.data = np.asarray(values, dtype=np.float64).reshape(-1)
        self.write("/pressure/command", msg, t_ns)

    def write_tip(
        self, t_ns: int, position: Any, *, stamp_ns: int | None = None, frame_id: str = "soft_base"
    ) -> None:
        """``/tip/position`` (PointStamped): (3,) [m] in ``soft_base``."""
        msg = cv.fill_point_stamped(
            self.new("geometry_msgs/msg/PointStamped"),
            position,
            t_ns=t_ns if stamp_ns is None else stamp_ns,
            frame_id=frame_id,
        )
        self.write("/tip/position", msg, t_ns)

    def write_imu(
        self,
        t_ns: int,
        quat_xyzw: Any | None,
        gyro: Any,
        acc: Any,
        *,
        quat_cov: Any = 0.0,
        gyro_cov: Any = 0.0,
        acc_cov: Any = 0.0,
        topic: str = "/imu/data",
        frame_id: str = "tip",
        stamp_ns: int | None = None,
    ) -> None:
        """``/imu/data`` (Imu): orientation xyzw (or None), gyro (3,) [rad/s], acc (3,) [m/s^2]."""
        msg = cv.fill_imu(
            self.new("sensor_msgs/msg/Imu"),
            quat_xyzw,
            gyro,
            acc,
            quat_cov=quat_cov,
            gyro_cov=gyro_cov,
            acc_cov=acc_cov,
            t_ns=t_ns if stamp_ns is None else stamp_ns,
            frame_id=frame_id,
        )
        self.write(topic, msg, t_ns)

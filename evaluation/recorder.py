"""``tt-record``: a rosbag2 recorder node on ``rosbags`` (MCAP by default, sqlite3 optional).

Raw (still serialized) subscriptions go straight into the bag, with each topic's offered
QoS in the metadata so ``ros2 bag info/play`` and Foxglove Studio open it. Time stamps are
the node clock at reception (sim time when ``use_sim_time`` is true). The subscriptions only queue
what they take; one writer thread writes and compresses it, so a Ctrl-C (Python raises it on the
main thread, where the callbacks run) never lands inside a bag write, and compressing a chunk does not
hold up the next scan. The bag is finalised (everything queued written, metadata.yaml) on shutdown,
Ctrl-C included.
"""

from __future__ import annotations

import collections
import copy
import importlib
import threading
from pathlib import Path
from typing import Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
import zstandard

from tt_common.resources import interface_share
from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.ros.qos import QOS
from tt_common.topics import BY_NAME, DEFAULT_RECORD

_INF = QosTime(sec=2147483647, nsec=4294967295)


def get_message(type_name: str):
    """The message class of ``pkg/msg/Type`` (rosidl_runtime_py is not on PyPI)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def typestore_for(type_names):
    """rosbags' Jazzy typestore, with any of ``type_names`` it lacks (ackermann_msgs) registered
    from the installed package's ``.msg`` definitions, so the bag carries the real schema and hash."""
    store = get_typestore(Stores.ROS2_JAZZY)
    missing = sorted({t.split("/")[0] for t in type_names if t not in store.types})
    types: dict = {}
    for pkg in missing:
        share = interface_share(pkg)
        if share is None:
            raise ParamError(f"message package {pkg!r}: no share/{pkg}/msg definitions found to record it")
        for path in sorted((share / "msg").glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"{pkg}/msg/{path.stem}"))
    store.register(types)
    return store


ZSTD_LEVEL = 1
"""The chunks' zstd level: on the stack's bags (mostly point clouds) level 1 compresses about 1.8x faster
than rosbags' default 3, into chunks under 1 % larger."""

RECORD_DEPTH = 200
"""Messages a subscription of the recorder queues while it is busy (200 scans: 20 s of lidar)."""


def _bag_qos(kind: str) -> Qos:
    return Qos(history=QosHistory.KEEP_LAST, depth=5 if kind == "sensor" else (1 if kind == "latched" else 10),
               reliability=QosReliability.BEST_EFFORT if kind == "sensor" else QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if kind == "latched" else QosDurability.VOLATILE,
               deadline=_INF, lifespan=_INF, liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INF,
               avoid_ros_namespace_conventions=False)


class Recorder(LeanNode):
    def __init__(self, args: Sequence[str] | None = None, **kwargs):
        super().__init__("tt_record", **kwargs)
        out = declare(self, "output", "", "bag directory to create (must not exist)", read_only=True)
        topics = declare(self, "topics", list(DEFAULT_RECORD), "topics to record", read_only=True)
        storage = declare(self, "storage", "mcap", "mcap or sqlite3", read_only=True)
        if not out:
            raise ParamError("parameter 'output': required (the bag directory)")
        if Path(out).exists():
            raise ParamError(f"parameter 'output': {out!r} already exists")
        if storage not in ("mcap", "sqlite3"):
            raise ParamError(f"parameter 'storage': must be mcap or sqlite3, got {storage!r}")
        unknown = [t for t in topics if t not in BY_NAME]
        if unknown:
            raise ParamError(f"parameter 'topics': unknown topic(s) {unknown}; known: {sorted(BY_NAME)}")
        store = typestore_for(BY_NAME[t].type for t in topics)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(Path(out), version=9, storage_plugin=plugin)
        if storage == "mcap":   # zstd-compressed chunks: readable by ros2 bag, Foxglove and the mcap tools
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        if storage == "mcap":
            self.writer.storage.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
        self.counts: dict[str, int] = {}
        self.queue: collections.deque = collections.deque()    # (connection, stamp [ns], data), taken in order
        self.wake = threading.Event()
        self.stopping = False         # set once, by shutdown: no more is taken
        self.error: BaseException | None = None
        for name in topics:
            topic = BY_NAME[name]
            conn = self.writer.add_connection(name, topic.type, typestore=store,
                                              offered_qos_profiles=[_bag_qos(topic.qos)])
            msg_type = get_message(topic.type)
            self.counts[name] = 0
            # the topic's QoS (a reliable reader would not match a best-effort sensor), with a deep queue:
            # a recorder that falls behind on a busy machine (compressing chunks) must not drop a scan
            qos = copy.copy(QOS[topic.qos])
            qos.depth = max(qos.depth, RECORD_DEPTH)
            self.create_subscription(msg_type, name, self._taker_for(conn), qos, raw=True)
        self.thread = threading.Thread(target=self._write_queued, name="bag_writer", daemon=True)
        self.thread.start()
        self.get_logger().info(f"recording {len(topics)} topics to {out} ({storage})")

    def _taker_for(self, conn):
        def take(data: bytes) -> None:
            if not self.stopping and self.error is None:
                self.queue.append((conn, self.get_clock().now().nanoseconds, data))   # one atomic append
                self.wake.set()
        return take

    def _drain(self) -> None:
        while self.queue:
            conn, t, data = self.queue.popleft()
            self.writer.write(conn, t, data)
            self.counts[conn.topic] += 1

    def _write_queued(self) -> None:
        try:
            stop = False
            while not stop:
                self.wake.wait()
                self.wake.clear()
                stop = self.stopping      # read before the drain: what was queued before the stop is written
                self._drain()
        except Exception as exc:    # disk full, ...: logged, nothing more is recorded
            self.error = exc
            self.get_logger().error(f"bag writer stopped: {type(exc).__name__}: {exc}")

    def shutdown(self) -> None:
        if self.stopping:
            return
        self.stopping = True
        self.wake.set()
        self.thread.join()
        if self.error is None:
            self._drain()           # a message taken while the stop was being set
        self.writer.close()
        total = sum(self.counts.values())
        self.get_logger().info(f"bag closed: {total} messages")


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("tt-record", lambda args: Recorder(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())

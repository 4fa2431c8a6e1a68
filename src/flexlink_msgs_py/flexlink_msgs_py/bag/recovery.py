"""Recover what a killed recorder wrote (pure: no ROS import).

A rosbag2 whose MCAP file lacks its footer and whose ``metadata.yaml`` was never written
(the recorder got SIGKILL, or the machine lost power): the file is read as a stream up to
its last complete record, and every message in a chunk that reached the disk is
rewritten, byte for byte with its log time, into a new, complete bag. The chunk that was
still in memory is lost, and so is the experiment description (``custom_data`` lived in
``metadata.yaml``). ``scripts/recover_bag.py`` is the command line.
"""

from __future__ import annotations

from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py.errors import InputError

__all__ = ["RecoveryError", "recover"]


class RecoveryError(InputError):
    """The directory holds no MCAP file, or nothing in it can be read."""


def recover(broken: Path, out: Path) -> tuple[dict[str, int], bool]:
    """Rewrite every readable message of ``broken``'s MCAP file into the new bag ``out``.

    Returns:
        messages per topic, and whether the file ended in a cut record (a killed writer).

    Raises:
        RecoveryError: no MCAP file, ``out`` exists, or no complete message.
    """
    files = sorted(broken.glob("*.mcap")) if broken.is_dir() else []
    if not files:
        raise RecoveryError(
            f"{broken}: no .mcap file (a sqlite3 bag needs no recovery: its journal is atomic)"
        )
    if out.exists():
        raise RecoveryError(f"{out} exists already; give a new directory")
    typestore = get_typestore(Stores.ROS2_KILTED)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    counts: dict[str, int] = {}
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {}
    truncated = False
    try:
        for file in files:
            with file.open("rb") as stream:
                try:
                    for record in StreamReader(stream, skip_magic=False).records:
                        if isinstance(record, Schema):
                            schemas[record.id] = record.name
                        elif isinstance(record, Channel):
                            channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                        elif isinstance(record, Message) and record.channel_id in channels:
                            topic, msgtype = channels[record.channel_id]
                            if topic not in connections:
                                connections[topic] = writer.add_connection(
                                    topic, msgtype, typestore=typestore
                                )
                            writer.write(connections[topic], record.log_time, record.data)
                            counts[topic] = counts.get(topic, 0) + 1
                except (McapError, EOFError, ValueError):
                    truncated = True  # the end of what reached the disk
    finally:
        writer.close()
    if not counts:
        raise RecoveryError(f"{broken}: no complete message could be read")
    return counts, truncated

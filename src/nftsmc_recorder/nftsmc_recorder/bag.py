"""rosbag2 bags (MCAP storage, metadata version 9): written crash-safe, read back, rebuilt.

No rclpy here: the format side of recording, testable without ROS.

Writing goes through ``rosbags``: its Writer makes the Jazzy ``metadata.yaml``
and the MCAP summary.  rosbags' MCAP storage keeps the open chunk (up to 1 MiB)
in memory and writes the summary only at close, so a writer killed before its
first chunk closed leaves an MCAP file with a header only.  Here the chunk is
closed, and the file fsynced, at every :meth:`BagWriter.flush` (the recorder
flushes every 0.25 s): what was flushed survives SIGKILL and a power cut as
complete MCAP records.  Every chunk carries the CRC-32 of its records and, once closed,
the file its data-section and summary CRCs, as rosbag2's own MCAP writer writes them
(rosbags writes 0, which tells a reader nothing): a flipped bit is refused by a reader that
checks them.  :func:`reindex` reads those records with the independent ``mcap`` reader,
checking the CRCs, and writes the bag anew with its summary and ``metadata.yaml``, the job
``ros2 bag reindex`` does for a bag whose recorder died.
"""
from __future__ import annotations

import os
import shutil
import struct
import zlib
from io import BytesIO
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import (Channel as McapChannel, DataEnd, Message as McapMessage,
                          Schema as McapSchema)
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
from rosbags.typesys import Stores, get_typestore

__all__ = ['BagError', 'BagWriter', 'open_bag', 'reindex', 'default_bag_name', 'TYPESTORE',
           'REINDEX_HINT']

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
REINDEX_HINT = 'rebuild it with: nftsmc reindex {path}'


class BagError(Exception):
    """A bag that cannot be written or read; the message is one line for the user."""


def default_bag_name(now):
    """``rosbag2_YYYY_MM_DD-HH_MM_SS``, the folder name ``ros2 bag record`` picks."""
    return now.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class _FlushingMcapStorage(McapWriter):
    """rosbags' MCAP storage with rosbag2's file name (``<bag>_0.mcap``), rosbag2's
    channel metadata (``offered_qos_profiles`` and ``topic_type_hash``) and ``flush``."""

    def __init__(self, path, compression):
        super().__init__(path, compression)
        first = path / f'{path.name}_0.mcap'
        os.rename(self.path, first)                 # the open file stays valid
        self.path = first
        _fsync_directory(path)

    def add_connection(self, connection, offered_qos_profiles):
        metadata = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles),
                           ('topic_type_hash', connection.digest)):
            write_string(metadata, key)
            write_string(metadata, value)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def flush(self):
        """Close the open chunk if it holds messages, and make the file durable."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()
        os.fsync(self.bio.fileno())

    def close_chunk(self):
        """rosbags' chunk, with the CRC-32 of its uncompressed records written in."""
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + _CHUNK_CRC_AT)
        self.bio.write(struct.pack('<I', crc))
        self.bio.seek(end)

    def close(self, version, metadata):
        """rosbags' summary and footer, then the data-section and summary CRCs."""
        super().close(version, metadata)
        _write_file_crcs(self.path)


# MCAP records (https://mcap.dev/spec): opcode (1 byte), length (8), fields.  The chunk's
# uncompressed_crc follows its start and end times and uncompressed size; the data end's
# one field is the data section's CRC; the footer is summary_start, summary_offset_start,
# summary_crc, and the file ends with the 8-byte magic.
_CHUNK_CRC_AT = 1 + 8 + 3 * 8
_DATA_END = 0x0F
_DATA_END_SIZE = 1 + 8 + 4
_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4
_MAGIC_SIZE = 8


def _write_file_crcs(path):
    """Write the data-section CRC (every byte before the data end record) and the summary
    CRC (from the summary's start through the footer's summary_offset_start) of the closed
    MCAP file ``path``, which has a summary."""
    with open(path, 'r+b') as stream:
        footer = stream.seek(-(_MAGIC_SIZE + _FOOTER_SIZE), os.SEEK_END)
        summary_start, = struct.unpack('<Q', stream.read(_FOOTER_SIZE)[9:17])
        data_end = summary_start - _DATA_END_SIZE
        stream.seek(0)
        crc, left = 0, data_end
        while left:                            # the data section, a MiB at a time
            block = stream.read(min(left, 1 << 20))
            if not block:
                raise BagError(f'{path}: shorter than its footer says')
            crc, left = zlib.crc32(block, crc), left - len(block)
        if stream.read(1) != bytes([_DATA_END]):
            raise BagError(f'{path}: no data end record before the summary')
        stream.seek(data_end + 9)
        stream.write(struct.pack('<I', crc))
        stream.seek(summary_start)
        summary = stream.read(footer + 1 + 8 + 16 - summary_start)
        stream.write(struct.pack('<I', zlib.crc32(summary)))


class _Rosbag2Writer(Writer):
    STORAGE_PLUGINS = {StoragePlugin.MCAP: _FlushingMcapStorage}


class BagWriter:
    """One bag being recorded: topics added as they appear, messages as serialized CDR.

    Not thread-safe: the recorder's writer thread owns it.
    """

    def __init__(self, path):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already; a recording never overwrites')
        self._writer = _Rosbag2Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except OSError as exc:
            raise BagError(f'cannot create bag {self.path}: {exc.strerror}') from None
        self.storage_path = self._writer.storage.path
        _fsync_directory(self.path.parent)          # the bag folder itself survives a cut
        self.connections = {}

    def add_topic(self, topic, msgtype, offered_qos=(), type_hash=None, msgdef=None):
        """Register ``topic``: ``offered_qos`` are the rosbags Qos of its publishers,
        ``type_hash`` their RIHS01 hash and ``msgdef`` the ros2msg definition (both
        from rosbags' Jazzy type store when not given)."""
        if msgdef is None:
            msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
        self.connections[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=type_hash or TYPESTORE.hash_rihs01(msgtype),
            offered_qos_profiles=list(offered_qos))
        return self.connections[topic]

    def write(self, topic, log_time_ns, data):
        self._writer.write(self.connections[topic], int(log_time_ns), data)

    def flush(self):
        self._writer.storage.flush()

    def close(self, custom_data=None):
        """Write the summary and metadata.yaml: the bag is complete."""
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, str(value))
        self._writer.close()
        for path in (self.storage_path, self.path / 'metadata.yaml'):
            _fsync_file(path)
        _fsync_directory(self.path)


def _fsync_file(path):
    with open(path, 'rb') as stream:
        os.fsync(stream.fileno())


def _fsync_directory(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _storage_files(path):
    return sorted(path.glob('*.mcap'))


def _check_folder(path):
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not path.is_dir():
        raise BagError(f'{path} is not a bag: a rosbag2 bag is a folder with metadata.yaml')
    return path


def open_bag(path):
    """An open rosbags Reader of the bag folder ``path``, or a one-line BagError."""
    path = _check_folder(path)
    if not (path / 'metadata.yaml').is_file():
        if _storage_files(path):
            raise BagError(f'{path} has no metadata.yaml: the recording did not end cleanly; '
                           + REINDEX_HINT.format(path=path))
        raise BagError(f'{path} is not a bag: no metadata.yaml and no .mcap file')
    reader = Reader(path)
    try:
        reader.open()
    except (ReaderError, OSError, ValueError, KeyError) as exc:
        raise BagError(f'{path} cannot be read ({_first_line(exc)}); '
                       + REINDEX_HINT.format(path=path)) from None
    return reader


def _first_line(exc):
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def reindex(path):
    """Rebuild the bag at ``path`` from its MCAP records; return what was kept.

    Reads the storage file record by record up to the first incomplete or damaged
    one (a killed writer's unfinished chunk), writes a new complete file with the
    same channels, schemas, QoS, type hashes and messages, then replaces the old
    file and writes metadata.yaml.  A damaged original is kept beside it as
    ``<file>.damaged``.  Returns {'messages': n, 'topics': {topic: n}, 'damaged': bool}.
    """
    path = _check_folder(path)
    files = _storage_files(path)
    if not files:
        raise BagError(f'{path} has no .mcap storage file to rebuild from')
    if len(files) > 1:
        raise BagError(f'{path} has {len(files)} .mcap files; reindex rebuilds one-file bags')
    source = files[0]
    work = path.parent / f'.{path.name}.reindex'
    try:
        shutil.rmtree(work, ignore_errors=True)    # holds only copies: the source stays put
        work.mkdir()
        rebuilt = BagWriter(work / path.name)
        kept, damaged = _copy_records(source, rebuilt)
        rebuilt.close({'nftsmc.reindexed_from': source.name})   # fsynced
        new_file = rebuilt.storage_path
        if damaged:
            os.replace(source, source.with_name(source.name + '.damaged'))
        os.replace(new_file, path / new_file.name)   # atomic over a same-named source
        if not damaged and source.name != new_file.name:
            source.unlink()
        os.replace(work / path.name / 'metadata.yaml', path / 'metadata.yaml')
        _fsync_directory(path)
    except OSError as exc:
        raise BagError(f'cannot rebuild {path}: {exc.strerror or exc}') from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {'messages': sum(kept.values()), 'topics': kept, 'damaged': damaged}


def _copy_records(source, writer):
    """Copy schemas, channels and messages of ``source`` into ``writer`` until a record
    is incomplete; returns ({topic: count}, whether the file ended damaged)."""
    schemas, topics, kept = {}, {}, {}
    damaged = False
    with open(source, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, validate_crcs=True).records:
                if isinstance(record, DataEnd):
                    break                     # the summary after it repeats what we have
                if isinstance(record, McapSchema):
                    schemas[record.id] = record
                elif isinstance(record, McapChannel) and record.id not in topics:
                    schema = schemas[record.schema_id]
                    try:
                        qos = parse_qos(record.metadata.get('offered_qos_profiles', ''))
                    except ReaderError:
                        qos = []                  # unreadable profiles: keep the messages
                    writer.add_topic(record.topic, schema.name, qos,
                                     record.metadata.get('topic_type_hash') or None,
                                     schema.data.decode())
                    topics[record.id] = record.topic
                    kept[record.topic] = 0
                elif isinstance(record, McapMessage):
                    topic = topics[record.channel_id]
                    writer.write(topic, record.log_time, record.data)
                    kept[topic] += 1
        except (McapError, EOFError, ValueError, KeyError):
            damaged = True       # an incomplete, unreadable or corrupt record: the end of
            #                      what is kept
    return kept, damaged

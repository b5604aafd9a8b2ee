"""Logs: MCAP files of JSON messages with a JSON Schema per channel (docs/logs.md).

The one writer (`LogWriter`) and the one reader (`LogReader`) of the format. A frame is the set of
messages logged at one log time (the run's `t`, in integer nanoseconds); `LogWriter.finish` adds a
metadata record `cmdash.frames` with every frame's log time, so a reader finds frame k's messages
through the MCAP summary's chunk index (`iter_messages(start_time, end_time)`) without reading the
rest of the file.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from pathlib import Path

from ..errors import DataError

PROFILE = "cmdash"
LIBRARY = "cmdash-tools"
FRAMES_METADATA = "cmdash.frames"
LOG_METADATA = "cmdash.log"
LOG_FORMAT = "cmdash-log/1"
# Chunks of about this many bytes: a step reads and decompresses one or two of them (~10 frames of
# two 208x160 PNGs each), small enough for a step well under 100 ms, big enough to compress well.
CHUNK_SIZE = 256 * 1024


def seconds_to_ns(t: float) -> int:
    """A time in seconds to MCAP's integer nanoseconds (rounded to the nearest)."""
    return int(round(float(t) * 1e9))


def _compression():
    from mcap.writer import CompressionType

    try:
        import zstandard  # noqa: F401

        return CompressionType.ZSTD
    except ImportError:
        try:
            import lz4  # noqa: F401

            return CompressionType.LZ4
        except ImportError:
            return CompressionType.NONE


class LogWriter:
    """Writes one MCAP log to an open binary stream (the caller makes the file atomic).

    w = LogWriter(stream, meta={...}); w.channel(topic, schema_name, schema); w.frame(t_ns, {topic: msg}); w.finish()
    """

    def __init__(self, stream, meta: dict | None = None):
        from mcap.writer import Writer

        self._w = Writer(stream, chunk_size=CHUNK_SIZE, compression=_compression())
        self._w.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._times: list[int] = []
        self._seq = 0
        self.meta = {"format": LOG_FORMAT, **(meta or {})}

    def channel(self, topic: str, schema_name: str, schema: dict) -> None:
        """Declare a topic (once) with its JSON Schema."""
        if topic in self._channels:
            return
        if schema_name not in self._schemas:
            self._schemas[schema_name] = self._w.register_schema(
                name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode())
        self._channels[topic] = self._w.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schemas[schema_name])

    def frame(self, t_ns: int, messages: dict[str, dict]) -> None:
        """Write one frame's messages (topic -> JSON-able dict, or its bytes from `encode`) at log time
        t_ns (strictly increasing)."""
        if self._times and t_ns <= self._times[-1]:
            raise ValueError(f"frame log time {t_ns} ns is not after the previous one ({self._times[-1]} ns)")
        self._times.append(int(t_ns))
        for topic, msg in messages.items():
            self._w.add_message(channel_id=self._channels[topic], log_time=t_ns, publish_time=t_ns,
                                sequence=self._seq, data=msg if isinstance(msg, bytes) else encode(msg))
            self._seq += 1

    def finish(self) -> None:
        self._w.add_metadata(FRAMES_METADATA, {"log_time_ns": json.dumps(self._times)})
        self._w.add_metadata(LOG_METADATA, {"json": json.dumps(self.meta)})
        self._w.finish()


def _plain(o):
    """orjson's fallback: what it does not serialize natively (a non-contiguous array, a NumPy scalar)."""
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON serializable")


def encode(msg: dict) -> bytes:
    """A message's bytes on the wire and in the file: compact JSON (UTF-8), by orjson (13x faster
    than the standard library's on these messages; the same JSON values). Tuples, NumPy arrays and
    scalars are taken as lists and numbers. A NaN or infinite number, which no stage writes, would be
    written as null (orjson's rule), so the file stays valid JSON."""
    import orjson

    return orjson.dumps(msg, default=_plain, option=orjson.OPT_SERIALIZE_NUMPY)


class LogReader:
    """Random access to a log's frames through the MCAP summary (chunk index) and the frame index.

    Opening reads the summary and the two metadata records; `frame(k)` reads only the chunks that
    overlap frame k's log time. Thread-safe (one lock around the file), with a small cache of
    recently read frames.
    """

    def __init__(self, path: str | Path, cache_frames: int = 64):
        from mcap.exceptions import McapError
        from mcap.reader import make_reader

        self.path = Path(path)
        if not self.path.is_file():
            raise DataError(self.path, "no such log file" if not self.path.exists() else "is a folder, expected a .mcap log")
        self._f = open(self.path, "rb")
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, dict] = OrderedDict()
        self._cache_frames = cache_frames
        try:
            self._r = make_reader(self._f)
            summary = self._r.get_summary()
            if summary is None:
                raise DataError(self.path, "has no MCAP summary (an unfinished log?)")
            meta = {m.name: m.metadata for m in self._r.iter_metadata()}
        except (McapError, ValueError, EOFError, OSError) as e:
            self._f.close()
            raise DataError(self.path, f"not a readable MCAP log ({e})") from None
        if FRAMES_METADATA not in meta or LOG_METADATA not in meta:
            self._f.close()
            raise DataError(self.path, f"is an MCAP file but not a cmdash log (no {FRAMES_METADATA} metadata)")
        try:
            self.times: list[int] = json.loads(meta[FRAMES_METADATA]["log_time_ns"])
            self.meta: dict = json.loads(meta[LOG_METADATA]["json"])
        except (KeyError, json.JSONDecodeError):
            self._f.close()
            raise DataError(self.path, f"{FRAMES_METADATA} metadata is damaged") from None
        self.topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        self.schemas = {summary.schemas[c.schema_id].name: json.loads(summary.schemas[c.schema_id].data)
                        for c in summary.channels.values()}
        self.message_counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
        self.channel_topics = {cid: c.topic for cid, c in summary.channels.items()}

    def __len__(self) -> int:
        return len(self.times)

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()

    def frame(self, k: int) -> dict[str, dict]:
        """Frame k's messages, topic -> decoded JSON (k from 0)."""
        if not 0 <= k < len(self.times):
            raise IndexError(f"frame {k} outside 0..{len(self.times) - 1}")
        with self._lock:
            if k in self._cache:
                self._cache.move_to_end(k)
                return self._cache[k]
            t = self.times[k]
            out = {}
            for _, channel, message in self._r.iter_messages(starting_at=t, ending_before=t + 1, log_time_order=False):
                out[channel.topic] = json.loads(message.data)
            self._cache[k] = out
            while len(self._cache) > self._cache_frames:
                self._cache.popitem(last=False)
            return out

    def frame_at(self, t_ns: int) -> int:
        """The index of the last frame logged at or before t_ns (0 before the first)."""
        import bisect

        return max(0, bisect.bisect_right(self.times, int(t_ns)) - 1)

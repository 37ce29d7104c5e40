"""The run log: every cycle's observation and command in an MCAP file, read back and replayed.

MCAP run logs with JSON-encoded channels, readable by any MCAP tool (e.g. Foxglove).

Channels: ``/controller/start`` (one message: the parameters and the initial state),
``/controller/observation`` and ``/controller/command`` (one per cycle, in step order),
``/loop/cycle`` (what the loop sent and its timing). Besides them, the standard channels of
:mod:`controller.scene` (joint states, the hand's frames, fingertip forces as arrows, the
object in simulation, the grasp and the per-finger forces as plottable numbers) at
:data:`controller.scene.SCENE_RATE_HZ`, and the hand's URDF as an attachment and a
``/robot_description`` message when the writer is given it: Foxglove draws the hand from
them. Every record sits in a CRC-checked chunk, so damage is detected rather than read as a
wrong value.
Non-finite numbers are written as ``null`` (NaN) and ``"inf"``/``"-inf"`` so the JSON
stays standard; finite floats round-trip exactly, which makes :func:`replay` exact.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import StreamReader
from pydantic_core import to_json
from zstandard import ZstdError

from controller.law import (
    Command,
    ControllerState,
    GraspType,
    Hold,
    Mode,
    Observation,
    Request,
    step,
)
from controller.params import ControllerParams
from controller.scene import ROBOT_DESCRIPTION, SCHEMAS, robot_description, schema_bytes

FloatArray = np.ndarray[Any, np.dtype[np.float64]]

START = "/controller/start"
OBSERVATION = "/controller/observation"
COMMAND = "/controller/command"
CYCLE = "/loop/cycle"
_CYCLE_TOPICS = (OBSERVATION, COMMAND, CYCLE)


class RunLogError(ValueError):
    """A run log is incomplete or not one of ours."""


def _enc(x: float) -> float | str | None:
    if math.isfinite(x):
        return x
    return None if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _dec(x: float | str | None) -> float:
    return math.nan if x is None else float(x)


def _enc_array(a: FloatArray) -> Any:
    if np.isfinite(a).all():
        return a.tolist()
    data = a.astype(object)  # Python floats, with the non-finite ones replaced below
    data[np.isnan(a)] = None
    data[a == math.inf] = "inf"
    data[a == -math.inf] = "-inf"
    return data.tolist()


def _dec_array(data: Any) -> FloatArray:
    try:  # numpy reads null as NaN and "inf", "-inf" as the infinities, as _dec does
        return np.array(data, dtype=np.float64)
    except (ValueError, TypeError):
        pass

    def walk(x: Any) -> Any:
        return [walk(v) for v in x] if isinstance(x, list) else _dec(x)
    return np.array(walk(data), dtype=np.float64)


_INFINITIES = (math.inf, -math.inf)


def _json(data: Any) -> bytes:
    """``data`` as compact JSON, NaN as null; call it only when ``data`` holds no infinity
    (``_enc`` writes those as strings). pydantic-core's serializer: a float's shortest
    digits, as ``json`` writes them, for a tenth of the cost (the exponent may be written
    otherwise, e.g. 0.00001 for 1e-05; every float still reads back to the same bits)."""
    return to_json(data, inf_nan_mode="null")


def _array_json(a: FloatArray) -> bytes:
    """An array's JSON: nested lists of its values, NaN null, infinities as strings."""
    flat = a.ravel().tolist()
    if math.inf in flat or -math.inf in flat:
        return _json(_enc_array(a))
    return _json(flat if a.ndim == 1 else a.tolist())


def _state_json(s: ControllerState) -> dict[str, Any]:
    return {"mode": s.mode.value, "grasp_type": s.grasp_type.value,
            "grasp_size_m": _enc(s.grasp_size_m), "normal_hat_n": _enc(s.normal_hat_n),
            "tangential_hat_n": _enc(s.tangential_hat_n), "support_count": s.support_count,
            "carried_count": s.carried_count}


def _state_from(d: dict[str, Any]) -> ControllerState:
    return ControllerState(Mode(d["mode"]), GraspType(d["grasp_type"]), _dec(d["grasp_size_m"]),
                           _dec(d["normal_hat_n"]), _dec(d["tangential_hat_n"]),
                           int(d["support_count"]), int(d["carried_count"]))


class _ArrayText:
    """One field's JSON, rendered again only when the array's bits change: pad frames and
    the arm's orientation change far less often than every cycle."""

    def __init__(self) -> None:
        self._key: tuple[np.dtype[Any], tuple[int, ...], bytes] | None = None
        self._text = b""

    def __call__(self, a: FloatArray) -> bytes:
        key = (a.dtype, a.shape, a.tobytes())
        if key != self._key:
            self._key, self._text = key, _array_json(a)
        return self._text


def _obs_from(d: dict[str, Any]) -> Observation:
    return Observation(_dec_array(d["normal_n"]), _dec_array(d["tangential_n"]),
                       _dec_array(d["pad_rotations"]), _dec_array(d["hand_orientation"]),
                       _dec(d["dt_s"]), Request(d["request"]),
                       None if d["grasp_type"] is None else GraspType(d["grasp_type"]))


_COMMAND_FLOATS = ("grasp_size_m", "normal_hat_n", "tangential_hat_n", "f_min_n", "f_max_n",
                   "angle_to_gravity_rad")
_OBSERVATION_FIELDS = ("normal_n", "tangential_n", "pad_rotations", "hand_orientation", "dt_s")


def _cmd_json(c: Command) -> dict[str, Any]:
    out: dict[str, Any] = {name: _enc(getattr(c, name)) for name in _COMMAND_FLOATS}
    out |= {"grasp_type": c.grasp_type.value, "mode": c.mode.value,
            "hold": None if c.hold is None else c.hold.value,
            "net_force_world_n": [_enc(v) for v in c.net_force_world_n],
            "support_count": c.support_count, "support_armed": c.support_armed}
    return out


def _cmd_bytes(c: Command) -> bytes:
    """The command's JSON object, ``_cmd_json(c)``, built directly when no value is infinite."""
    net = c.net_force_world_n
    values = (c.grasp_size_m, c.normal_hat_n, c.tangential_hat_n, c.f_min_n, c.f_max_n,
              c.angle_to_gravity_rad, *net)
    if math.inf in values or -math.inf in values:
        return _json(_cmd_json(c))
    return _json({"grasp_size_m": c.grasp_size_m, "normal_hat_n": c.normal_hat_n,
                  "tangential_hat_n": c.tangential_hat_n, "f_min_n": c.f_min_n,
                  "f_max_n": c.f_max_n, "angle_to_gravity_rad": c.angle_to_gravity_rad,
                  "grasp_type": c.grasp_type.value, "mode": c.mode.value,
                  "hold": None if c.hold is None else c.hold.value, "net_force_world_n": net,
                  "support_count": c.support_count, "support_armed": c.support_armed})


def _cmd_from(d: dict[str, Any]) -> Command:
    x, y, z = (_dec(v) for v in d["net_force_world_n"])
    floats = {name: _dec(d[name]) for name in _COMMAND_FLOATS}
    return Command(grasp_type=GraspType(d["grasp_type"]), mode=Mode(d["mode"]),
                   hold=None if d["hold"] is None else Hold(d["hold"]),
                   net_force_world_n=(x, y, z), support_count=int(d["support_count"]),
                   support_armed=bool(d["support_armed"]),
                   **floats)


_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, two times
_MESSAGE_FIELDS = _MESSAGE.size - 9  # what a message record holds besides its data
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries' length


#: zstd level of the run log's chunks: the fastest; a log's repetitive JSON compresses about
#: as well at it as at the default 3 (mcap.writer.Writer's).
RUN_LOG_ZSTD_LEVEL = 1


class _McapFile:
    """An MCAP writer whose files are ``mcap.writer.Writer``'s, byte for byte, with its
    defaults (zstd chunks of ``chunk_size`` bytes, every index, the statistics, the summary
    offsets, CRCs, attachments between chunks) when ``zstd_level`` is theirs, 3: every record
    is written by ``mcap.records`` itself except the messages, which are packed here with one
    ``struct`` call (``Writer.add_message`` takes ten times as long, most of a cycle's log)."""

    def __init__(self, stream: BinaryIO, chunk_size: int, profile: str, library: str,
                 zstd_level: int = 3) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._chunk = bytearray()  # the open chunk's records, uncompressed
        #: Messages of the open chunk not yet packed into it: (channel, time, data, sequence).
        self._queued: list[tuple[int, int, bytes, int]] = []
        self._size = 0  # the open chunk's size with its queued messages packed, bytes
        self._chunk_messages = 0
        self._chunk_start = self._chunk_end = 0  # its message times
        self._indexes: dict[int, list[int]] = {}  # its messages' (time, offset) by channel
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._counts: dict[int, int] = {}  # messages by channel
        self._messages = self._chunks = self._start = self._end = 0
        # One compressor for every chunk: zstandard.compress's bytes at the same level,
        # without setting up a context each time.
        self._compress = zstandard.ZstdCompressor(level=zstd_level).compress
        stream.write(_MCAP_MAGIC)
        stream.write(_records(Header(profile, library)))

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._pack_queued()  # the records in the order they came
        self._chunk += _records(schema)
        self._size = len(self._chunk)
        return int(schema.id)

    def channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, metadata={}, schema_id=schema_id)
        self._channels.append(channel)
        self._pack_queued()
        self._chunk += _records(channel)
        self._size = len(self._chunk)
        return int(channel.id)

    def attachment(self, time: int, name: str, media_type: str, data: bytes) -> None:
        """A file inside the log (created and logged at ``time``, ns), e.g. the hand's URDF."""
        record = _records(Attachment(create_time=time, log_time=time, name=name,
                                     media_type=media_type, data=data))
        self._attachment_indexes.append(AttachmentIndex(
            offset=self._stream.tell(), length=len(record), log_time=time, create_time=time,
            data_size=len(data), name=name, media_type=media_type))
        self._stream.write(record)

    def message(self, channel: int, time: int, data: bytes, sequence: int) -> None:
        """One message, logged and published at ``time`` (ns). Only queued here: the
        open chunk's messages are packed and indexed together (:meth:`_pack_queued`) when
        it closes, at the same place in the file."""
        self._queued.append((channel, time, data, sequence))
        self._size += _MESSAGE.size + len(data)
        if self._size > self._chunk_size:
            self._close_chunk()

    def _pack_queued(self) -> None:
        """The queued messages into the open chunk, in order, with their index entries,
        times and counts."""
        queued = self._queued
        if not queued:
            return
        times = [m[1] for m in queued]
        low, high = min(times), max(times)
        if not self._messages or low < self._start:
            self._start = low
        if high > self._end:
            self._end = high
        if not self._chunk_messages or low < self._chunk_start:
            self._chunk_start = low
        if high > self._chunk_end:
            self._chunk_end = high
        self._messages += len(queued)
        self._chunk_messages += len(queued)
        indexes, counts = self._indexes, self._counts
        pack, opcode, fields = _MESSAGE.pack, int(Opcode.MESSAGE), _MESSAGE_FIELDS
        records: list[bytes] = []
        offset = len(self._chunk)
        for channel, time, data, sequence in queued:
            counts[channel] = counts.get(channel, 0) + 1
            index = indexes.get(channel)
            if index is None:
                index = indexes[channel] = []
            index += (time, offset)
            records += (pack(opcode, fields + len(data), channel, sequence, time, time), data)
            offset += _MESSAGE.size + len(data)
        self._chunk += b"".join(records)  # one append (growing it by each record copies it)
        queued.clear()

    def _close_chunk(self) -> None:
        self._pack_queued()
        if not self._chunk_messages:
            return
        self._chunks += 1
        data = bytes(self._chunk)
        compressed = self._compress(data)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=self._chunk_start,
                      message_end_time=self._chunk_end, uncompressed_crc=zlib.crc32(data),
                      uncompressed_size=len(data))
        start = self._stream.tell()
        record = _records(chunk)
        self._stream.write(record)
        at = start + len(record)
        offsets, indexes = {}, bytearray()
        for channel, entries in self._indexes.items():  # (time, offset) pairs, flat
            offsets[channel] = at + len(indexes)
            size = 8 * len(entries)
            indexes += _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + size, channel, size)
            indexes += struct.pack(f"<{len(entries)}Q", *entries)
        index_records = bytes(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=start, chunk_length=len(record), message_index_offsets=offsets,
            message_index_length=len(index_records), compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._stream.write(index_records)
        self._chunk = bytearray()
        self._size = 0
        self._chunk_messages = self._chunk_start = self._chunk_end = 0
        self._indexes = {}

    def finish(self) -> None:
        """The last chunk, the data end and the summary with its offsets, the footer."""
        self._close_chunk()
        stream = self._stream
        stream.write(_records(DataEnd(data_section_crc=0)))
        summary_start = stream.tell()
        summary = RecordBuilder()
        groups = []
        statistics = Statistics(
            attachment_count=len(self._attachment_indexes), channel_count=len(self._channels),
            channel_message_counts=self._counts, chunk_count=self._chunks,
            message_count=self._messages, message_end_time=self._end,
            message_start_time=self._start, metadata_count=0, schema_count=len(self._schemas))
        for opcode, records in ((Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
                                (Opcode.STATISTICS, [statistics]),
                                (Opcode.CHUNK_INDEX, self._chunk_indexes),
                                (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
                                (Opcode.METADATA_INDEX, [])):
            group_start = summary.count
            for record in records:
                record.write(summary)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start
                                        + group_start, group_length=summary.count - group_start))
        offsets_start = summary_start + summary.count
        for group in groups:
            group.write(summary)
        data = summary.end()  # type: ignore[no-untyped-call]
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                     offsets_start), zlib.crc32(data))
        stream.write(data)
        stream.write(_records(Footer(summary_start=summary_start,
                                     summary_offset_start=offsets_start, summary_crc=crc)))
        stream.write(_MCAP_MAGIC)


def _stamp(time_s: float) -> int:
    """A record's time, ns (never before 0)."""
    return max(0, round(time_s * 1e9))


def _records(*records: Any) -> bytes:
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return bytes(builder.end())  # type: ignore[no-untyped-call]


class RunLogWriter:
    """Writes one run: open it, :meth:`write` every cycle, close it (a context manager)."""

    def __init__(self, path: str | Path, params: ControllerParams,
                 initial_state: ControllerState, *, start_time_s: float = 0.0,
                 chunk_bytes: int = 64 * 1024, urdf: str | None = None,
                 urdf_name: str = "rh8d.urdf") -> None:
        """Start a log; ``chunk_bytes`` bounds what a crash can lose (about a second);
        ``urdf``, the hand's URDF text, is attached as ``urdf_name``."""
        self._file: BinaryIO = Path(path).open("wb")  # noqa: SIM115 (closed by close())
        self._writer = _McapFile(self._file, chunk_bytes, "", "rh8d-sdk controller.runlog",
                                 RUN_LOG_ZSTD_LEVEL)
        schema = self._writer.schema("", "", b"")  # schemaless JSON
        self._channels = {topic: self._writer.channel(topic, "json", schema)
                          for topic in (START, OBSERVATION, COMMAND, CYCLE)}
        for topic, (name, _) in SCHEMAS.items():
            standard = self._writer.schema(name, "jsonschema", schema_bytes(topic))
            self._channels[topic] = self._writer.channel(topic, "json", standard)
        self._sequence = 0
        self._pads, self._hand = _ArrayText(), _ArrayText()  # fresh forces every cycle
        self._add(START, start_time_s, _ENCODER.encode(
            {"params": params.model_dump(mode="json"),
             "state": _state_json(initial_state)}).encode())
        if urdf is not None:
            self.attach_urdf(start_time_s, urdf, urdf_name)

    def attach_urdf(self, time_s: float, urdf: str, name: str = "rh8d.urdf") -> None:
        """The hand's URDF as an attachment and as a ``/robot_description`` message."""
        self._writer.attachment(_stamp(time_s), name, "application/xml", urdf.encode())
        self._add(ROBOT_DESCRIPTION, time_s, robot_description(urdf))

    def write_scene(self, time_s: float, messages: Sequence[tuple[str, bytes]]) -> None:
        """Messages of the standard channels (:meth:`controller.scene.SceneEncoder.messages`)."""
        stamp, message, channels = _stamp(time_s), self._writer.message, self._channels
        for topic, data in messages:
            message(channels[topic], stamp, data, self._sequence)

    def _add(self, topic: str, time_s: float, data: bytes) -> None:
        self._writer.message(self._channels[topic], _stamp(time_s), data, self._sequence)

    def _obs_bytes(self, o: Observation) -> bytes:
        """The observation's JSON object, arrays from cache."""
        rest = _json({"dt_s": _enc(o.dt_s), "request": o.request.value,
                      "grasp_type": None if o.grasp_type is None else o.grasp_type.value})
        return b'{"normal_n":%b,"tangential_n":%b,"pad_rotations":%b,"hand_orientation":%b,%b' % (
            _array_json(o.normal_n), _array_json(o.tangential_n), self._pads(o.pad_rotations),
            self._hand(o.hand_orientation), rest[1:])

    def write(self, time_s: float, obs: Observation, cmd: Command,
              sent: Mapping[str, float] | None = None, latency_s: float = math.nan) -> None:
        """Log one cycle at host time ``time_s``: the law's input and output, what was sent."""
        if not math.isfinite(time_s):
            raise ValueError(f"a cycle's time must be finite, got {time_s!r}")
        values: dict[str, float | str | None] = {} if sent is None else dict(sent)
        if math.inf in values.values() or -math.inf in values.values():
            values = {k: _enc(v) for k, v in values.items()}  # type: ignore[arg-type]
        self._sequence += 1
        stamp, message, channels = _stamp(time_s), self._writer.message, self._channels
        message(channels[OBSERVATION], stamp, self._obs_bytes(obs), self._sequence)
        message(channels[COMMAND], stamp, _cmd_bytes(cmd), self._sequence)
        message(channels[CYCLE], stamp, _json({"time_s": time_s, "latency_s": _enc(latency_s),
                                              "sent": values}), self._sequence)

    def close(self) -> None:
        if not self._file.closed:
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


@dataclass(frozen=True)
class Run:
    """A run read back: parameters, initial state, and per-cycle records in step order."""

    params: ControllerParams
    initial_state: ControllerState
    time_s: FloatArray
    observations: tuple[Observation, ...]
    commands: tuple[Command, ...]
    latency_s: FloatArray
    truncated: bool = False  # the file ended early or was damaged; later cycles are lost

    def array(self, name: str) -> FloatArray:
        """One signal over the run as an array with the cycle first.

        A command field (``grasp_size_m``, ``normal_hat_n``, ``tangential_hat_n``,
        ``f_min_n``, ``f_max_n``, ``angle_to_gravity_rad``: (N,);
        ``net_force_world_n``: (N, 3)) or an observation field (``normal_n`` (N, 5),
        ``tangential_n`` (N, 5, 3), ``pad_rotations`` (N, 5, 3, 3), ``hand_orientation``
        (N, 3, 3), ``dt_s`` (N,)).
        """
        if name in _COMMAND_FLOATS or name == "net_force_world_n":
            rows: list[Any] = [getattr(c, name) for c in self.commands]
        elif name in _OBSERVATION_FIELDS:
            rows = [getattr(o, name) for o in self.observations]
        else:
            raise KeyError(f"{name!r} is not a logged signal")
        return np.array(rows, dtype=np.float64)

    @property
    def modes(self) -> tuple[Mode, ...]:
        """The mode of every cycle's command."""
        return tuple(c.mode for c in self.commands)


_MAGIC = b"\x89MCAP0\r\n"
#: What a cut or damaged file raises inside the reader or its decompressor (lz4: RuntimeError).
_BROKEN = (McapError, EOFError, struct.error, ValueError, ZstdError, RuntimeError)


def _scan(path: Path) -> tuple[list[tuple[str, bytes, int]], bool]:
    """(topic, data, sequence) of every message, and whether the file ended early or
    failed a CRC (then only the messages before the damage are returned)."""
    topics: dict[int, str] = {}
    messages: list[tuple[str, bytes, int]] = []
    with path.open("rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise RunLogError(f"{path} is not an MCAP file")
        f.seek(0)
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message):
                    messages.append((topics[record.channel_id], record.data, record.sequence))
        except _BROKEN:
            return messages, True
    return messages, False


#: What a field added since a log was written meant then: a log from before the
#: load-proportional band has no band_ratio, and its band was fixed.
_BEFORE_THE_FIELD = {"band_ratio": 0.0}


def read_run(path: str | Path) -> Run:
    """Read a run log back; :class:`RunLogError` if it is not a controller run.

    A log cut short (the process died) or damaged (a CRC fails) yields the complete
    cycles before the damage, with ``Run.truncated`` set; nothing after it is guessed.
    """
    path = Path(path)
    messages, truncated = _scan(path)
    start = [json.loads(data) for topic, data, _ in messages if topic == START]
    if not start:
        raise RunLogError(f"{path} has no {START} message: not a complete controller run")
    params = ControllerParams.from_json(json.dumps({**_BEFORE_THE_FIELD, **start[0]["params"]}))
    initial = _state_from(start[0]["state"])
    cycles: dict[int, dict[str, dict[str, Any]]] = {}
    for topic, data, sequence in messages:
        if topic in _CYCLE_TOPICS:
            cycles.setdefault(sequence, {})[topic] = json.loads(data)
    ordered = [cycles[k] for k in sorted(cycles)]
    complete = [i for i, c in enumerate(ordered) if len(c) == 3]
    if complete != list(range(len(ordered))):
        if not truncated or complete != list(range(len(complete))):
            raise RunLogError(f"{path}: cycle {len(complete)} lacks a channel message")
        ordered = ordered[: len(complete)]
    return Run(params, initial,
               np.array([c[CYCLE]["time_s"] for c in ordered], dtype=np.float64),
               tuple(_obs_from(c[OBSERVATION]) for c in ordered),
               tuple(_cmd_from(c[COMMAND]) for c in ordered),
               np.array([_dec(c[CYCLE]["latency_s"]) for c in ordered], dtype=np.float64),
               truncated)


def replay_run(run: Run, params: ControllerParams | None = None) -> list[Command]:
    """Step the law over a run's observations from its initial state."""
    state, out = run.initial_state, []
    for obs in run.observations:
        state, cmd = step(state, obs, params or run.params)
        out.append(cmd)
    return out


def replay(path: str | Path, params: ControllerParams | None = None) -> list[Command]:
    """The commands ``step`` gives for a logged run (with the logged params by default)."""
    return replay_run(read_run(path), params)


def same_commands(a: Sequence[Command], b: Sequence[Command]) -> bool:
    """Bit-for-bit equality of two command sequences (NaN equals NaN)."""
    return len(a) == len(b) and all(repr(x) == repr(y) for x, y in zip(a, b, strict=True))

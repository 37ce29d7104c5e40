"""One request and its replies on a link: attributed or rejected, retried, counted.

``Exchanger``: how :class:`rh8d.bus.Bus` turns a request into the status packets that
answer it, and never into anything else.

* A status packet carries an id and data but not the address it answers, so no byte of an
  earlier exchange may reach a later one. After a failure, and whenever bytes are waiting
  before a request that expects replies, the line is *quarantined*: input is read and
  discarded until it has been quiet for ``quarantine_s`` (a reply missing, foreign, of the
  wrong length or with surplus bytes: ours may still be on its way) or for ``latency_s``
  (every reply came but one failed its CRC or lost a byte or two: only the rest of a frame
  can follow). A reply later than its exchange's budget plus ``quarantine_s`` is the limit
  of this guarantee.
* An exchange's budget is the wire time (10 bits a byte) of the request and every expected
  reply, one ``return_delay_s`` per reply, and ``latency_s`` of allowance for USB and OS
  scheduling; no read waits past the deadline it sets.
* Each reply is parsed from its 7-byte prefix and the length it announces and must come from
  the expected id with that length and a valid CRC: anything else is a
  :class:`~rh8d.errors.CrcError` (:class:`~rh8d.errors.ReplyMismatchError` for a whole packet
  that answers something else), a missing reply a :class:`~rh8d.errors.BusTimeoutError`.
  Both are retried up to ``retries`` times (a SYNC or BULK read asks again only the devices
  whose replies did not come intact), then the last error is raised.
* A status packet with error bits raises :class:`~rh8d.errors.StatusPacketError` (not
  retried: asking again gets the same answer), except the CRC bit: the servo got a corrupted
  request, which is retried.
* The replies of a chained read are paced by :class:`~rh8d.pacing.ReplyPacer`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NoReturn

from rh8d.description import device_name
from rh8d.errors import (
    BusError,
    BusTimeoutError,
    CrcError,
    ReplyMismatchError,
    StatusPacketError,
)
from rh8d.pacing import STATUS_OVERHEAD as _STATUS_OVERHEAD
from rh8d.pacing import ReplyPacer, Wake
from rh8d.protocol import (
    DEFAULT_MAX_PACKET_SIZE,
    HEADER,
    Decoder,
    InstructionPacket,
    RejectReason,
    StatusError,
    StatusPacket,
    crc16,
    parse_frame,
)
from seriallink.link import Link

_PREFIX = 7  # header, id, two length bytes
#: How long the line must be quiet after a failure before the next request.
DEFAULT_QUARANTINE_S = 0.1
#: A quarantine that never sees a quiet line gives up after this many quarantine_s.
_QUARANTINE_LIMIT = 20

#: Where an exchange puts each reply's decoded values as it comes: (values by id, extract).
Into = tuple[dict[int, dict[str, int]], Callable[[bytes], dict[str, int]]] | None
#: Encodes a read again for some of its devices ((id, length) each), for a partial retry.
Reask = Callable[[Sequence[tuple[int, int]]], bytes] | None


def named(id: int) -> str:
    """``id`` with what it is on an RH8D, for messages: "33 (wrist_flexion)"."""
    name = device_name(id)
    return f"{id} ({name})" if name else str(id)


@dataclass
class IdStats:
    """Per device: replies accepted, and what went wrong waiting for its replies."""

    received: int = 0
    timeouts: int = 0
    crc_errors: int = 0
    status_errors: int = 0


@dataclass
class BusStats:
    """Counts since the bus opened. ``recovered``: transactions a retry saved; ``failed``: not.

    ``quarantines``: waits for a quiet line after a failure or stray input; ``discarded_bytes``
    the bytes they threw away, ``late_packets`` the whole status packets among them (replies
    that came after their transaction gave up); ``mismatched``: whole replies that did not fit
    the request (another id, the wrong length, surplus bytes) and were rejected.
    """

    sent: int = 0
    received: int = 0
    retries: int = 0
    recovered: int = 0
    failed: int = 0
    crc_errors: int = 0
    timeouts: int = 0
    status_errors: int = 0
    garbage_bytes: int = 0
    quarantines: int = 0
    discarded_bytes: int = 0
    late_packets: int = 0
    mismatched: int = 0
    per_id: dict[int, IdStats] = field(default_factory=dict)

    def of(self, id: int) -> IdStats:
        stats = self.per_id.get(id)
        if stats is None:
            stats = self.per_id[id] = IdStats()
        return stats


class Exchanger:
    """Request/reply exchanges on ``link`` (named ``port_name`` in messages), counted in
    ``stats``; the caller holds the bus lock around each :meth:`run`."""

    def __init__(
        self,
        link: Link,
        port_name: str,
        *,
        byte_s: float,
        retries: int,
        latency_s: float,
        return_delay_s: float,
        quarantine_s: float,
    ) -> None:
        self.link = link
        self.port_name = port_name
        self.byte_s = byte_s
        self.retries = retries
        self.latency_s = latency_s
        self.return_delay_s = return_delay_s
        self.quarantine_s = quarantine_s
        self.stats = BusStats()
        self.pacer = ReplyPacer(byte_s)
        self._rx = bytearray()
        # Set after a failure: when it happened. The next request waits for a quiet line.
        self._dirty_since: float | None = None
        self._quiet_s = quarantine_s  # how long the line must then be quiet
        self._late_hint = ""  # what the last quarantine saw arrive late, for the error message
        self._got = 0  # bytes read in this exchange
        self._started = 0  # replies of this exchange whose prefix has come

    def relink(self, link: Link) -> None:
        """Continue on a new link (a reopened port); its first request waits for quiet."""
        self.link = link
        self._rx.clear()
        self._dirty()

    def run(
        self, request: bytes, replies: Sequence[tuple[int, int]], into: Into = None,
        reask: Reask = None,
    ) -> list[StatusPacket]:
        """The replies to ``request``, each attempt after a quarantine if the last failed.

        With ``reask`` (a function that encodes the same read for some of the devices), a
        retry asks only the devices whose replies have not yet come intact.
        """
        stats = self.stats
        self._late_hint = ""
        got: dict[int, StatusPacket] = {}
        pending, original = replies, request
        for attempt in range(self.retries + 1):
            if attempt:
                stats.retries += 1
            try:
                self._attempt(request, pending, into, got)
            except (BusTimeoutError, CrcError) as exc:
                error = exc
                mismatch = isinstance(exc, ReplyMismatchError)
                # Every reply came, if damaged: only the rest of a frame can follow. One
                # missing or foreign: ours may still come, late.
                came = not mismatch and self._came(pending)
                self._dirty(min(self.latency_s, self.quarantine_s) if came else None)
                if mismatch:  # the line was not what it seemed: no reply of this attempt is
                    got.clear()  # trusted, and all are asked again
                    if into is not None:
                        into[0].clear()
                    pending, request = replies, original
                elif reask is not None and 0 < len(got) < len(replies):
                    pending = [(id, n) for id, n in replies if id not in got]
                    request = reask(pending)
                continue
            except StatusPacketError:
                if self._rx:  # something came after the error status: not ours to trust
                    self._dirty()
                stats.failed += 1
                raise
            if attempt:
                stats.recovered += 1
                if into is not None and pending is not replies:  # a partial retry came last:
                    values = into[0]  # back to the order asked
                    ordered = {id: values[id] for id, _ in replies}
                    values.clear()
                    values.update(ordered)
            return [got[id] for id, _ in replies]
        stats.failed += 1
        if self._late_hint and isinstance(error, BusTimeoutError):
            raise BusTimeoutError(f"{error}; {self._late_hint}", error.ids) from error
        raise error

    def _attempt(
        self, request: bytes, replies: Sequence[tuple[int, int]], into: Into,
        got: dict[int, StatusPacket],
    ) -> None:
        """One exchange: each intact reply goes into ``got`` (and ``into``) as it comes; a
        reply that fails its CRC is skipped by its announced length so that the ones behind it
        still count, then the first such error is raised."""
        if replies:  # a request nobody answers needs no clean line
            self._ensure_clean_line()
        sent = time.monotonic()
        self.link.write(request)
        self.stats.sent += 1
        on_wire = self.pacer.request_sent(sent, len(request), answered=bool(replies))
        if not replies:
            return
        expected = sum(_STATUS_OVERHEAD + _max_stuffed(n) for _, n in replies)
        budget = ((len(request) + expected) * self.byte_s
                  + len(replies) * self.return_delay_s + self.latency_s)
        deadline = time.monotonic() + budget
        self._got = self._started = 0
        chained = len(replies) > 2
        wake = self.pacer.first_wake(replies, on_wire)
        if wake is not None:
            self._sleep_then_fill(wake, deadline, replies[0][0])
            self.pacer.observe(self._got, on_wire, time.monotonic())
        missing: list[int] = []
        corrupted: CrcError | None = None
        for i, (id, length) in enumerate(replies):
            later = replies[i + 1:]
            try:
                if i == 1 and chained and not self.pacer.at_wire_speed:
                    wake = self.pacer.after_first_reply(replies, on_wire, self._got,
                                                         time.monotonic())
                    if wake is not None:
                        self._sleep_then_fill(wake, deadline, replies[1][0])
                packet = self._receive(id, length, later, deadline)
            except BusTimeoutError as exc:
                self._missing([*missing, id, *(later_id for later_id, _ in later)], str(exc))
            except ReplyMismatchError:
                raise  # where the next reply starts is unknown
            except CrcError as exc:
                corrupted = corrupted or exc
                continue
            if packet is None:
                missing.append(id)
            else:
                got[id] = packet
                if into is not None:
                    into[0][id] = into[1](packet.params)
        if missing:
            self._missing(missing)
        if corrupted is not None:
            raise corrupted
        if self._rx:  # more than every reply asked for: which of them answered us is unknown
            surplus = bytes(self._rx)
            self._mismatch(replies[-1][0], f"{len(surplus)} bytes more than the replies to this "
                           f"request: {surplus[:16].hex(' ')}", surplus)

    def _ensure_clean_line(self) -> None:
        """Before a request that expects replies: quarantine if the last exchange failed or
        bytes have come since it (none may answer this request)."""
        if self._dirty_since is None:
            self._rx += self.link.read_waiting()
            if self._rx:
                self._dirty()
        if self._dirty_since is not None:
            self._quarantine()

    def _sleep_then_fill(self, wake: Wake, deadline: float, id: int) -> None:
        """Sleep until ``wake.due`` (never past ``deadline``), then take what has come; no
        sleep if it has come already (a line faster than a wire, e.g. in process)."""
        waiting = self.link.read_waiting()
        self._rx += waiting
        self._got += len(waiting)
        pause = min(wake.due, deadline) - time.monotonic()
        if pause > 0 and len(self._rx) < wake.size:
            time.sleep(pause)
        self._fill(wake.size, 0, deadline, id)

    def _missing(self, ids: list[int], detail: str = "") -> NoReturn:
        for id in ids:
            self.stats.timeouts += 1
            self.stats.of(id).timeouts += 1
        names = ", ".join(map(named, ids))
        raise BusTimeoutError(
            f"no reply from id{'s' * (len(ids) > 1)} {names} on {self.port_name}"
            + (f" ({detail})" if detail else ""), tuple(ids)
        )

    def _receive(
        self, id: int, length: int, later: Sequence[tuple[int, int]], deadline: float
    ) -> StatusPacket | None:
        """The status packet of ``id`` with ``length`` parameter bytes, or an error.

        None when the reply of a ``later`` one comes instead: ``id`` is missing (silent).
        """
        buf, stats = self._rx, self.stats
        if len(buf) < _PREFIX:
            self._fill(_PREFIX, _PREFIX, deadline, id)
        start = buf.find(HEADER)
        while start != 0:  # resync: whatever precedes a header is line noise
            dropped = len(buf) - 3 if start < 0 else start
            stats.garbage_bytes += dropped
            del buf[:dropped]
            self._fill(_PREFIX, _PREFIX, deadline, id)
            start = buf.find(HEADER)
        announced = buf[5] | buf[6] << 8
        named_id = buf[4]
        if named_id != id and any(named_id == later_id for later_id, _ in later):
            return None
        if named_id != id or not 4 <= announced <= 4 + _max_stuffed(length):
            what = f"a prefix naming id {named_id} and length {announced}"
            if self._whole_frame(announced, deadline):  # a real packet, not ours: ours is missing
                self._mismatch(id, f"expected a reply from id {id} with {length} bytes of data, "
                               f"got {what}", bytes(buf[:_PREFIX + announced]))
            del buf[:len(HEADER)]  # a corrupted prefix: what follows is resynchronised past it
            self._started += 1
            self._framing_error(id, f"corrupted reply from id {id}: {what}")
        self._started += 1  # this reply has come, whatever happens to its remaining bytes
        total = _PREFIX + announced
        if len(buf) < total:
            self._fill(total, total, deadline, id)
        frame = bytes(buf[:total])
        del buf[:total]
        packet = parse_frame(frame)
        if type(packet) is not StatusPacket:
            if isinstance(packet, InstructionPacket):  # a request on the line (an echo?)
                self._mismatch(id, "an instruction packet came instead of the reply from id "
                               f"{id}: {frame.hex(' ')}", frame)
            assert isinstance(packet, RejectReason)
            self._framing_error(id, f"corrupted reply from id {id} ({packet.name}): "
                                f"{frame.hex(' ')}", frame)
        if packet.error & 0x7F:  # an error code (the alert bit alone is none)
            if packet.status_error is StatusError.CRC:
                self._framing_error(id, f"servo {id} received a corrupted request (CRC status)")
            stats.status_errors += 1
            stats.of(id).status_errors += 1
            raise StatusPacketError(id, packet.error)
        if len(packet.params) != length:
            self._mismatch(id, f"reply from id {id} has {len(packet.params)} bytes of data, "
                           f"expected {length}", frame)
        stats.received += 1
        stats.of(id).received += 1
        return packet

    def _whole_frame(self, announced: int, deadline: float) -> bool:
        """Whether the buffer starts with a whole packet of ``announced`` length whose CRC
        holds (waiting for its bytes until ``deadline``): a genuine packet, not line noise."""
        total = _PREFIX + announced
        if not 3 <= announced <= DEFAULT_MAX_PACKET_SIZE:
            return False
        buf = self._rx
        if len(buf) < total:
            self._fill(total, 0, deadline, buf[4])
        return len(buf) >= total and crc16(buf[:total - 2]) == buf[total - 2] | buf[total - 1] << 8

    def _fill(self, want: int, need: int, deadline: float, id: int) -> None:
        """Read until the buffer holds ``want`` bytes or time is up; below ``need``: timeout."""
        buf = self._rx
        while len(buf) < want and time.monotonic() < deadline:
            data = self.link.read(deadline)
            if not data:
                break
            buf += data
            self._got += len(data)
        if len(buf) < need:
            raise BusTimeoutError(f"got {len(buf)} of {need} bytes from id {id} in time", (id,))

    def _framing_error(self, id: int, message: str, raw: bytes = b"") -> NoReturn:
        self.stats.crc_errors += 1
        self.stats.of(id).crc_errors += 1
        raise CrcError(message, id, raw)

    def _mismatch(self, id: int, message: str, raw: bytes = b"") -> NoReturn:
        """A whole reply that does not answer the request: rejected, never returned."""
        self.stats.mismatched += 1
        self.stats.crc_errors += 1
        self.stats.of(id).crc_errors += 1
        raise ReplyMismatchError(message, id, raw)

    def _came(self, replies: Sequence[tuple[int, int]]) -> bool:
        """Whether every reply of the failed attempt came, if damaged: each one's prefix, or
        all its bytes but two a reply. Then only the rest of a frame can follow; otherwise
        a missing reply may still come, late."""
        least = sum(_STATUS_OVERHEAD + n for _, n in replies) - 2 * len(replies)
        return self._started == len(replies) or self._got >= least

    def _dirty(self, quiet_s: float | None = None) -> None:
        """The line may carry bytes of a failed exchange: the next request waits for
        ``quiet_s`` of quiet (default ``quarantine_s``) first."""
        self._dirty_since = time.monotonic()
        self._quiet_s = self.quarantine_s if quiet_s is None else quiet_s

    def _quarantine(self) -> None:
        """Discard input until the line has been quiet for the window :meth:`_dirty` set, from
        the failure (or the last byte), so that no reply of an earlier exchange can answer the
        next one."""
        assert self._dirty_since is not None
        stats, link = self.stats, self.link
        stats.quarantines += 1
        discarded = bytearray(self._rx)
        self._rx.clear()
        quiet_from = self._dirty_since
        give_up = time.monotonic() + _QUARANTINE_LIMIT * self.quarantine_s
        while True:
            data = link.read(quiet_from + self._quiet_s)
            if not data:
                break
            quiet_from = time.monotonic()
            discarded += data
            if quiet_from > give_up:
                stats.discarded_bytes += len(discarded)
                raise BusError(
                    f"the line on {self.port_name} was never quiet for {self._quiet_s} s "
                    f"({len(discarded)} bytes in {_QUARANTINE_LIMIT * self.quarantine_s:.1f} s): "
                    "another program or device is sending on the bus; stop it")
        stats.discarded_bytes += len(discarded)
        late = [e for e in Decoder().feed(bytes(discarded)) if isinstance(e, StatusPacket)]
        stats.late_packets += len(late)
        if late:
            ids = ", ".join(sorted({named(p.id) for p in late}))
            self._late_hint = (f"a reply from {ids} came after its transaction had given up: "
                               f"raise latency_s above the device's delay (now {self.latency_s} s)")
        self._dirty_since = None

def _max_stuffed(length: int) -> int:
    """The most a status body with ``length`` data bytes can stuff to, minus the fixed 2."""
    return length + (length + 2) // 3



"""The servo path's shortcuts give what the long way gives: the decoder's and the emulated bus's
memories of repeated requests, and the emulator's one write of replies nobody corrupts."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from handsim import VirtualHand
from rh8d import protocol as p
from rh8d.control_table import ACTUATOR_STATE_BLOCK
from rh8d.emulator.servo_bus import Faults
from rh8d.protocol import Decoder
from seriallink.memory import MemoryPort
from seriallink.port import open_port

IDS = list(range(31, 39))
SYNC_READ = p.encode_sync_read(IDS, ACTUATOR_STATE_BLOCK.address, ACTUATOR_STATE_BLOCK.length)


def sync_write(goal: int) -> bytes:
    return p.encode_sync_write(30, 2, {id: (goal + id).to_bytes(2, "little") for id in IDS})


def test_the_decoder_remembers_a_few_feeds_and_no_more() -> None:
    """Requests that alternate decode as a decoder that never remembers decodes them, and the
    memory stays bounded however many different feeds come."""
    remembering = Decoder()
    feeds = [SYNC_READ, sync_write(100), SYNC_READ, sync_write(100), b"\x00garbage", SYNC_READ]
    for data in feeds + [sync_write(goal) for goal in range(3 * p._DECODER_MEMO_LIMIT)] + feeds:
        assert remembering.feed(data) == Decoder().feed(data)
        assert len(remembering._memo) <= p._DECODER_MEMO_LIMIT


@pytest.fixture
def hands() -> Iterator[tuple[VirtualHand, VirtualHand]]:
    """Two in-process hands, unpaced, without sensors: one to take shortcuts, one not to."""
    def hand() -> VirtualHand:
        return VirtualHand(paced=False, sensors=False, external_clock=True, transport="memory")

    with hand() as a, hand() as b:
        yield a, b


def host(hand: VirtualHand) -> MemoryPort:
    port = open_port(hand.control_port, baudrate=1_000_000, timeout=0.1)
    assert isinstance(port, MemoryPort)
    return port


def exchange(port: MemoryPort, request: bytes) -> bytes:
    """Unpaced and in process, the replies are in when the write returns."""
    port.write(request)
    return port.read_waiting()


def test_repeated_requests_get_the_replies_of_fresh_ones(
        hands: tuple[VirtualHand, VirtualHand]) -> None:
    """The remembered parses of SYNC_READ and SYNC_WRITE, and the one write of clean replies,
    against a bus that forgets every parse and writes its replies through the faults' path."""
    short, long = hands
    # Every reply through _timing and _corrupt: a late reply that is never late.
    long._bus.set_faults(Faults(late_rate=1.0, late_s=0.0))
    assert long._bus.faults.alters_replies and not short._bus.faults.alters_replies
    ports = [host(hand) for hand in hands]
    try:
        for frame in range(12):
            for request in (sync_write(2000 + 10 * (frame % 3)), SYNC_READ):
                long._bus._sync_reads.clear()
                long._bus._sync_writes.clear()
                long._bus._decoder._memo.clear()
                replies = [exchange(port, request) for port in ports]
                assert replies[0] == replies[1]
                assert (request is SYNC_READ) == (len(replies[0]) > 0)
            short.advance(0.01)
            long.advance(0.01)
        assert short.goal_writes == long.goal_writes == 12
        # The shortcuts were taken: the short bus kept its parses and its decoder its feeds.
        assert short._bus._sync_reads and short._bus._sync_writes and short._bus._decoder._memo
    finally:
        for port in ports:
            port.close()


def test_a_malformed_request_is_refused_every_time_it_comes(
        hands: tuple[VirtualHand, VirtualHand]) -> None:
    """A parse that fails is never remembered: the same bad SYNC_WRITE is malformed twice."""
    hand, _ = hands
    bad = p.encode_instruction(p.BROADCAST_ID, p.Instruction.SYNC_WRITE,
                               bytes.fromhex("1e 00 02 00 1f 00"))  # a 3-byte item of 2 + id
    port = host(hand)
    try:
        for count in (1, 2):
            assert exchange(port, bad) == b""
            assert hand.bus_stats.malformed == count
    finally:
        port.close()

# Tests of the sans-IO Protocol 2.0 codec: vectors, round trips, chunking, garbage, corruption.
from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import dynamixel_sdk
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rh8d import protocol as p
from rh8d.protocol import (
    BROADCAST_ID,
    Decoder,
    Event,
    Instruction,
    InstructionPacket,
    ProtocolError,
    Rejected,
    RejectReason,
    StatusError,
    StatusPacket,
)
from seriallink.pty import PtyEndpoint

PING_1 = bytes.fromhex("FF FF FD 00 01 03 00 01 19 4E")
READ_1_132_4 = bytes.fromhex("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15")

# Bytes biased towards the header and stuffing pattern, so FF FF FD runs are common.
wire_byte = st.one_of(st.sampled_from([0xFF, 0xFD, 0x00]), st.integers(0, 255))
payload = st.lists(wire_byte, max_size=60).map(bytes)
nonempty_payload = st.lists(wire_byte, min_size=1, max_size=60).map(bytes)
device_id = st.integers(0, p.MAX_ID)
target_id = st.one_of(device_id, st.just(BROADCAST_ID))
u16 = st.integers(0, 0xFFFF)
length16 = st.integers(1, 0xFFFF)
id_list = st.lists(device_id, min_size=1, max_size=12, unique=True)


def decode_all(data: bytes) -> list[Event]:
    return Decoder().feed(data)


def only_packet(frame: bytes) -> StatusPacket | InstructionPacket:
    decoder = Decoder()
    events = decoder.feed(frame)
    assert len(events) == 1 and decoder.pending() == 0, events
    packet = events[0]
    assert not isinstance(packet, Rejected)
    return packet


def only_instruction(frame: bytes) -> InstructionPacket:
    packet = only_packet(frame)
    assert isinstance(packet, InstructionPacket)
    return packet


def reencode(event: Event) -> bytes:
    if isinstance(event, Rejected):
        return event.raw
    if isinstance(event, StatusPacket):
        return p.encode_status(event.id, event.error, event.params)
    return p.encode_instruction(event.id, Instruction(event.instruction), event.params)


def crc16_bitwise(data: bytes) -> int:
    """Independent bit-at-a-time CRC-16 (poly 0x8005, init 0, MSB first)."""
    crc = 0
    for byte in data:
        for bit in range(7, -1, -1):
            top = (crc >> 15) ^ ((byte >> bit) & 1)
            crc = ((crc << 1) & 0xFFFF) ^ (0x8005 if top else 0)
    return crc


# The e-manual vectors.


def test_emanual_ping_vector() -> None:
    assert p.encode_ping(1) == PING_1
    assert p.crc16(PING_1[:-2]) == 0x4E19
    assert only_packet(PING_1) == InstructionPacket(1, Instruction.PING, b"")


def test_emanual_read_vector() -> None:
    assert p.encode_read(1, 132, 4) == READ_1_132_4
    assert p.crc16(READ_1_132_4[:-2]) == 0x151D
    packet = only_packet(READ_1_132_4)
    assert packet == InstructionPacket(1, Instruction.READ, bytes.fromhex("84 00 04 00"))
    assert p.parse_read_params(packet.params) == (132, 4)


@given(st.binary(max_size=200))
def test_crc_matches_bitwise_reference(data: bytes) -> None:
    assert p.crc16(data) == crc16_bitwise(data)


@pytest.mark.parametrize("size", [0, 1, 2, 63, 64, 65, 127, 128, 129, 1023, 1024, 1025, 3000])
def test_crc_of_every_length_its_masks_grow_to(size: int) -> None:
    """The masks are made for the longest message so far: short ones, then past each size."""
    data = bytes((i * 37 + size) % 256 for i in range(size))
    assert p._crc16(data) == crc16_bitwise(data)
    assert p._crc16(b"\xff" * size) == crc16_bitwise(b"\xff" * size)
    short = data[:size // 3]  # a shorter message after the masks have grown
    assert p._crc16(short) == crc16_bitwise(short)


@settings(max_examples=50)
@given(st.lists(st.binary(max_size=60), min_size=1, max_size=40), st.integers(1, 8))
def test_a_remembered_crc_is_the_crc_of_the_same_bytes(blocks: list[bytes], limit: int) -> None:
    """Asked again, as bytes, bytearray or memoryview, past the memo's limit (cleared)."""
    saved, p._CRC_MEMO_LIMIT = p._CRC_MEMO_LIMIT, limit
    p._CRC_MEMO.clear()
    try:
        for data in blocks + blocks[::-1]:
            for form in (data, bytearray(data), memoryview(data)):
                assert p.crc16(form) == crc16_bitwise(data)
            assert len(p._CRC_MEMO) <= limit
    finally:
        p._CRC_MEMO_LIMIT = saved


# Stuffing.


@settings(max_examples=100)
@given(st.lists(st.sampled_from([0, 1, 2, 3, 4, 5]), min_size=1, max_size=30),
       st.lists(st.sampled_from([14, 16, 64]), min_size=30, max_size=30))
def test_a_repeated_feed_decodes_as_the_first(picks: list[int], sizes: list[int]) -> None:
    """The decoder's memory of its whole feeds: any sequence of whole packets, halves,
    garbage and bad CRCs, under a changing size bound, decodes as a decoder that never
    remembers decodes it."""
    packet = p.encode_sync_write(30, 4, {31: b"\x01\x02\x03\x04", 32: b"\x05\x06\x07\x08"})
    chunks = [packet, packet[:9], packet[9:], b"\x00\x01garbage", packet[:-1] + b"\x00",
              p.encode_ping(3)]
    remembering, forgetting = Decoder(), Decoder()
    for pick, size in zip(picks, sizes, strict=False):
        remembering.max_packet_size = forgetting.max_packet_size = size
        forgetting._memo.clear()  # nothing to recognise: every feed decoded afresh
        assert remembering.feed(chunks[pick]) == forgetting.feed(chunks[pick])
        assert remembering.pending() == forgetting.pending()


def test_stuffing_example() -> None:
    assert p.stuff(b"\x01\xff\xff\xfd\x02") == b"\x01\xff\xff\xfd\xfd\x02"
    assert p.unstuff(b"\x01\xff\xff\xfd\xfd\x02") == b"\x01\xff\xff\xfd\x02"
    assert p.stuff(b"\xff\xff\xfd\xfd") == b"\xff\xff\xfd\xfd\xfd"


@given(payload)
def test_stuffing_round_trip_and_hides_headers(body: bytes) -> None:
    stuffed = p.stuff(body)
    assert p.unstuff(stuffed) == body
    assert p.HEADER not in stuffed
    assert len(stuffed) == len(body) + body.count(b"\xff\xff\xfd")


@pytest.mark.parametrize("body", [b"\xff\xff\xfd", b"\xff\xff\xfd\x00", b"\x01\xff\xff\xfd\x02"])
def test_unstuff_rejects_missing_stuffing(body: bytes) -> None:
    with pytest.raises(ProtocolError, match="unstuffed"):
        p.unstuff(body)


# Round trips of every instruction and of status packets.


@given(target_id)
def test_round_trip_no_param_instructions(id: int) -> None:
    for encode, instruction in [
        (p.encode_ping, Instruction.PING),
        (p.encode_action, Instruction.ACTION),
        (p.encode_reboot, Instruction.REBOOT),
    ]:
        assert only_packet(encode(id)) == InstructionPacket(id, instruction, b"")


@given(target_id, u16, length16)
def test_round_trip_read(id: int, address: int, length: int) -> None:
    packet = only_instruction(p.encode_read(id, address, length))
    assert (packet.id, packet.instruction) == (id, Instruction.READ)
    assert p.parse_read_params(packet.params) == (address, length)


@pytest.mark.parametrize(
    ("encode", "instruction"),
    [(p.encode_write, Instruction.WRITE), (p.encode_reg_write, Instruction.REG_WRITE)],
)
@given(id=target_id, address=u16, data=nonempty_payload)
def test_round_trip_write(
    encode: Callable[[int, int, bytes], bytes],
    instruction: Instruction,
    id: int,
    address: int,
    data: bytes,
) -> None:
    packet = only_instruction(encode(id, address, data))
    assert (packet.id, packet.instruction) == (id, instruction)
    assert p.parse_write_params(packet.params) == (address, data)


@given(target_id, st.sampled_from([0x01, 0x02, 0xFF]))
def test_round_trip_factory_reset(id: int, mode: int) -> None:
    packet = only_packet(p.encode_factory_reset(id, mode))
    assert packet == InstructionPacket(id, Instruction.FACTORY_RESET, bytes((mode,)))
    assert p.parse_factory_reset_params(packet.params) == mode


@given(target_id, st.integers(0, 255))
def test_round_trip_clear(id: int, option: int) -> None:
    packet = only_packet(p.encode_clear(id, option))
    assert packet == InstructionPacket(id, Instruction.CLEAR, bytes((option,)) + p.CLEAR_KEY)
    assert p.parse_clear_params(packet.params) == option


@given(id_list, u16, length16)
def test_round_trip_sync_read(ids: list[int], address: int, length: int) -> None:
    packet = only_instruction(p.encode_sync_read(ids, address, length))
    assert (packet.id, packet.instruction) == (BROADCAST_ID, Instruction.SYNC_READ)
    assert p.parse_sync_read_params(packet.params) == (address, length, ids)


@given(u16, st.integers(1, 12), id_list, st.data())
def test_round_trip_sync_write(
    address: int, length: int, ids: list[int], data: st.DataObject
) -> None:
    block = st.lists(wire_byte, min_size=length, max_size=length).map(bytes)
    data_by_id = {id: data.draw(block) for id in ids}
    packet = only_instruction(p.encode_sync_write(address, length, data_by_id))
    assert (packet.id, packet.instruction) == (BROADCAST_ID, Instruction.SYNC_WRITE)
    assert p.parse_sync_write_params(packet.params) == (address, length, data_by_id)


@given(
    st.lists(
        st.tuples(device_id, u16, length16), min_size=1, max_size=10, unique_by=lambda item: item[0]
    )
)
def test_round_trip_bulk_read(items: list[tuple[int, int, int]]) -> None:
    packet = only_instruction(p.encode_bulk_read(items))
    assert (packet.id, packet.instruction) == (BROADCAST_ID, Instruction.BULK_READ)
    assert p.parse_bulk_read_params(packet.params) == items


@given(
    st.lists(
        st.tuples(device_id, u16, nonempty_payload),
        min_size=1,
        max_size=8,
        unique_by=lambda item: item[0],
    )
)
def test_round_trip_bulk_write(items: list[tuple[int, int, bytes]]) -> None:
    packet = only_instruction(p.encode_bulk_write(items))
    assert (packet.id, packet.instruction) == (BROADCAST_ID, Instruction.BULK_WRITE)
    assert p.parse_bulk_write_params(packet.params) == items


@given(device_id, st.integers(0, 255), payload)
def test_round_trip_status(id: int, error: int, params: bytes) -> None:
    assert only_packet(p.encode_status(id, error, params)) == StatusPacket(id, error, params)


@given(device_id, st.integers(1, 40))
def test_status_full_of_header_bytes(id: int, repeats: int) -> None:
    params = (p.HEADER + b"\xff\xff\xfd") * repeats
    frame = p.encode_status(id, 0, params)
    assert frame.count(p.HEADER) == 1
    assert only_packet(frame) == StatusPacket(id, 0, params)


# Streams: chunking, garbage, corruption.

status_packets = st.builds(StatusPacket, device_id, st.integers(0, 255), payload)
instruction_packets = st.builds(
    InstructionPacket,
    target_id,
    st.sampled_from([i for i in Instruction if i != Instruction.STATUS]),
    payload,
)
packet_lists = st.lists(st.one_of(status_packets, instruction_packets), min_size=1, max_size=6)


def packets_of(events: list[Event]) -> list[Event]:
    return [event for event in events if not isinstance(event, Rejected)]


@given(packet_lists, st.data())
def test_decoding_after_arbitrary_chunking(
    packets: list[StatusPacket | InstructionPacket], data: st.DataObject
) -> None:
    stream = b"".join(reencode(packet) for packet in packets)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=20)))
    decoder = Decoder()
    events: list[Event] = []
    for start, end in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        events += decoder.feed(stream[start:end])
    assert events == packets
    assert decoder.pending() == 0


@settings(derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(packet_lists, st.data())
def test_garbage_between_packets_is_reported_and_skipped(
    packets: list[StatusPacket | InstructionPacket], data: st.DataObject
) -> None:
    garbage = st.lists(wire_byte, max_size=30).map(bytes)
    stream = b"".join(data.draw(garbage) + reencode(packet) for packet in packets)
    stream += data.draw(garbage)
    chunk = data.draw(st.integers(1, 64))
    decoder = Decoder()
    events: list[Event] = []
    for start in range(0, len(stream), chunk):
        events += decoder.feed(stream[start : start + chunk])
    assert packets_of(events) == packets
    # Every byte is accounted for: a packet, a report of what was dropped, or still pending.
    accounted = b"".join(reencode(event) for event in events)
    assert accounted == stream[: len(stream) - decoder.pending()]


SENTINEL = p.encode_status(7, 0, b"sentinel")
PADDING = bytes(p.DEFAULT_MAX_PACKET_SIZE)  # long enough to complete any announced frame


def assert_corruption_caught(original: bytes, corrupted: bytes) -> None:
    """A corrupted packet is never yielded, and the packet behind it is never lost."""
    assert corrupted != original
    events = Decoder().feed(corrupted + SENTINEL + PADDING)
    assert packets_of(events) == [StatusPacket(7, 0, b"sentinel")]
    assert any(isinstance(event, Rejected) for event in events)


frames = st.one_of(status_packets, instruction_packets).map(reencode)


@settings(derandomize=True)
@given(frames, st.data())
def test_single_byte_corruption_is_never_accepted(frame: bytes, data: st.DataObject) -> None:
    index = data.draw(st.integers(0, len(frame) - 1))
    value = data.draw(st.integers(0, 255).filter(lambda v: v != frame[index]))
    assert_corruption_caught(frame, frame[:index] + bytes((value,)) + frame[index + 1 :])


@settings(derandomize=True)
@given(frames, st.data())
def test_multi_byte_corruption_is_never_accepted(frame: bytes, data: st.DataObject) -> None:
    # Errors CRC-16 (0x8005 = (x+1)(x^15+x+1)) provably detects: any odd number of flipped
    # bits in the frame after its length field.
    positions = data.draw(
        st.lists(st.integers(7, len(frame) - 1), min_size=2, max_size=8, unique=True)
    )
    masks = [data.draw(st.integers(1, 255)) for _ in positions]
    if sum(bin(mask).count("1") for mask in masks) % 2 == 0:
        masks[0] ^= 1 if masks[0] != 1 else 3
    corrupted = bytearray(frame)
    for position, mask in zip(positions, masks, strict=True):
        corrupted[position] ^= mask
    assert_corruption_caught(frame, bytes(corrupted))


@settings(derandomize=True)
@given(frames, st.data())
def test_truncated_packet_does_not_swallow_the_next(frame: bytes, data: st.DataObject) -> None:
    cut = data.draw(st.integers(1, len(frame) - 1))
    assert_corruption_caught(frame, frame[:cut])


# Explicit rejections.


def test_absurd_length_is_reported_and_next_packet_kept() -> None:
    bad = p.HEADER + b"\x01\xff\xff"
    events = Decoder().feed(bad + PING_1)
    assert events == [Rejected(RejectReason.BAD_LENGTH, bad), InstructionPacket(1, 1, b"")]


def test_max_packet_size_is_a_setting() -> None:
    frame = p.encode_status(1, 0, bytes(100))
    assert Decoder(max_packet_size=len(frame)).feed(frame) == [StatusPacket(1, 0, bytes(100))]
    events = Decoder(max_packet_size=len(frame) - 1).feed(frame)
    assert events[0] == Rejected(RejectReason.BAD_LENGTH, frame[:7])
    assert packets_of(events) == []


def test_too_short_lengths_are_bad_length() -> None:
    short = p.HEADER + b"\x01\x02\x00"
    assert Decoder().feed(short)[0] == Rejected(RejectReason.BAD_LENGTH, short)
    head = p.HEADER + b"\x01\x03\x00\x55"  # a status without its ERR byte
    status_without_error = head + p.crc16(head).to_bytes(2, "little")
    assert Decoder().feed(status_without_error) == [
        Rejected(RejectReason.BAD_LENGTH, status_without_error)
    ]


def test_bad_crc_is_reported() -> None:
    frame = bytearray(READ_1_132_4)
    frame[-1] ^= 0x01
    assert Decoder().feed(bytes(frame)) == [Rejected(RejectReason.BAD_CRC, bytes(frame))]


def test_missing_stuffing_is_reported_even_with_a_valid_crc() -> None:
    head = p.HEADER + b"\x01\x08\x00\x55\x00\xff\xff\xfd\x01"
    frame = head + p.crc16(head).to_bytes(2, "little")
    assert Decoder().feed(frame) == [Rejected(RejectReason.BAD_STUFFING, frame)]


def test_invalid_id_is_not_a_packet() -> None:
    head = p.HEADER + b"\xff\x03\x00\x01"
    frame = head + p.crc16(head).to_bytes(2, "little")
    events = Decoder().feed(frame + PING_1)
    assert packets_of(events) == [InstructionPacket(1, 1, b"")]
    assert events[0] == Rejected(RejectReason.GARBAGE, frame[:7])


def test_partial_packet_is_kept_across_feeds() -> None:
    decoder = Decoder()
    assert decoder.feed(b"\x00" + READ_1_132_4[:3]) == [Rejected(RejectReason.GARBAGE, b"\x00")]
    assert decoder.pending() == 3
    assert decoder.feed(READ_1_132_4[3:9]) == []
    assert decoder.pending() == 9
    assert decoder.feed(READ_1_132_4[9:]) == [InstructionPacket(1, 2, READ_1_132_4[8:12])]
    assert decoder.pending() == 0


def test_only_version_2_is_implemented() -> None:
    with pytest.raises(ValueError, match=r"only 2\.0"):
        Decoder(version=1.0)


# Status packet fields.


def test_status_error_bits() -> None:
    assert StatusPacket(1, 0, b"").status_error is None
    assert not StatusPacket(1, 0x04, b"").alert
    alert = StatusPacket(1, 0x80 | 0x04, b"")
    assert alert.alert and alert.status_error is StatusError.DATA_RANGE
    assert StatusPacket(1, 0x80, b"").status_error is None
    unknown = StatusPacket(1, 0x09, b"").status_error
    assert unknown == 9 and unknown is not None and unknown.name == "UNKNOWN_9"


# Encoder and parser errors.


@pytest.mark.parametrize(
    "call",
    [
        lambda: p.encode_ping(253),
        lambda: p.encode_ping(-1),
        lambda: p.encode_status(BROADCAST_ID, 0),
        lambda: p.encode_status(1, 256),
        lambda: p.encode_read(1, 0x10000, 1),
        lambda: p.encode_read(1, 0, 0),
        lambda: p.encode_write(1, 0, b""),
        lambda: p.encode_factory_reset(1, 0x03),
        lambda: p.encode_clear(1, 256),
        lambda: p.encode_sync_read([], 0, 2),
        lambda: p.encode_sync_read([1, 1], 0, 2),
        lambda: p.encode_sync_read([BROADCAST_ID], 0, 2),
        lambda: p.encode_sync_write(30, 4, {31: b"\x00\x01\x02"}),
        lambda: p.encode_bulk_read([(1, 0, 2), (1, 4, 2)]),
        lambda: p.encode_bulk_write([]),
        lambda: p.encode_instruction(1, Instruction.STATUS),
        lambda: p.encode_instruction(1, Instruction.WRITE, bytes(0x10000)),
    ],
)
def test_encoders_refuse_bad_input(call: Callable[[], bytes]) -> None:
    with pytest.raises(ProtocolError):
        call()
    assert issubclass(ProtocolError, ValueError)


@st.composite
def sync_write_values(draw: st.DrawFn) -> tuple[int, int, dict[int, bytes]]:
    length = draw(st.integers(1, 6))
    block = st.binary(min_size=length, max_size=length)
    return draw(u16), length, {id: draw(block) for id in draw(id_list)}


def unique_items(value: st.SearchStrategy[Any]) -> st.SearchStrategy[list[Any]]:
    return st.lists(
        st.tuples(device_id, u16, value), min_size=1, max_size=4, unique_by=lambda i: i[0]
    )


# Each parser, its encoder, and what that encoder takes (so valid parameter blocks are drawn).
PARSERS_AND_ENCODERS: list[
    tuple[Callable[[bytes], Any], Callable[[Any], bytes], st.SearchStrategy[Any]]
] = [
    (p.parse_read_params, lambda r: p.encode_read(1, *r), st.tuples(u16, length16)),
    (p.parse_write_params, lambda r: p.encode_write(1, *r), st.tuples(u16, nonempty_payload)),
    (
        p.parse_sync_read_params,
        lambda r: p.encode_sync_read(r[2], r[0], r[1]),
        st.tuples(u16, length16, id_list),
    ),
    (p.parse_sync_write_params, lambda r: p.encode_sync_write(*r), sync_write_values()),
    (p.parse_bulk_read_params, p.encode_bulk_read, unique_items(length16)),
    (p.parse_bulk_write_params, p.encode_bulk_write, unique_items(nonempty_payload)),
    (
        p.parse_factory_reset_params,
        lambda mode: p.encode_factory_reset(1, mode),
        st.sampled_from([0x01, 0x02, 0xFF]),
    ),
    (p.parse_clear_params, lambda option: p.encode_clear(1, option), st.integers(0, 255)),
]


@st.composite
def near_valid(draw: st.DrawFn, valid: bytes) -> bytes:
    """``valid`` as it is, or with one byte changed, cut short or extended."""
    params = bytearray(valid)
    edit = draw(st.sampled_from(["none", "change", "cut", "extend"]))
    if edit == "change":
        params[draw(st.integers(0, len(params) - 1))] = draw(st.integers(0, 255))
    elif edit == "cut":
        del params[draw(st.integers(0, len(params) - 1)) :]
    elif edit == "extend":
        params += draw(st.binary(min_size=1, max_size=6))
    return bytes(params)


@pytest.mark.parametrize(("parse", "encode", "values"), PARSERS_AND_ENCODERS)
@settings(max_examples=50)
@given(data=st.data())
def test_param_parsers_accept_exactly_what_encoders_produce(
    parse: Callable[[bytes], Any],
    encode: Callable[[Any], bytes],
    values: st.SearchStrategy[Any],
    data: st.DataObject,
) -> None:
    valid = only_packet(encode(data.draw(values))).params
    assert only_packet(encode(parse(valid))).params == valid
    noise = st.lists(st.one_of(st.integers(0, 3), st.integers(0, 255)), max_size=24).map(bytes)
    params = data.draw(st.one_of(near_valid(valid), noise))
    try:  # anything else is refused with a ProtocolError, never another exception
        parsed = parse(params)
    except ProtocolError:
        return
    assert only_packet(encode(parsed)).params == params


@pytest.mark.parametrize(
    ("parse", "params"),
    [
        (p.parse_read_params, b"\x00\x00\x04"),
        (p.parse_read_params, b"\x00\x00\x00\x00"),
        (p.parse_write_params, b"\x1e\x00"),
        (p.parse_sync_read_params, b"\x1e\x00\x28\x00"),
        (p.parse_sync_read_params, b"\x1e\x00\x28\x00\x1f\x1f"),
        (p.parse_sync_read_params, b"\x1e\x00\x28\x00\xfe"),
        (p.parse_sync_write_params, b"\x1e\x00\x02\x00\x1f\x00"),
        (p.parse_bulk_read_params, b"\x1f\x1e\x00\x02"),
        (p.parse_bulk_write_params, b"\x1f\x1e\x00\x02\x00\x01"),
        (p.parse_bulk_write_params, b""),
        (p.parse_factory_reset_params, b"\x03"),
        (p.parse_clear_params, b"\x01\x44\x58\x4c"),
        (p.parse_clear_params, b"\x01\x44\x58\x4c\x23"),
    ],
)
def test_param_parsers_refuse_malformed_params(
    parse: Callable[[bytes], object], params: bytes
) -> None:
    with pytest.raises(ProtocolError):
        parse(params)


# Cross-check against ROBOTIS's own SDK, byte for byte through a real pty.


@pytest.fixture(scope="module")
def robotis() -> Iterator[tuple[Any, Any, PtyEndpoint]]:
    """ROBOTIS's packet handler and port on the client side of a pty; we hold the device side."""
    with PtyEndpoint() as device:
        port = dynamixel_sdk.PortHandler(device.path)
        assert port.openPort()
        try:
            yield dynamixel_sdk.PacketHandler(2.0), port, device
        finally:
            port.closePort()


def sent_by_robotis(device: PtyEndpoint, port: Any) -> bytes:
    """The one packet the SDK just wrote, as raw bytes.

    The SDK's read requests keep its port marked busy until it reads the reply; release it.
    """
    port.is_using = False
    decoder = Decoder()
    data = b""
    while True:
        chunk = device.read(4096, timeout=0.5)
        assert chunk, f"the SDK sent nothing after {data.hex(' ')}"
        data += chunk
        if decoder.feed(chunk):
            assert decoder.pending() == 0
            return data


SDK = settings(
    max_examples=25,
    deadline=None,  # a pty round trip on a loaded machine can take longer than 200 ms
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
# ROBOTIS's Python SDK drops its own byte stuffing on send (txPacket ignores what addStuffing
# returns), so byte-for-byte comparisons of what it sends use data without FF FF FD.
plain_payload = st.binary(min_size=1, max_size=40)


def assume_unstuffed(frame: bytes) -> bytes:
    assume(b"\xff\xff\xfd" not in frame[7:-2])
    return frame


@SDK
@given(id=target_id, address=u16, data=plain_payload)
def test_write_and_reg_write_match_robotis(
    robotis: tuple[Any, Any, PtyEndpoint], id: int, address: int, data: bytes
) -> None:
    handler, port, device = robotis
    expected = assume_unstuffed(p.encode_write(id, address, data))
    handler.writeTxOnly(port, id, address, len(data), list(data))
    assert sent_by_robotis(device, port) == expected
    handler.regWriteTxOnly(port, id, address, len(data), list(data))
    assert sent_by_robotis(device, port) == p.encode_reg_write(id, address, data)


@SDK
@given(id_list, u16, st.integers(1, 8), st.data())
def test_sync_read_and_sync_write_match_robotis(
    robotis: tuple[Any, Any, PtyEndpoint],
    ids: list[int],
    address: int,
    length: int,
    data: st.DataObject,
) -> None:
    handler, port, device = robotis
    expected = assume_unstuffed(p.encode_sync_read(ids, address, length))
    handler.syncReadTx(port, address, length, ids, len(ids), False)
    assert sent_by_robotis(device, port) == expected
    block = st.binary(min_size=length, max_size=length)
    data_by_id = {id: data.draw(block) for id in ids}
    expected = assume_unstuffed(p.encode_sync_write(address, length, data_by_id))
    param = [byte for id, block_data in data_by_id.items() for byte in (id, *block_data)]
    handler.syncWriteTxOnly(port, address, length, param, len(param))
    assert sent_by_robotis(device, port) == expected


@SDK
@given(
    st.lists(
        st.tuples(device_id, u16, nonempty_payload),
        min_size=1,
        max_size=6,
        unique_by=lambda i: i[0],
    )
)
def test_bulk_read_and_bulk_write_match_robotis(
    robotis: tuple[Any, Any, PtyEndpoint], items: list[tuple[int, int, bytes]]
) -> None:
    handler, port, device = robotis
    reads = [(id, address, len(data)) for id, address, data in items]
    expected_read = assume_unstuffed(p.encode_bulk_read(reads))
    expected_write = assume_unstuffed(p.encode_bulk_write(items))
    param = list(expected_read[8:-2])
    handler.bulkReadTx(port, param, len(param), False)
    assert sent_by_robotis(device, port) == expected_read
    param = [
        byte
        for id, address, data in items
        for byte in (id, *address.to_bytes(2, "little"), *len(data).to_bytes(2, "little"), *data)
    ]
    handler.bulkWriteTxOnly(port, param, len(param))
    assert sent_by_robotis(device, port) == expected_write


def test_broadcast_instructions_match_robotis(robotis: tuple[Any, Any, PtyEndpoint]) -> None:
    handler, port, device = robotis
    handler.readTx(port, 37, 30, 40)
    assert sent_by_robotis(device, port) == p.encode_read(37, 30, 40)
    handler.action(port, BROADCAST_ID)
    assert sent_by_robotis(device, port) == p.encode_action(BROADCAST_ID)
    handler.reboot(port, BROADCAST_ID)
    assert sent_by_robotis(device, port) == p.encode_reboot(BROADCAST_ID)
    handler.clearMultiTurn(port, BROADCAST_ID)
    assert sent_by_robotis(device, port) == p.encode_clear(BROADCAST_ID)
    for mode in (0x01, 0x02, 0xFF):
        handler.factoryReset(port, BROADCAST_ID, mode)
        assert sent_by_robotis(device, port) == p.encode_factory_reset(BROADCAST_ID, mode)


def test_robotis_unstuffed_send_is_rejected_not_misread(
    robotis: tuple[Any, Any, PtyEndpoint],
) -> None:
    handler, port, device = robotis
    handler.writeTxOnly(port, 1, 0x0100, 3, [0xFF, 0xFF, 0xFD])
    raw = sent_by_robotis(device, port)
    assert raw != p.encode_write(1, 0x0100, b"\xff\xff\xfd")
    assert Decoder().feed(raw) == [Rejected(RejectReason.BAD_STUFFING, raw)]


@SDK
@given(id=device_id, error=st.integers(0, 255), params=nonempty_payload)
def test_robotis_reads_our_status_packets(
    robotis: tuple[Any, Any, PtyEndpoint], id: int, error: int, params: bytes
) -> None:
    handler, port, device = robotis
    frame = p.encode_status(id, error, params)
    # ROBOTIS's removeStuffing compacts the packet in place and looks back into what it has
    # already moved, so after a stuffed FF FF FD some payloads lose a byte (e.g. FF FF FD
    # FF FD FD); what its own unstuffing cannot read is left out. Ours reads them all.
    assume(handler.removeStuffing(list(frame))[9 : 9 + len(params)] == list(params))
    assert only_packet(frame) == StatusPacket(id, error, params)
    handler.readTx(port, id, 30, len(params))
    assert sent_by_robotis(device, port) == p.encode_read(id, 30, len(params))
    device.write(frame)
    data, result, received_error = handler.readRx(port, id, len(params))
    assert result == dynamixel_sdk.COMM_SUCCESS
    assert (bytes(data), received_error) == (params, error)


# Literal wire values (ROBOTIS e-manual, Protocol 2.0,
# https://emanual.robotis.com/docs/en/dxl/protocol2/): the emulator shares these enums, so
# only numbers written here catch a renumbered code.

EMANUAL_STATUS_ERRORS = [
    (0x01, "RESULT_FAIL"),  # "Result Fail: Failed to process the sent Instruction Packet"
    (0x02, "INSTRUCTION"),  # "Instruction Error: An undefined Instruction has been used" ...
    (0x03, "CRC"),  # "CRC Error: The CRC of the sent Packet does not match"
    (0x04, "DATA_RANGE"),  # "Data Range Error: Data to be written ... outside of the range"
    (0x05, "DATA_LENGTH"),  # "Data Length Error: ... data shorter than the required length"
    (0x06, "DATA_LIMIT"),  # "Data Limit Error: Data to be written ... is too large"
    (0x07, "ACCESS"),  # "Access Error: ... write to a Read Only address" or undefined one
]

EMANUAL_INSTRUCTIONS = [
    (0x01, "PING"), (0x02, "READ"), (0x03, "WRITE"), (0x04, "REG_WRITE"), (0x05, "ACTION"),
    (0x06, "FACTORY_RESET"), (0x08, "REBOOT"), (0x10, "CLEAR"), (0x55, "STATUS"),
    (0x82, "SYNC_READ"), (0x83, "SYNC_WRITE"), (0x8A, "FAST_SYNC_READ"), (0x92, "BULK_READ"),
    (0x93, "BULK_WRITE"),
]  # fmt: skip


@pytest.mark.parametrize(("code", "name"), EMANUAL_STATUS_ERRORS)
def test_status_error_codes_are_the_emanuals_wire_values(code: int, name: str) -> None:
    assert StatusError[name] == code
    # On the wire: a status packet from id 1 with this ERR byte, with and without the alert.
    frame = bytes([0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, code])
    frame += p.crc16(frame).to_bytes(2, "little")
    packet = only_packet(frame)
    assert isinstance(packet, StatusPacket) and packet.status_error is StatusError[name]
    assert p.encode_status(1, code | 0x80)[8] == code | 0x80


def test_every_status_error_code_is_in_the_table() -> None:
    assert {(int(e), e.name) for e in StatusError} == set(EMANUAL_STATUS_ERRORS)
    assert {(int(i), i.name) for i in Instruction} == set(EMANUAL_INSTRUCTIONS)


@pytest.mark.parametrize(("code", "name"), EMANUAL_INSTRUCTIONS)
def test_instruction_bytes_are_the_emanuals_wire_values(code: int, name: str) -> None:
    assert Instruction[name] == code


def test_emanual_write_and_status_vectors() -> None:
    """The e-manual's WRITE example (id 1, 512 to address 116) and its PING reply."""
    write = bytes.fromhex("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89")
    assert p.encode_write(1, 116, (512).to_bytes(4, "little")) == write
    assert p.parse_write_params(only_instruction(write).params) == (116, bytes([0, 2, 0, 0]))
    pong = bytes.fromhex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    assert p.encode_status(1, 0, bytes.fromhex("06 04 26")) == pong
    assert only_packet(pong) == StatusPacket(1, 0, bytes.fromhex("06 04 26"))


def test_constants_are_the_emanuals_numbers() -> None:
    assert (p.HEADER, p.BROADCAST_ID, p.MAX_ID, p.ALERT_BIT) == (
        b"\xff\xff\xfd\x00", 254, 252, 128,
    )  # fmt: skip
    assert p.CLEAR_KEY == b"\x44\x58\x4c\x22"  # "DXL\"" in ASCII
    assert p.DEFAULT_MAX_PACKET_SIZE == 1024 and Decoder().max_packet_size == 1024
    assert p.PROTOCOL_VERSION == 2.0
    assert Decoder(version=2.0).feed(PING_1) == [InstructionPacket(1, Instruction.PING, b"")]


def test_a_decoder_too_small_for_a_ping_is_refused() -> None:
    """The smallest packet is a PING: header 4, id 1, length 2, instruction 1, CRC 2 = 10."""
    for size in (5, 9):
        with pytest.raises(ValueError, match="cannot hold any packet"):
            Decoder(max_packet_size=size)
    smallest = Decoder(max_packet_size=10)
    assert smallest.feed(PING_1) == [InstructionPacket(1, Instruction.PING, b"")]
    pong = p.encode_status(1, 0)  # 11 bytes: one too many
    events = smallest.feed(pong)
    assert all(isinstance(e, Rejected) for e in events)
    assert events[0] == Rejected(RejectReason.BAD_LENGTH, pong[:7])


def test_parse_frame_checks_one_whole_frame_anywhere_in_a_buffer() -> None:
    ping = InstructionPacket(1, Instruction.PING, b"")
    assert p.parse_frame(PING_1) == ping
    assert p.parse_frame(bytearray(b"\x00\x01" + PING_1 + b"\xff"), 2, 12) == ping
    assert p.parse_frame(PING_1[:-1] + b"\x4f") is RejectReason.BAD_CRC
    # A status packet needs its ERR byte: FF FF FD 00 | 01 | 03 00 | 55 | CRC.
    no_error = bytes.fromhex("FF FF FD 00 01 03 00 55")
    no_error += p.crc16(no_error).to_bytes(2, "little")
    assert p.parse_frame(no_error) is RejectReason.BAD_LENGTH
    # FF FF FD without its stuffing byte, under a valid CRC.
    unstuffed = bytes.fromhex("FF FF FD 00 01 07 00 55 00 FF FF FD")
    unstuffed += p.crc16(unstuffed).to_bytes(2, "little")
    assert p.parse_frame(unstuffed) is RejectReason.BAD_STUFFING
    pong = p.encode_status(7, 0x84, b"\x01\x02")
    assert p.parse_frame(b"\xfd" + pong, 1) == StatusPacket(7, 0x84, b"\x01\x02")

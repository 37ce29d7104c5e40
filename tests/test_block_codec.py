"""The control table's compiled block codec (``Block.codec``) equals its plain methods."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rh8d.control_table import ACTUATOR, ACTUATOR_STATE_BLOCK, compile_block, plan_block
from rh8d.protocol import BROADCAST_ID, Instruction, encode_instruction, encode_sync_write

A = ACTUATOR


def test_a_blocks_codec_is_compiled_once_and_kept() -> None:
    assert ACTUATOR_STATE_BLOCK.codec is ACTUATOR_STATE_BLOCK.codec
    assert ACTUATOR_STATE_BLOCK.codec.block is ACTUATOR_STATE_BLOCK
    assert ACTUATOR_STATE_BLOCK.codec.extract != ACTUATOR_STATE_BLOCK.extract  # compiled
    plain = ACTUATOR_STATE_BLOCK.plain_codec
    assert (plain.extract, plain.pack) == (ACTUATOR_STATE_BLOCK.extract,
                                            ACTUATOR_STATE_BLOCK.pack)
    assert plain.rows({31: {}}) is None


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_compiled_extract_equals_the_control_tables(data: st.DataObject) -> None:
    registers = data.draw(st.lists(st.sampled_from(list(A.values())), min_size=1, unique=True))
    block = plan_block(registers)
    raw = data.draw(st.binary(min_size=block.length, max_size=block.length))
    assert compile_block(block).extract(raw) == block.extract(raw)
    with pytest.raises(ValueError):
        compile_block(block).extract(raw + b"\x00")


_WRITABLE_RUNS = [[A[n] for n in names] for names in (
    ("goal_position", "goal_speed", "torque_limit"), ("d_gain", "i_gain", "p_gain"),
    ("overload_threshold",), ("goal_speed", "torque_limit"), ("torque_limit", "present_position"),
    ("goal_position", "torque_limit"))]  # the last two: read-only and a gap, refused


def _outcome(pack: Callable[[dict[str, int]], bytes], values: dict[str, int]) -> object:
    try:
        return pack(values)
    except (ValueError, TypeError) as exc:
        return type(exc), str(exc)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_compiled_pack_equals_the_control_tables(data: st.DataObject) -> None:
    """Same bytes for good values, the same error for bad ones (out of range, missing, extra)."""
    block = plan_block(data.draw(st.sampled_from(_WRITABLE_RUNS)))
    names = [r.name for r in block.registers]
    raw = st.integers(-5, 70000) | st.sampled_from([0, 4095, 1023])
    values = {n: data.draw(raw) for n in names}
    if data.draw(st.booleans()):
        del values[names[0]]
    if data.draw(st.booleans()):
        values["moving"] = 1
    assert _outcome(compile_block(block).pack, values) == _outcome(block.pack, values)


def test_only_tiled_writable_blocks_get_a_compiled_pack() -> None:
    goal = plan_block(_WRITABLE_RUNS[0])
    assert compile_block(goal).pack != goal.pack
    for refused in (plan_block(_WRITABLE_RUNS[-2]), plan_block(_WRITABLE_RUNS[-1])):
        assert compile_block(refused).pack == refused.pack
        assert compile_block(refused).rows({31: {r.name: 0 for r in refused.registers}}) is None


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_compiled_sync_write_rows_equal_the_codecs_packet(data: st.DataObject) -> None:
    """A SYNC_WRITE from ``rows`` is byte for byte the codec's ``encode_sync_write`` of the
    control table's ``pack``; rows refuse (None) whatever the plain path would refuse."""
    block = plan_block(data.draw(st.sampled_from(_WRITABLE_RUNS[:-2])))
    names = [r.name for r in block.registers]
    raw = st.integers(-5, 70000) | st.sampled_from([0, 4095, 1023, 0xFD, 0xFF])
    valid = data.draw(st.booleans())
    ids = data.draw(st.lists(st.integers(0, 252) if valid else st.integers(-1, 255),
                             min_size=1 if valid else 0, max_size=10, unique=True))
    values = {id: {n: data.draw(st.integers(*r.range) if valid else raw)
                   for n, r in zip(names, block.registers, strict=True)} for id in ids}
    if not valid:  # also what only the types or the keys make wrong
        for row in values.values():
            odd = data.draw(st.sampled_from(["none", "float", "missing", "extra"]))
            if odd == "float":
                row[names[-1]] = 1.0
            elif odd == "missing":
                del row[names[0]]
            elif odd == "extra":
                row["moving"] = 0
    params = compile_block(block).rows(values)

    def plain() -> object:
        packed = {id: block.pack(row) for id, row in values.items()}
        return encode_sync_write(block.address, block.length, packed)

    if valid:
        assert params is not None  # the usual case takes the fast path
    if params is not None:
        assert encode_instruction(BROADCAST_ID, Instruction.SYNC_WRITE, params) == plain()
    else:
        with pytest.raises((ValueError, TypeError)):
            plain()


def test_rows_refuse_a_row_with_a_name_too_many_or_too_few_or_a_value_no_int() -> None:
    rows = plan_block(_WRITABLE_RUNS[0]).codec.rows
    good = {"goal_position": 100, "goal_speed": 0, "torque_limit": 1023}
    assert rows({31: good, 32: dict(good)}) is not None
    for bad in ({**good, "moving": 0}, {"goal_position": 100, "goal_speed": 0},
                {**good, "torque_limit": 1023.0}, {**good, "goal_speed": -1}):
        assert rows({31: good, 32: bad}) is None
    assert rows({253: good}) is None and rows({-1: good}) is None and rows({}) is None

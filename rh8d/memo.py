"""A bounded memo of a pure function's results: a bus hears the same few packets frame after
frame, so their CRCs, parses and encodings are worked out once, and a memo that fills up is
emptied rather than grown."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TypeVar

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


def remembered(memo: dict[K, V], key: K, compute: Callable[[K], V], limit: int) -> V:
    """``compute(key)``, kept in ``memo`` for the next call with an equal key; a memo holding
    ``limit`` results is emptied before a new one goes in. An error ``compute`` raises is
    raised, never kept, and ``compute`` must not return None (None means not yet known)."""
    value = memo.get(key)
    if value is None:
        if len(memo) >= limit:
            memo.clear()
        value = memo[key] = compute(key)
    return value

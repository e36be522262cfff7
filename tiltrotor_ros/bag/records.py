"""The reader's two inner loops, compiled with numba: framing a chunk's records, and reading
the numbers of messages of one fixed layout.

A chunk holds thousands of records (a 1 MiB chunk of a flight: about 3,400 messages); finding
them is a walk from one record's length to the next, which Python does at about 3 µs a record
and numpy cannot do at all. ``walk`` runs that loop compiled (``nogil``: the chunk threads of
the reader walk while the main thread decodes) and returns every record's opcode, body and, for
messages, channel id and log time, as arrays; the reader turns them into the same schemas,
channels and messages as ``reader._chunk_records``, with the same errors in the same order.

``extract`` is ``layouts.Layout.matches`` and ``Layout.read`` for numbers that are float64 (and
stamps of int32 seconds and uint32 nanoseconds), in one pass over the messages where they lie
in the chunk: no copy of the messages, no per-row loop of numpy's (which costs more than the
few bytes each row holds). Both are the numpy code's exact results (tests hold them so).

Without numba (or with ``NUMBA_DISABLE_JIT=1``) ``walker()`` and ``extractor()`` are None and
the reader reads record by record in Python and decodes with numpy.
"""

from __future__ import annotations

import sys
from functools import cache
from typing import Any

import numpy as np

from ..core import jit

CUT_SHORT, PAST_END, SHORT_MESSAGE = 1, 2, 3  # error codes of ``walk``
MESSAGE = 0x05


def _walk(u8, pos, size, ops, starts, lengths, cids, logs):  # pragma: no cover - compiled
    """Frame the records in ``u8[pos:size]``; with output arrays of length 0, only count them.
    Returns (records, error code, where the walk stopped). A message's body is given from its
    data (after channel id, sequence and the two times); any other record's whole."""
    i = 0
    fill = len(ops) > 0
    while pos < size:
        if size - pos < 9:
            return i, 1, pos
        n = 0
        for k in range(8):
            n |= np.int64(u8[pos + 1 + k]) << np.int64(8 * k)
        if n < 0 or n > size - pos - 9:  # (n < 0: a length of 2**63 or more)
            return i, 2, pos
        op = u8[pos]
        if op == 5 and n < 22:
            return i, 3, pos
        if fill:
            ops[i] = op
            if op == 5:
                starts[i] = pos + 31
                lengths[i] = n - 22
                cids[i] = np.int64(u8[pos + 9]) | (np.int64(u8[pos + 10]) << np.int64(8))
                t = 0
                for k in range(8):
                    t |= np.int64(u8[pos + 15 + k]) << np.int64(8 * k)
                logs[i] = t
            else:
                starts[i] = pos + 9
                lengths[i] = n
        i += 1
        pos += 9 + n
    return i, 0, pos


@cache
def walker() -> Any:
    """The compiled ``_walk`` (loaded from numba's cache after the first run), or None without
    the JIT."""
    numba = jit.load()
    if numba is None:
        return None
    return numba.njit(cache=True, nogil=True, error_model="numpy")(_walk)


def walk(
    u8: np.ndarray, pos: int = 0, size: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int]:
    """(opcodes, body starts, body lengths, channel ids, log times [ns], error code, error
    position) of the records in ``u8[pos:size]`` (see ``_walk``; offsets in ``u8``), with the
    compiled walker."""
    fn = walker()
    size = len(u8) if size is None else size
    none = np.empty(0, dtype=np.int64)
    count, _, _ = fn(u8, pos, size, none.astype(np.uint8), none, none, none, none)
    ops = np.empty(count, dtype=np.uint8)
    starts, lengths, cids, logs = (np.zeros(count, dtype=np.int64) for _ in range(4))
    count, err, at = fn(u8, pos, size, ops, starts, lengths, cids, logs)
    return ops, starts, lengths, cids, logs, int(err), int(at)


F64, I32, U32 = 0, 1, 2  # what ``extract`` reads at an offset


def _extract(
    u8, starts, runs, ref, offs, kinds, sec_at, nsec_at, out, stamps, ok
):  # pragma: no cover
    """For each message starting at ``starts[i]``: whether its bytes in each run [a, b) of
    ``runs`` equal ``ref``'s (``ok[i]``), and if so the numbers at ``offs`` (``kinds``: F64,
    I32, U32) into ``out[i]`` and, with ``sec_at`` >= 0, the stamp [ns] into ``stamps[i]``.
    Returns how many are ok. Numbers are put together from their little-endian bytes (a
    float64's bits go through a one-element buffer seen as both integer and float); indices are
    unsigned (numba then drops its negative-index checks and vectorizes the comparisons)."""
    m, r, k = len(starts), len(runs), len(offs)
    bits = np.zeros(1, dtype=np.uint64)
    as_float = bits.view(np.float64)
    eight = np.uint64(8)
    good = 0
    for i in range(m):
        s = np.uint64(starts[i])
        diff = np.uint8(0)
        for j in range(r):
            for t in range(np.uint64(runs[j, 0]), np.uint64(runs[j, 1])):
                diff |= u8[s + t] ^ ref[t]
        same = diff == 0
        ok[i] = same
        if not same:
            continue
        good += 1
        for j in range(k):
            o = s + np.uint64(offs[j])
            if kinds[j] == 0:
                v = np.uint64(0)
                for b in range(eight):
                    v |= np.uint64(u8[o + b]) << (eight * b)
                bits[0] = v
                out[i, j] = as_float[0]
            else:
                w = np.uint64(0)
                for b in range(np.uint64(4)):
                    w |= np.uint64(u8[o + b]) << (eight * b)
                x = np.int64(w)
                if kinds[j] == 1 and x >= 2147483648:
                    x -= 4294967296
                out[i, j] = x
        if sec_at >= 0:
            sec = np.uint64(0)
            nsec = np.uint64(0)
            o, p = s + np.uint64(sec_at), s + np.uint64(nsec_at)
            for b in range(np.uint64(4)):
                sec |= np.uint64(u8[o + b]) << (eight * b)
                nsec |= np.uint64(u8[p + b]) << (eight * b)
            x = np.int64(sec)
            if x >= 2147483648:
                x -= 4294967296
            stamps[i] = x * 1_000_000_000 + np.int64(nsec)
    return good


@cache
def extractor() -> Any:
    """The compiled ``_extract``, or None without the JIT (or on a big-endian machine: the
    messages are little-endian CDR and the loop reads native numbers)."""
    numba = jit.load()
    if numba is None or sys.byteorder != "little":
        return None
    return numba.njit(cache=True, nogil=True, error_model="numpy")(_extract)

"""Read a flight back from a bag (a rosbag2 directory or a bare ``.mcap``), without ROS.

``scan_bag`` reads the MCAP file record by record and checks what it reads: every record's
framing against the record's own fields, every chunk's decompression, size and CRC. Damage costs
only what it touches:

* a bag cut short (no footer; a partial last record) is read up to its last complete record and
  marked ``truncated``;
* a damaged chunk (CRC mismatch, failed decompression, a record length that disagrees with the
  chunk's fields) or any other stretch that does not parse is skipped and recorded as a ``Skip``
  naming its offset and how many messages it held; reading goes on with the next record, found
  through the summary's chunk index when there is one, else by a forward scan for the next record
  that parses. Such a bag is ``corrupt``;
* messages on a channel id that no channel record declares, duplicated chunks, and messages that
  do not decode (``read_flight``) are skipped and recorded the same way.

A missing file, one that is not MCAP, a foreign profile, or a bag without the messages the
evaluation needs raises ``BagError`` with a one-line message.
"""

from __future__ import annotations

import mmap
import re
import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.opcode import Opcode as Op
from mcap.records import Channel, Schema

from msgs_schema import contract as C
from msgs_schema import messages as M
from msgs_schema.cdr import CdrError

MAGIC = b"\x89MCAP0\r\n"
_REC = struct.Struct("<BQ")  # record: opcode, body length [bytes]
_MSG = struct.Struct("<HIQQ")  # message: channel id, sequence, log time [ns], publish time [ns]
_FOOTER = 9 + 20  # footer record size [bytes]
_MAX_CHUNK = 1 << 30  # largest uncompressed chunk believed [bytes]
_PIECE = 1 << 20  # decompression step when a zstd frame does not state its size [bytes]
_KNOWN = frozenset(int(op) for op in Op)
# Opcodes a resync may land on: records with enough structure that a run of damaged or compressed
# bytes does not pass for one, followed by another (not Message, which has none).
_RESYNC = re.compile(b"[\x02-\x04\x06-\x0f]")
# Records that never hold messages: a damaged one of these costs none.
_NO_MESSAGES = frozenset(_KNOWN - {Op.CHUNK, Op.MESSAGE})


class BagError(ValueError):
    """A bag that cannot be evaluated; the message is one line."""


class _Bad(Exception):
    """A record that does not parse; the message says why, as one phrase."""


def _messages_text(n: int | None) -> str:
    if n is None:
        return "an unknown number of messages"
    return "no messages" if n == 0 else f"{n} message{'s' if n != 1 else ''}"


@dataclass
class Skip:
    """A part of a bag that could not be read.

    ``what`` names the part; ``offset`` and ``length`` say where it lies, in bytes from the start
    of the file (``offset`` is None for parts that are not one place, e.g. undecodable messages);
    ``messages`` is how many messages it held (None: unknown); ``reason`` says why it was skipped.
    """

    what: str
    offset: int | None
    length: int
    reason: str
    messages: int | None = 0

    def describe(self) -> str:
        """One line: what was skipped, where, how many messages it held, and why."""
        where = "" if self.offset is None else f" at offset {self.offset}"
        return f"skipped {self.what}{where} ({_messages_text(self.messages)}): {self.reason}"

    def as_dict(self) -> dict[str, Any]:
        return {"what": self.what, "offset": self.offset, "length": self.length,
                "messages": self.messages, "reason": self.reason}  # fmt: skip


def bag_status(skipped: list[Skip], truncated: bool) -> str:
    """``corrupt`` when something was skipped, else ``truncated`` when the file was cut short,
    else ``ok``."""
    return "corrupt" if skipped else ("truncated" if truncated else "ok")


def skipped_messages(skipped: list[Skip]) -> tuple[int, bool]:
    """(messages known to be lost, whether some part held an unknown number more)."""
    return sum(s.messages or 0 for s in skipped), any(s.messages is None for s in skipped)


@dataclass
class BagContents:
    """Everything readable in one MCAP file, ids as in the file."""

    path: Path
    profile: str | None  # the header's; None when the header record is damaged
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[tuple[int, int, bytes]]  # (channel id, log time [ns], CDR data), file order
    metadata: dict[str, dict[str, str]]
    chunks: int  # chunks read intact
    indexed_chunks: int | None  # chunks the summary lists; None without a usable summary
    skipped: list[Skip]
    truncated: bool  # the file was cut short (no footer)

    @property
    def status(self) -> str:
        return bag_status(self.skipped, self.truncated)

    def type_of(self, channel_id: int) -> str:
        """Message type (schema name) of a channel; "" when its schema is unknown."""
        schema = self.schemas.get(self.channels[channel_id].schema_id)
        return schema.name if schema else ""

    def by_channel(self) -> dict[int, list[tuple[int, bytes]]]:
        """Messages per channel id: [(log time [ns], data)] in file order."""
        out: dict[int, list[tuple[int, bytes]]] = {cid: [] for cid in self.channels}
        for cid, t, data in self.messages:
            out[cid].append((t, data))
        return out

    def warnings(self) -> list[str]:
        """One line per skipped part, naming the file."""
        return [f"{self.path}: {s.describe()}" for s in self.skipped]


@dataclass
class Flight:
    """Time histories from a bag, one row per stamp of ``odom`` (seconds, SI units)."""

    path: Path
    truncated: bool
    counts: dict[str, int]
    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    velocity_body: np.ndarray
    rates_body: np.ndarray
    reference: np.ndarray  # [N, 4 axes (x, y, z, yaw), 4 derivatives]; NaN where missing
    rotor_speed: np.ndarray  # from rotor_state [N, 4]; NaN where missing
    tilt: np.ndarray
    tilt_rate: np.ndarray
    rotor_cmd: np.ndarray
    tilt_setpoint: np.ndarray  # from tilt_setpoint [N, 4] rad
    tilt_setpoint_rate: np.ndarray  # [N, 4] rad/s
    status: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    raw_odom: list[bytes] = field(default_factory=list, repr=False)
    skipped: list[Skip] = field(default_factory=list)  # what could not be read (corrupt parts)

    @property
    def steps(self) -> int:
        return len(self.t)

    @property
    def corrupt(self) -> bool:
        return bool(self.skipped)

    @property
    def bag_status(self) -> str:
        """``ok`` | ``truncated`` (cut short) | ``corrupt`` (parts skipped, see ``skipped``)."""
        return bag_status(self.skipped, self.truncated)

    @property
    def warnings(self) -> list[str]:
        """One line per skipped part, naming the file."""
        return [f"{self.path}: {s.describe()}" for s in self.skipped]


def mcap_file(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if not files:
            raise BagError(f"{p}: directory holds no .mcap file")
        return files[0]
    return p


# ---- record parsing ---------------------------------------------------------------------------


class _Cursor:
    """Reads the little-endian fields of one record body ``buf[pos:end]``; raises ``_Bad``."""

    __slots__ = ("buf", "end", "pos")

    def __init__(self, buf: Any, pos: int, end: int) -> None:
        self.buf, self.pos, self.end = buf, pos, end

    def _fixed(self, fmt: str, n: int) -> int:
        if self.end - self.pos < n:
            raise _Bad("a field runs past the end of its record")
        v = struct.unpack_from(fmt, self.buf, self.pos)[0]
        self.pos += n
        return v

    def u8(self) -> int:
        return self._fixed("<B", 1)

    def u16(self) -> int:
        return self._fixed("<H", 2)

    def u32(self) -> int:
        return self._fixed("<I", 4)

    def u64(self) -> int:
        return self._fixed("<Q", 8)

    def skip(self, n: int) -> int:
        """Step over ``n`` bytes; returns where they start."""
        if self.end - self.pos < n:
            raise _Bad("a field runs past the end of its record")
        start = self.pos
        self.pos += n
        return start

    def data(self, n: int) -> bytes:
        start = self.skip(n)
        return bytes(self.buf[start : self.pos])

    def text(self) -> str:
        try:
            return self.data(self.u32()).decode("utf-8")
        except UnicodeDecodeError:
            raise _Bad("a string is not UTF-8") from None

    def strings(self) -> dict[str, str]:
        """A map<string, string> with its byte length in front."""
        n = self.u32()
        stop = self.pos + n
        if stop > self.end:
            raise _Bad("a field runs past the end of its record")
        outer, self.end = self.end, stop  # the strings must end with the map
        out: dict[str, str] = {}
        try:
            while self.pos < stop:
                key = self.text()
                out[key] = self.text()
        finally:
            self.end = outer
        return out

    def table(self, entry: int) -> list[tuple[int, int]]:
        """A map<uint16, uint64> (``entry`` = 10 bytes an entry) with its byte length in front."""
        n = self.u32()
        if n % entry:
            raise _Bad("a map's length is not a whole number of entries")
        start = self.skip(n)
        return [struct.unpack_from("<HQ", self.buf, start + i) for i in range(0, n, entry)]

    def done(self) -> None:
        if self.pos != self.end:
            raise _Bad("the record's length disagrees with its fields")


@dataclass(frozen=True)
class _ChunkHead:
    start: int  # message start time [ns]
    end: int  # message end time [ns]
    size: int  # uncompressed size [bytes]
    crc: int  # CRC32 of the uncompressed data; 0: none
    compression: str
    data: int  # offset of the compressed data
    length: int  # compressed size [bytes]


def _parse(op: int, c: _Cursor) -> Any:
    """Parse (and check) one record body; returns what the scan uses of it, else None."""
    if op == Op.CHUNK:
        start, end, size, crc = c.u64(), c.u64(), c.u64(), c.u32()
        compression = c.text()
        n = c.u64()
        head = _ChunkHead(start, end, size, crc, compression, c.skip(n), n)
    elif op == Op.MESSAGE_INDEX:
        channel, n = c.u16(), c.u32()
        if n % 16:
            raise _Bad("a message index's length is not a whole number of entries")
        c.skip(n)
        head = (channel, n // 16)
    elif op == Op.MESSAGE:
        channel, _, log_time, _ = c.u16(), c.u32(), c.u64(), c.u64()
        head = (channel, log_time, c.data(c.end - c.pos))
    elif op == Op.SCHEMA:
        sid, name, encoding = c.u16(), c.text(), c.text()
        if sid == 0:
            raise _Bad("schema id 0 is reserved")
        head = Schema(id=sid, name=name, encoding=encoding, data=c.data(c.u32()))
    elif op == Op.CHANNEL:
        cid, sid, topic, encoding = c.u16(), c.u16(), c.text(), c.text()
        head = Channel(id=cid, topic=topic, message_encoding=encoding, metadata=c.strings(),
                       schema_id=sid)  # fmt: skip
    elif op == Op.METADATA:
        head = (c.text(), c.strings())
    elif op == Op.HEADER:
        head = (c.text(), c.text())
    elif op == Op.CHUNK_INDEX:
        c.skip(16)  # message start and end time
        offset, length, offsets = c.u64(), c.u64(), dict(c.table(10))
        c.u64()  # message index length
        c.text()  # compression
        c.skip(16)  # compressed and uncompressed size
        head = (offset, length, offsets)
    elif op == Op.FOOTER:
        head = (c.u64(), c.u64(), c.u32())
    else:
        head = None
        _check_other(op, c)
    c.done()
    return head


def _check_other(op: int, c: _Cursor) -> None:
    """Check the fields of a record the scan does not use (so that its length is believed)."""
    if op == Op.ATTACHMENT:
        c.skip(16)  # log and create time
        c.text()  # name
        c.text()  # media type
        c.skip(c.u64())  # data
        c.skip(4)  # CRC
    elif op == Op.ATTACHMENT_INDEX:
        c.skip(40)  # offset, length, log time, create time, data size
        c.text()  # name
        c.text()  # media type
    elif op == Op.STATISTICS:
        c.skip(42)  # counts (messages, schemas, channels, attachments, metadata, chunks), times
        c.table(10)  # messages per channel
    elif op == Op.METADATA_INDEX:
        c.skip(16)  # offset, length
        c.text()  # name
    elif op == Op.SUMMARY_OFFSET:
        c.skip(17)  # group opcode, start, length
    elif op == Op.DATA_END:
        c.skip(4)  # data section CRC
    else:  # rosbag2 writes no user-defined records: an unknown opcode is damage
        raise _Bad(f"unknown record opcode 0x{op:02x}")


def _chunk_records(raw: bytes) -> tuple[list[Schema], list[Channel], list[tuple[int, int, bytes]]]:
    """The schemas, channels and messages (channel id, log time [ns], data) in a chunk's
    uncompressed data; raises ``_Bad`` if any record in it does not parse."""
    schemas: list[Schema] = []
    channels: list[Channel] = []
    msgs: list[tuple[int, int, bytes]] = []
    rec, msg, append = _REC.unpack_from, _MSG.unpack_from, msgs.append
    pos, size = 0, len(raw)
    while pos < size:
        if size - pos < 9:
            raise _Bad("a record inside the chunk is cut short")
        op, n = rec(raw, pos)
        body, end = pos + 9, pos + 9 + n
        if end > size:
            raise _Bad("a record inside the chunk runs past its end")
        if op == Op.MESSAGE:
            if n < 22:
                raise _Bad("a message record inside the chunk is too short")
            cid, _, log_time, _ = msg(raw, body)
            append((cid, log_time, raw[body + 22 : end]))
        elif op == Op.SCHEMA or op == Op.CHANNEL:
            rec_ = _parse(op, _Cursor(raw, body, end))
            (schemas if op == Op.SCHEMA else channels).append(rec_)
        pos = end
    return schemas, channels, msgs


# ---- the scan ---------------------------------------------------------------------------------


class _Scan:
    """One pass over an MCAP file held in ``buf`` (see ``scan_bag``)."""

    def __init__(self, path: Path, buf: Any) -> None:
        self.path, self.buf, self.size = path, buf, len(buf)
        self.skipped: list[Skip] = []
        self.profile: str | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.summary_schemas: dict[int, Schema] = {}
        self.summary_channels: dict[int, Channel] = {}
        self.messages: list[tuple[int, int, bytes]] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.chunks = 0
        self.index: dict[int, tuple[int, dict[int, int]]] = {}  # chunk offset -> length, indexes
        self.footer = False  # the file ends with a footer and the closing magic
        self.first_seen: dict[int, int] = {}  # channel id -> offset of the first record using it
        self.fingerprints: dict[tuple[int, int, int, int], int] = {}  # chunk -> its offset
        self.expect: dict[int, int] = {}  # message index entries still due for the last chunk
        self.pending: Skip | None = None  # a skip whose following index records give its count
        self._zstd = zstandard.ZstdDecompressor()

    # -- framing --

    def _cut_plausible(self, pos: int) -> bool:
        """A record at ``pos`` running past the end of the file: was the file cut inside it
        (rather than its length damaged)? Checked against the fields that made it to disk."""
        op, n = _REC.unpack_from(self.buf, pos)
        if op not in _KNOWN or self.footer:
            return False
        have = self.size - pos - 9
        if op == Op.CHUNK and have >= 32:
            clen = struct.unpack_from("<I", self.buf, pos + 9 + 28)[0]
            if have >= 40 + clen:
                inner = struct.unpack_from("<Q", self.buf, pos + 9 + 32 + clen)[0]
                return inner == n - (40 + clen)
            return clen <= 64
        if op == Op.MESSAGE_INDEX and have >= 6:
            return struct.unpack_from("<I", self.buf, pos + 9 + 2)[0] == n - 6
        return True

    def _valid_at(self, pos: int, stop: int) -> bool:
        """A whole record that parses lies at ``pos``, ending at or before ``stop``."""
        if stop - pos < 9:
            return False
        op, n = _REC.unpack_from(self.buf, pos)
        if op not in _KNOWN or pos + 9 + n > stop:
            return False
        try:
            _parse(op, _Cursor(self.buf, pos + 9, pos + 9 + n))
        except _Bad:
            return False
        return True

    def _continues(self, pos: int, stop: int) -> bool:
        """What follows a record ending at ``pos`` is a record too (or the end)."""
        if pos == stop or (pos + 8 == self.size and self.buf[pos:] == MAGIC):
            return True
        if stop - pos < 9:
            return stop == self.size and not self.footer
        n = _REC.unpack_from(self.buf, pos)[1]
        if pos + 9 + n > stop:
            return stop == self.size and self._cut_plausible(pos)
        return self._valid_at(pos, stop)

    def _resync(self, pos: int, stop: int) -> int | None:
        """Where reading resumes after a damaged record at ``pos``: the end of the chunk the
        summary lists at ``pos``, else the next record that parses and is followed by one."""
        if pos in self.index:
            nxt = pos + self.index[pos][0]
            if nxt == stop or (pos < nxt < stop and self._valid_at(nxt, stop)):
                return nxt
        for m in _RESYNC.finditer(self.buf, pos + 1, stop):
            q = m.start()
            if self._valid_at(q, stop):
                n = _REC.unpack_from(self.buf, q)[1]
                if self._continues(q + 9 + n, stop):
                    return q
        return None

    def _indexed_messages(self, start: int, stop: int) -> int | None:
        """Messages of the chunks the summary lists in ``[start, stop)`` (None: unknown)."""
        total = 0
        for off, (_, offsets) in self.index.items():
            if start <= off < stop:
                for cid, at in offsets.items():
                    if not self._valid_at(at, self.size) or self.buf[at] != Op.MESSAGE_INDEX:
                        return None
                    end = at + 9 + _REC.unpack_from(self.buf, at)[1]
                    channel, n = _parse(Op.MESSAGE_INDEX, _Cursor(self.buf, at + 9, end))
                    if channel != cid:
                        return None
                    total += n
        return total

    def _damaged(self, pos: int, stop: int, reason: str) -> int | None:
        """Skip the damaged record at ``pos``; returns where reading resumes (None: nowhere)."""
        op = self.buf[pos]
        nxt = self._resync(pos, stop)
        end = stop if nxt is None else nxt
        chunk = op == Op.CHUNK or pos in self.index
        what = "a damaged chunk" if chunk else f"{end - pos} damaged bytes"
        if nxt is None and stop == self.size and not self.footer:
            reason += "; no readable record follows"
        elif nxt is not None and not chunk:
            reason += f"; resumed at offset {nxt}"
        # With a summary, count the listed chunks the damage covers; else the index records that
        # follow will say (see _message_index).
        counted = bool(self.index) and (pos in self.index or op != Op.CHUNK)
        messages = 0 if op in _NO_MESSAGES and not chunk else None
        if counted:
            messages = self._indexed_messages(pos, end)
        skip = Skip(what, pos, end - pos, reason, messages)
        self.skipped.append(skip)
        self.pending = None if counted else skip
        return nxt

    # -- records --

    def _inflate(self, head: _ChunkHead) -> bytes:
        data = self.buf[head.data : head.data + head.length]
        if head.size > _MAX_CHUNK:
            raise _Bad(f"implausible uncompressed size {head.size}")
        try:
            if head.compression == "":
                raw = bytes(data)
            elif head.compression == "zstd":
                raw = self._unzstd(data, head.size)
            elif head.compression == "lz4":
                import lz4.frame

                raw = lz4.frame.decompress(data)
            else:
                raise _Bad(f"unknown compression {head.compression!r}")
        except (zstandard.ZstdError, RuntimeError, ValueError) as exc:  # lz4: RuntimeError
            raise _Bad(f"decompression failed ({exc})".replace("\n", " ")) from None
        if len(raw) != head.size:
            raise _Bad("the uncompressed size disagrees with the chunk's")
        return raw

    def _unzstd(self, data: bytes, size: int) -> bytes:
        if zstandard.frame_content_size(data) == size:
            return self._zstd.decompress(data)
        out = bytearray()
        reader = self._zstd.stream_reader(data)
        while piece := reader.read(_PIECE):
            out += piece
            if len(out) > size:
                break
        return bytes(out)

    def _chunk(self, pos: int, end: int, head: _ChunkHead) -> None:
        self.expect, self.pending = {}, None
        try:
            raw = self._inflate(head)
            crc = zlib.crc32(raw)
            if head.crc and crc != head.crc:
                raise _Bad("CRC mismatch")
            schemas, channels, msgs = _chunk_records(raw)
        except _Bad as exc:
            messages = self._indexed_messages(pos, pos + 1) if pos in self.index else None
            skip = Skip("a damaged chunk", pos, end - pos, str(exc), messages)
            self.skipped.append(skip)
            self.pending = skip if messages is None else None
            return
        counts = Counter(cid for cid, _, _ in msgs)
        self.expect = dict(counts)
        key = (crc, head.size, head.start, head.end)
        if key in self.fingerprints:
            reason = f"a copy of the chunk at offset {self.fingerprints[key]}"
            self.skipped.append(Skip("a duplicate chunk", pos, end - pos, reason, len(msgs)))
            return
        self.fingerprints[key] = pos
        for s in schemas:
            self.schemas.setdefault(s.id, s)
        for ch in channels:
            self.channels.setdefault(ch.id, ch)
        for cid in counts:
            self.first_seen.setdefault(cid, pos)
        self.messages.extend(msgs)
        self.chunks += 1

    def _message_index(self, channel: int, n: int) -> None:
        if self.expect.get(channel) == n:  # one of the last chunk's index records
            del self.expect[channel]
            return
        self.expect = {}  # the last chunk's index records have ended
        if self.pending is not None:
            self.pending.messages = (self.pending.messages or 0) + n

    def _record(self, op: int, pos: int, end: int) -> bool:
        """Read one well-framed record; False when it ends the file (the footer)."""
        head = _parse(op, _Cursor(self.buf, pos + 9, end))
        if pos == 8 and op != Op.HEADER:
            raise _Bad("the first record is not a header")
        if op == Op.CHUNK:
            self._chunk(pos, end, head)
        elif op == Op.MESSAGE_INDEX:
            self._message_index(*head)
        elif op == Op.MESSAGE:
            self.messages.append(head)
            self.first_seen.setdefault(head[0], pos)
        elif op == Op.SCHEMA:
            self.schemas.setdefault(head.id, head)
        elif op == Op.CHANNEL:
            self.channels.setdefault(head.id, head)
        elif op == Op.METADATA:
            self.metadata[head[0]] = head[1]
        elif op == Op.HEADER and pos == 8:
            self.profile = head[0]
        elif op == Op.FOOTER:
            self._closing(end)
            return False
        return True

    def _closing(self, end: int) -> None:
        """After a footer record met in the scan: the closing magic must end the file."""
        if self.buf[end : end + 8] == MAGIC and end + 8 == self.size:
            self.footer = True
        elif self.size - end < 8 and MAGIC.startswith(bytes(self.buf[end:])):
            pass  # cut inside the closing magic: truncated
        else:
            self.footer = True
            self.skipped.append(Skip("the end of the file", end, self.size - end,
                                     "the closing magic is damaged or followed by other bytes"))  # fmt: skip

    def scan(self, pos: int, stop: int) -> None:
        """Read the records in ``[pos, stop)``."""
        buf = self.buf
        while pos < stop:
            if stop - pos < 9:
                if stop == self.size and not self.footer:
                    return  # cut inside a record's header
                self._damaged(pos, stop, "a record header runs past the end of the data section")
                return
            op, n = _REC.unpack_from(buf, pos)
            end = pos + 9 + n
            nxt: int | None = end
            if end > stop:
                if stop == self.size and self._cut_plausible(pos):
                    return  # the file was cut inside this record
                nxt = self._damaged(pos, stop, "its length runs past the end of the data")
            else:
                try:
                    if not self._record(op, pos, end):
                        return
                except _Bad as exc:
                    nxt = self._damaged(pos, stop, str(exc))
            if nxt is None:
                return
            pos = nxt

    # -- summary --

    def summary(self) -> int:
        """Read the footer and, when its CRC holds, the summary section (schemas, channels, the
        chunk index). Returns where the data section ends."""
        f = self.size - len(MAGIC) - _FOOTER
        if f < 8 or self.buf[self.size - 8 :] != MAGIC or not self._valid_at(f, f + _FOOTER):
            return self.size
        op = self.buf[f]
        if op != Op.FOOTER:
            return self.size
        start, _, crc = _parse(op, _Cursor(self.buf, f + 9, f + _FOOTER))
        self.footer = True
        if start == 0:
            return f
        if not 8 < start <= f or (crc and zlib.crc32(self.buf[start : f + 9 + 16]) != crc):
            # Its records are read as any others (schemas and channels fill gaps); its chunk
            # index is not believed.
            at = start if 8 < start <= f else f
            self.skipped.append(Skip("the summary section", at, f + _FOOTER - at,
                                     "it fails its CRC check (its chunk index is not used)"))  # fmt: skip
            return self.size
        self._read_summary(start, f)
        return start

    def _read_summary(self, pos: int, stop: int) -> None:
        while pos < stop:
            op, n = _REC.unpack_from(self.buf, pos) if stop - pos >= 9 else (0, 0)
            end = pos + 9 + n
            try:
                if stop - pos < 9 or end > stop:
                    raise _Bad("a record runs past the end of the summary")
                head = _parse(op, _Cursor(self.buf, pos + 9, end))
            except _Bad as exc:
                self.skipped.append(Skip("the rest of the summary section", pos, stop - pos,
                                         str(exc)))  # fmt: skip
                return
            if op == Op.SCHEMA:
                self.summary_schemas[head.id] = head
            elif op == Op.CHANNEL:
                self.summary_channels[head.id] = head
            elif op == Op.CHUNK_INDEX:
                self.index[head[0]] = (head[1], head[2])
            pos = end

    # -- result --

    def contents(self) -> BagContents:
        channels = {**self.summary_channels, **self.channels}
        schemas = {**self.summary_schemas, **self.schemas}
        messages = self.messages
        undeclared = Counter(cid for cid, _, _ in messages if cid not in channels)
        if undeclared:
            messages = [m for m in messages if m[0] in channels]
            ids = sorted(undeclared)
            what = f"messages on channel id{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}"
            first = min(self.first_seen[cid] for cid in ids)
            reason = f"no readable channel record declares {'them' if len(ids) > 1 else 'it'}"
            self.skipped.append(Skip(what, first, 0, reason, sum(undeclared.values())))
        return BagContents(
            path=self.path, profile=self.profile, schemas=schemas, channels=channels,
            messages=messages, metadata=self.metadata, chunks=self.chunks,
            indexed_chunks=len(self.index) if self.index else None, skipped=self.skipped,
            truncated=not self.footer,
        )  # fmt: skip


def _open(file: Path) -> Any:
    """The file's bytes, memory-mapped (b"" for an empty file)."""
    with open(file, "rb") as f:
        if f.seek(0, 2) == 0:
            return b""
        return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)


def scan_bag(path: str | Path) -> BagContents:
    """Everything readable in a bag's MCAP file (see the module docstring). Raises ``BagError``
    when the file is missing, unreadable or not MCAP."""
    file = mcap_file(path)
    try:
        buf = _open(file)
    except OSError as exc:
        raise BagError(f"{file}: cannot read ({exc.strerror or exc})") from None
    try:
        s = _Scan(file, buf)
        if len(buf) < len(MAGIC) and MAGIC.startswith(bytes(buf)):
            cut = "empty file" if not buf else "cut short inside the MCAP magic"
            raise BagError(f"{file}: {cut} (no records)")
        if buf[:8] != MAGIC:
            if not s._valid_at(8, len(buf)) or buf[8] != Op.HEADER:
                raise BagError(f"{file}: not an MCAP file")
            s.skipped.append(Skip("the leading magic", 0, 8, "it is damaged"))
        s.scan(8, s.summary())
        return s.contents()
    finally:
        if isinstance(buf, mmap.mmap):
            buf.close()


# ---- the flight -------------------------------------------------------------------------------


def _find(bag: BagContents, name: str) -> list[int]:
    """Channel ids carrying contract topic ``name`` (any namespace) with the contract's type."""
    want = C.TOPIC_BY_NAME[name].type
    suffix = name if name.startswith("/") else "/" + name
    return [cid for cid, ch in bag.channels.items()
            if ch.topic.endswith(suffix) and bag.type_of(cid) == want]  # fmt: skip


def _check_profile(bag: BagContents, skipped: list[Skip]) -> None:
    """A bag must be ROS 2 (profile ``ros2``). A header that says otherwise while the contract
    topics are there as ROS 2 CDR is taken for a damaged header."""
    if bag.profile == "ros2":
        return
    ros2 = [cid for cid in _find(bag, C.ODOM) if bag.channels[cid].message_encoding == "cdr"]
    if bag.profile is not None and not ros2:
        raise BagError(f"{bag.path}: MCAP profile {bag.profile!r} is not 'ros2'")
    if bag.profile is not None:
        reason = f"its profile {bag.profile!r} is not 'ros2'; read as ROS 2 (the channels are CDR)"
        skipped.append(Skip("the header record", 8, 0, reason))


def _missing(bag: BagContents, skipped: list[Skip], missing: list[str]) -> BagError:
    """The error for a bag without messages on required topics, saying why when it is known."""
    topics = ", ".join(missing)
    if skipped:
        lost, more = skipped_messages(skipped)
        first = next((s.offset for s in skipped if s.offset is not None), None)
        where = f", the first at offset {first}" if first is not None else ""
        held = f"{lost}{'+' if more else ''} messages"
        return BagError(f"{bag.path}: corrupt bag: {len(skipped)} damaged part(s) skipped{where} "
                        f"({held}); no readable messages left on required topic(s) {topics}")  # fmt: skip
    if bag.truncated:
        return BagError(f"{bag.path}: truncated bag (cut short) with no messages on required "
                        f"topic(s) {topics}")  # fmt: skip
    return BagError(f"{bag.path}: bag has no messages on required topic(s) {topics}")


def read_flight(path: str | Path) -> Flight:
    """The flight in a bag (see the module docstring for damaged and cut bags)."""
    bag = scan_bag(path)
    skipped = list(bag.skipped)
    _check_profile(bag, skipped)
    by_channel = bag.by_channel()
    counts: dict[str, int] = {}
    for cid, msgs in by_channel.items():
        topic = bag.channels[cid].topic
        counts[topic] = counts.get(topic, 0) + len(msgs)
    undecodable: Counter[str] = Counter()

    def decoded(name: str, decode: Any) -> list[tuple[Any, bytes]]:
        """(decoded, data) of every message on contract topic ``name`` that decodes."""
        out: list[tuple[Any, bytes]] = []
        for cid in _find(bag, name):
            for _, d in by_channel[cid]:
                try:
                    out.append((decode(d), d))
                except CdrError:
                    undecodable[name] += 1
        return out

    odom_msgs = decoded(C.ODOM, M.decode_odom)
    ref_msgs = decoded(C.REFERENCE, M.decode_reference)
    missing = [n for n, got in ((C.ODOM, odom_msgs), (C.REFERENCE, ref_msgs)) if not got]
    if missing:
        _undecodable(undecodable, skipped)
        raise _missing(bag, skipped, missing)
    odom = sorted(((*v, d) for v, d in odom_msgs), key=lambda r: r[0])
    stamps = np.array([r[0] for r in odom], dtype=np.int64)
    index = {s: i for i, s in enumerate(stamps.tolist())}
    n = len(stamps)
    ref = np.full((n, 4, 4), np.nan)
    for (s, axes), _ in ref_msgs:
        if s in index:
            ref[index[s]] = axes
    rs, tilt, trate = (np.full((n, 4), np.nan) for _ in range(3))
    for (s, w, a, ad), _ in decoded(C.ROTOR_STATE, M.decode_rotor_state):
        if s in index:
            i = index[s]
            rs[i], tilt[i], trate[i] = w, a, ad
    tsp, tsr = np.full((n, 4), np.nan), np.full((n, 4), np.nan)
    for (s, a, ad), _ in decoded(C.TILT_SETPOINT, M.decode_tilt_setpoint):
        if s in index:
            tsp[index[s]], tsr[index[s]] = a, ad
    cmd = np.full((n, 4), np.nan)
    for (s, w, _), _ in decoded(C.ROTOR_CMD, M.decode_rotor_cmd):
        if s in index:
            cmd[index[s]] = w
    status = {k: np.full(n, np.nan) for k in C.STATUS_FIELDS}
    for (s, vals), _ in decoded(C.CONTROLLER_STATUS, M.decode_status):
        if s in index:
            for k, v in vals.items():
                status[k][index[s]] = v
    _undecodable(undecodable, skipped)
    return Flight(
        path=bag.path, truncated=bag.truncated, counts=counts, t=stamps / 1e9,
        position=np.array([r[1] for r in odom]), orientation=np.array([r[2] for r in odom]),
        velocity_body=np.array([r[3] for r in odom]), rates_body=np.array([r[4] for r in odom]),
        reference=ref, rotor_speed=rs, tilt=tilt, tilt_rate=trate, rotor_cmd=cmd, tilt_setpoint=tsp,
        tilt_setpoint_rate=tsr, status=status,
        metadata=bag.metadata, raw_odom=[r[5] for r in odom], skipped=skipped,
    )  # fmt: skip


def _undecodable(counts: Counter[str], skipped: list[Skip]) -> None:
    for name, n in counts.items():
        skipped.append(Skip(f"messages on {name}", None, 0,
                            "they are not valid CDR of the contract's type", n))  # fmt: skip

"""MCAP containers read so that no byte sequence gets past unnoticed, and nothing intact is lost.

Every record is parsed here with explicit bounds (never trusting a length field), every chunk is
decompressed on its own and checked against its CRC, and a problem becomes a :class:`Damage`
entry (what, where, why, and how many messages of each channel it held, from the message index)
rather than an exception. Two ways through a file:

- **indexed** (a finished file whose footer and summary section pass the summary CRC): the
  chunk indexes give every chunk's place, so a damaged chunk is skipped and every chunk around
  it is read; the data section CRC (``DataEnd``) is checked too, which catches damage outside
  the chunks' contents (metadata, header, message indexes).
- **scan** (an unfinished file, or a finished one with a damaged summary): the records are
  walked from the start. Where the walk loses its footing (a length that runs past the end, an
  unknown opcode), the next chunk that parses and passes its CRC is searched for; if there is
  none the file ends there (:attr:`McapFile.truncated` for a file that never got its data end).

Only the file's own bytes are read, block by block (no mmap), so memory stays at about one
chunk.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from afford.logs.mcaprecords import (
    CHANNEL,
    CHUNK,
    CHUNK_INDEX,
    DATA_END,
    FOOTER,
    FOOTER_LEN,
    HEADER,
    KNOWN_OPCODES,
    MAGIC,
    MAX_RECORD,
    MESSAGE,
    MESSAGE_INDEX,
    METADATA,
    METADATA_INDEX,
    OUTSIDE_CHUNKS,
    SCHEMA,
    STATISTICS,
    Bad,
    Buf,
    Channel,
    ChunkIndex,
    Damage,
    Schema,
    message_index_count,
    parse_chunk,
    read_channel,
    read_chunk_index,
    read_schema,
)

__all__ = ["MAGIC", "Bad", "Damage", "McapFile"]


@dataclass
class McapFile:
    """One MCAP file opened for reading (see the module docstring)."""

    f: BinaryIO
    size: int
    profile: str | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    message_counts: dict[int, int] | None = None  # per channel, from the statistics record
    indexed: bool = False
    finished: bool = False  # the data section ended with its DataEnd record
    truncated: bool = False  # the file stops before its data end (an unfinished file)
    notes: list[str] = field(default_factory=list)  # harmless: nothing lost
    damage: list[Damage] = field(default_factory=list)
    chunks_read: int = 0
    _chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    _data_end: int = 0  # offset of the DataEnd record (indexed)
    _data_crc: int = 0

    # ------------------------------------------------------------------ low level
    def read_at(self, pos: int, n: int) -> bytes:
        self.f.seek(pos)
        return self.f.read(n)

    def record_at(self, pos: int, limit: int) -> tuple[int, bytes]:
        """(opcode, content) of the record at ``pos``, which must end by ``limit``."""
        hdr = self.read_at(pos, 9)
        if len(hdr) < 9:
            raise Bad("cut short")
        op, length = struct.unpack("<BQ", hdr)
        if length > MAX_RECORD or pos + 9 + length > limit:
            raise Bad(f"length {length} runs past the end")
        content = self.f.read(length)
        if len(content) != length:
            raise Bad("cut short")
        return op, content

    # ------------------------------------------------------------------ opening
    def open(self) -> None:
        """Read the header, and the summary and metadata of a finished file."""
        try:
            op, content = self.record_at(8, self.size)
            if op == HEADER:
                b = Buf(content)
                self.profile = b.text()
        except Bad:
            pass
        try:
            self.indexed = self._open_indexed()
        except Bad as e:
            self.notes.append(f"summary section damaged ({e}); read the file without its index")
            self.indexed = False
        if not self.indexed:
            self.schemas.clear()
            self.channels.clear()
            self.metadata.clear()
            self.message_counts = None
            self._chunk_indexes = []

    def _open_indexed(self) -> bool:
        if self.size < 8 + 9 + 13 + FOOTER_LEN + 8 or self.read_at(self.size - 8, 8) != MAGIC:
            return False
        fpos = self.size - 8 - FOOTER_LEN
        footer = self.read_at(fpos, FOOTER_LEN)
        op, length, summary_start, _, summary_crc = struct.unpack("<BQQQI", footer)
        if op != FOOTER or length != 20:
            raise Bad("no footer record before the closing magic")
        if summary_start == 0:
            return False  # a finished file without a summary: walk it
        if not 8 + 9 + 13 <= summary_start <= fpos:
            raise Bad(f"footer points to byte {summary_start}")
        summary = self.read_at(summary_start, fpos - summary_start)
        if summary_crc and zlib.crc32(footer[:-4], zlib.crc32(summary)) != summary_crc:
            raise Bad("summary CRC mismatch")
        p = 0
        meta_index: list[tuple[int, int, str]] = []
        while p < len(summary):
            if p + 9 > len(summary):
                raise Bad("a summary record is cut short")
            op, length = struct.unpack_from("<BQ", summary, p)
            if p + 9 + length > len(summary):
                raise Bad("a summary record overruns the summary")
            b = Buf(summary[p + 9:p + 9 + length])
            if op == SCHEMA:
                s = read_schema(b)
                self.schemas[s.id] = s
            elif op == CHANNEL:
                c = read_channel(b)
                self.channels[c.id] = c
            elif op == CHUNK_INDEX:
                self._chunk_indexes.append(read_chunk_index(b))
            elif op == METADATA_INDEX:
                off, ln = b.u64(), b.u64()
                meta_index.append((off, ln, b.text()))
            elif op == STATISTICS:
                total = b.u64()
                b.u16(), b.u32(), b.u32(), b.u32(), b.u32(), b.u64(), b.u64()
                n = b.u32()
                end = b.p + n
                counts: dict[int, int] = {}
                while b.p < end:
                    cid = b.u16()
                    counts[cid] = b.u64()
                self.message_counts = counts
                self._total = total
            p += 9 + length
        if getattr(self, "_total", 0) and not self._chunk_indexes:
            return False  # messages outside chunks: walk the file
        dend = summary_start - 13
        op, length, crc = struct.unpack("<BQI", self.read_at(dend, 13))
        if op != DATA_END or length != 4:
            raise Bad("no data end record before the summary")
        self._data_end, self._data_crc = dend, crc
        for off, ln, name in meta_index:
            self._metadata_at(off, min(off + ln, dend), name)
        self._chunk_indexes.sort(key=lambda c: c.start)
        for ci in self._chunk_indexes:
            if ci.start < 8 or ci.start + ci.length > dend:
                raise Bad(f"a chunk index points outside the data section (byte {ci.start})")
        self.finished = True
        return True

    def _metadata_at(self, pos: int, limit: int, name: str = "") -> None:
        try:
            op, content = self.record_at(pos, limit)
            if op != METADATA:
                raise Bad(f"opcode {op:#x} where a metadata record should be")
            b = Buf(content)
            real = b.text()
            self.metadata[real] = b.strmap()
        except Bad as e:
            label = f" {name!r}" if name else ""
            self.damage.append(Damage(f"metadata record{label}", f"byte {pos}", str(e)))

    # ------------------------------------------------------------------ messages
    def messages(self) -> Iterator[list[tuple[int, bytes]]]:
        """The messages of every readable chunk (and unchunked ones), in file order."""
        if self.indexed:
            yield from self._indexed_messages()
        else:
            yield from self._scan_messages()

    def _register(self, schemas: list[Schema], channels: list[Channel]) -> None:
        for s in schemas:
            self.schemas.setdefault(s.id, s)
        for c in channels:
            self.channels.setdefault(c.id, c)

    def _counts(self, ci: ChunkIndex) -> dict[int, int] | None:
        out: dict[int, int] = {}
        try:
            for cid, off in ci.message_index.items():
                op, content = self.record_at(off, self._data_end)
                if op != MESSAGE_INDEX:
                    raise Bad("not a message index")
                got, n = message_index_count(Buf(content))
                if got != cid:
                    raise Bad("message index of another channel")
                out[cid] = n
        except Bad:
            return None
        return out

    def _indexed_messages(self) -> Iterator[list[tuple[int, bytes]]]:
        self._check_data_crc()
        for k, ci in enumerate(self._chunk_indexes):
            where = f"bytes {ci.start}–{ci.start + ci.length}"
            try:
                op, content = self.record_at(ci.start, ci.start + ci.length)
                if op != CHUNK:
                    raise Bad(f"opcode {op:#x} where the index says a chunk starts")
                msgs, schemas, channels = parse_chunk(content)
            except Bad as e:
                self.damage.append(Damage(f"chunk {k}", where, str(e), self._counts(ci), k))
                continue
            self._register(schemas, channels)
            self.chunks_read += 1
            yield msgs
        if self._crc_mismatch and not self.damage:
            self.damage.append(Damage("data section", "", OUTSIDE_CHUNKS))

    _crc_mismatch = False

    def _check_data_crc(self) -> None:
        if not self._data_crc:
            return
        crc, pos = 0, 0
        self.f.seek(0)
        while pos < self._data_end:
            block = self.f.read(min(1 << 20, self._data_end - pos))
            if not block:
                break
            crc = zlib.crc32(block, crc)
            pos += len(block)
        self._crc_mismatch = crc != self._data_crc

    def _scan_messages(self) -> Iterator[list[tuple[int, bytes]]]:
        try:
            yield from self._walk()
        finally:
            for d in self.damage:
                if d.counts == {}:
                    d.counts = None  # no message index followed the chunk: unknown

    def _walk(self) -> Iterator[list[tuple[int, bytes]]]:
        pos, k = 8, 0
        crc: int | None = zlib.crc32(MAGIC)
        last_damaged: Damage | None = None
        while True:
            if pos >= self.size:
                self.truncated = True
                return
            try:
                op, content = self.record_at(pos, self.size)
                if op == 0 or (op not in KNOWN_OPCODES and op < 0x80):
                    raise Bad(f"unknown record opcode {op:#x}")
            except Bad as e:
                nxt = self._resync(pos + 1)
                if nxt is None:
                    self.truncated = True
                    self.stop = (pos, str(e))
                    return
                last_damaged = Damage(f"bytes {pos}–{nxt}", "", f"unreadable records ({e}); "
                                      f"whatever they held is lost")
                self.damage.append(last_damaged)
                pos, crc = nxt, None
                continue
            end = pos + 9 + len(content)
            if op == DATA_END:
                (want,) = struct.unpack_from("<I", content) if len(content) >= 4 else (0,)
                if want and crc is not None and crc != want and not self.damage:
                    self.damage.append(Damage("data section", "", OUTSIDE_CHUNKS))
                self.finished = True
                if self.read_at(self.size - 8, 8) != MAGIC:
                    self.notes.append("the file ends without its summary and closing magic (cut "
                                      "or damaged after its data section); read it record by "
                                      "record")
                return
            if crc is not None:
                crc = zlib.crc32(content, zlib.crc32(self.read_at(pos, 9), crc))
            if op == CHUNK:
                try:
                    msgs, schemas, channels = parse_chunk(content)
                except Bad as e:
                    last_damaged = Damage(f"chunk {k}", f"bytes {pos}–{end}", str(e), {}, k)
                    self.damage.append(last_damaged)
                else:
                    last_damaged = None
                    self._register(schemas, channels)
                    self.chunks_read += 1
                    yield msgs
                k += 1
            elif op == MESSAGE_INDEX and last_damaged is not None and \
                    last_damaged.counts is not None:
                try:
                    cid, n = message_index_count(Buf(content))
                    last_damaged.counts[cid] = n
                except Bad:
                    last_damaged.counts = None
            elif op == METADATA:
                self._metadata_at(pos, end)
            elif op in (SCHEMA, CHANNEL):
                try:
                    b = Buf(content)
                    if op == SCHEMA:
                        self._register([read_schema(b)], [])
                    else:
                        self._register([], [read_channel(b)])
                except Bad as e:
                    rec = "schema" if op == SCHEMA else "channel"
                    self.damage.append(Damage(f"{rec} record", f"bytes {pos}–{end}", str(e)))
            elif op == MESSAGE and len(content) >= 22:
                (cid,) = struct.unpack_from("<H", content)
                yield [(cid, content[22:])]
            elif op == FOOTER:
                self.finished = True
                return
            pos = end

    stop: tuple[int, str] | None = None

    def _resync(self, start: int) -> int | None:
        """Offset of the next chunk record at or after ``start`` that passes its CRC."""
        pos = start
        block = 1 << 20
        while pos < self.size:
            buf = self.read_at(pos, block + 8)
            if not buf:
                return None
            i = buf.find(b"\x06")
            while 0 <= i < block:
                q = pos + i
                if i + 9 <= len(buf):
                    (length,) = struct.unpack_from("<Q", buf, i + 1)
                    if 37 <= length <= MAX_RECORD and q + 9 + length <= self.size:
                        try:
                            op, content = self.record_at(q, self.size)
                            parse_chunk(content)
                            return q
                        except Bad:
                            pass
                i = buf.find(b"\x06", i + 1)
            pos += block
        return None

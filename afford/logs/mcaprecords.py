"""MCAP records parsed with explicit bounds: never trusting a length field, never raising
anything but :class:`Bad` (a record that does not parse, or a chunk that fails its checks).

Only what afford's reader needs: schema, channel, chunk index, message index counts, and a
chunk's messages (decompressed on their own, checked against the chunk's CRC). The container
walk that uses them is :mod:`afford.logs.mcapfile`.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

MAGIC = b"\x89MCAP0\r\n"
MAX_RECORD = 1 << 28  # 256 MiB: a longer record (or chunk) is taken as damage
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = 1, 2, 3, 4, 5, 6, 7, 8
STATISTICS, METADATA, METADATA_INDEX, DATA_END = 0x0B, 0x0C, 0x0D, 0x0F
KNOWN_OPCODES = set(range(1, 0x10))
FOOTER_LEN = 1 + 8 + 20
OUTSIDE_CHUNKS = ("CRC mismatch outside the chunks' contents (a metadata, header or index record "
                  "is damaged); every chunk passed its own CRC")



class Bad(Exception):
    """A record that does not parse, or a chunk that fails its checks (the message says why)."""


class Buf:
    """Bounds-checked little-endian reads from one record's content."""

    __slots__ = ("d", "p")

    def __init__(self, data: bytes) -> None:
        self.d = data
        self.p = 0

    def take(self, n: int) -> bytes:
        if n < 0 or self.p + n > len(self.d):
            raise Bad("record too short for its fields")
        b = self.d[self.p:self.p + n]
        self.p += n
        return b

    def _u(self, fmt: str, n: int) -> int:
        if self.p + n > len(self.d):
            raise Bad("record too short for its fields")
        (v,) = struct.unpack_from(fmt, self.d, self.p)
        self.p += n
        return int(v)

    def u16(self) -> int:
        return self._u("<H", 2)

    def u32(self) -> int:
        return self._u("<I", 4)

    def u64(self) -> int:
        return self._u("<Q", 8)

    def text(self) -> str:
        try:
            return self.take(self.u32()).decode("utf-8")
        except UnicodeDecodeError:
            raise Bad("a string is not UTF-8") from None

    def strmap(self) -> dict[str, str]:
        n = self.u32()
        end = self.p + n
        if end > len(self.d):
            raise Bad("record too short for its fields")
        out: dict[str, str] = {}
        while self.p < end:
            k = self.text()
            out[k] = self.text()
        if self.p != end:
            raise Bad("a key-value map overruns its length")
        return out


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    encoding: str


@dataclass(frozen=True)
class ChunkIndex:
    start: int
    length: int
    message_index: dict[int, int]


@dataclass
class Damage:
    """Part of the file that could not be read: ``what`` ("chunk 3", "metadata record 'afford'",
    "bytes a–b"), ``where`` (a byte range, or ""), ``reason``, and the messages of each channel id
    it held (None: unknown; only for chunks)."""

    what: str
    where: str
    reason: str
    counts: dict[int, int] | None = None
    chunk: int | None = None  # ordinal of the chunk in the file


def read_schema(b: Buf) -> Schema:
    sid = b.u16()
    name = b.text()
    enc = b.text()
    b.take(b.u32())
    return Schema(sid, name, enc)


def read_channel(b: Buf) -> Channel:
    cid, sid = b.u16(), b.u16()
    topic, enc = b.text(), b.text()
    b.strmap()
    return Channel(cid, sid, topic, enc)


def read_chunk_index(b: Buf) -> ChunkIndex:
    b.u64(), b.u64()
    start, length = b.u64(), b.u64()
    n = b.u32()
    end = b.p + n
    offsets: dict[int, int] = {}
    while b.p < end:
        cid = b.u16()
        offsets[cid] = b.u64()
    if b.p != end:
        raise Bad("chunk index overruns its offsets")
    b.u64(), b.text(), b.u64(), b.u64()
    return ChunkIndex(start, length, offsets)


def message_index_count(b: Buf) -> tuple[int, int]:
    cid = b.u16()
    n = b.u32()
    if n % 16 or b.p + n > len(b.d):
        raise Bad("message index overruns its record")
    return cid, n // 16


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if size > MAX_RECORD:
        raise Bad(f"chunk claims {size} bytes uncompressed (over {MAX_RECORD})")
    try:
        if compression == "":
            out = data
        elif compression == "zstd":
            import zstandard

            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame

            out = lz4.frame.decompress(data)
        else:
            raise Bad(f"unknown compression {compression[:20]!r}")
    except Bad:
        raise
    except Exception as e:  # zstd.ZstdError, lz4's RuntimeError, MemoryError, ...
        raise Bad(f"cannot decompress ({compression}: {str(e)[:60]})") from None
    if len(out) != size:
        raise Bad(f"decompressed to {len(out)} bytes, expected {size}")
    return out


def parse_chunk(content: bytes) -> tuple[list[tuple[int, bytes]], list[Schema], list[Channel]]:
    """Messages ``(channel id, data)``, schemas and channels of one chunk record's content."""
    b = Buf(content)
    b.u64(), b.u64()
    size, crc = b.u64(), b.u32()
    compression = b.text()
    data = b.take(b.u64())
    raw = _decompress(compression, data, size)
    if crc != 0 and zlib.crc32(raw) != crc:
        raise Bad("CRC mismatch")
    msgs: list[tuple[int, bytes]] = []
    schemas: list[Schema] = []
    channels: list[Channel] = []
    p, n = 0, len(raw)
    while p < n:
        if p + 9 > n:
            raise Bad("a record inside the chunk is cut short")
        op, length = struct.unpack_from("<BQ", raw, p)
        p += 9
        if p + length > n:
            raise Bad("a record inside the chunk overruns it")
        if op == MESSAGE:
            if length < 22:
                raise Bad("a message record is too short")
            (cid,) = struct.unpack_from("<H", raw, p)
            msgs.append((cid, raw[p + 22:p + length]))
        elif op == SCHEMA:
            schemas.append(read_schema(Buf(raw[p:p + length])))
        elif op == CHANNEL:
            channels.append(read_channel(Buf(raw[p:p + length])))
        elif op == 0 or op not in KNOWN_OPCODES and op < 0x80:
            raise Bad(f"unknown record opcode {op:#x} inside the chunk")
        p += length
    return msgs, schemas, channels

"""The mcap library's writer with a batch of messages added in one call, the same bytes.

``mcap.writer.Writer.add_message`` spends about 12 us of Python per message (a ``Message``
record object, a dozen small writes and seeks to frame it, the statistics and the chunk's
message index); a simulate step writes four or five messages. :meth:`BatchWriter.add_messages`
does what ``add_message`` does for each message of a batch, in the same order, updating the
same statistics, chunk message index and chunk buffer, but frames each message record with one
``struct.pack``: the file is byte for byte the one ``add_message`` would write
(tests/test_logs.py compares the two). Everything else (schemas, channels, metadata, chunk
compression and CRCs, the summary) is the library's own code.

It reaches into the writer's private state (name-mangled attributes of mcap 1.x, whose
version pyproject.toml bounds); if a release changed that state (:func:`layout_ok`), the batch
goes through the library's ``add_message`` one message at a time: slower, the same file.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable

from mcap.records import MessageIndex
from mcap.writer import Writer

_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log/publish time
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # the fields before the data
#: One message: (channel id, log time ns, publish time ns, sequence, data).
Batch = Iterable[tuple[int, int, int, int, bytes]]


def layout_ok(w: Writer) -> bool:
    """Whether ``w`` has the private state :meth:`BatchWriter.add_messages` updates."""
    try:
        cb, st = w._Writer__chunk_builder, w._Writer__statistics  # type: ignore[attr-defined]
        ok = (cb is not None and hasattr(cb, "message_indices")
              and hasattr(cb.record_writer, "_buffer") and hasattr(st, "channel_message_counts")
              and callable(getattr(w, "_Writer__maybe_finalize_chunk", None))
              and isinstance(w._Writer__chunk_size, int))  # type: ignore[attr-defined]
    except AttributeError:
        ok = False
    return ok


class BatchWriter(Writer):
    """``mcap.writer.Writer`` (chunked) with :meth:`add_messages`."""

    _fast: bool | None = None  # whether this mcap's writer has the layout (checked once)

    def add_messages(self, batch: Batch) -> None:
        """``add_message(channel_id=c, log_time=t, publish_time=p, sequence=s, data=d)`` for
        every ``(c, t, p, s, d)`` of ``batch``, in order. An mcap release whose writer state
        differs gets exactly that: the library's own ``add_message``, one call per message."""
        if self._fast is None:
            self._fast = layout_ok(self)
        if not self._fast:
            for cid, t, pt, seq, data in batch:
                self.add_message(channel_id=cid, log_time=t, publish_time=pt, sequence=seq,
                                 data=data)
            return
        st = self._Writer__statistics  # type: ignore[attr-defined]
        cb = self._Writer__chunk_builder  # type: ignore[attr-defined]
        limit = self._Writer__chunk_size  # type: ignore[attr-defined]
        counts, indices, pack = st.channel_message_counts, cb.message_indices, _MESSAGE.pack
        for cid, t, pt, seq, data in batch:
            # Writer.add_message: the file's statistics
            if st.message_count == 0:
                st.message_start_time = t
            else:
                st.message_start_time = min(t, st.message_start_time)
            st.message_end_time = max(t, st.message_end_time)
            counts[cid] += 1
            st.message_count += 1
            # ChunkBuilder.add_message: the chunk's times and message index, then the record
            if cb.num_messages == 0:
                cb.message_start_time = t
            else:
                cb.message_start_time = min(cb.message_start_time, t)
            cb.message_end_time = max(cb.message_end_time, t)
            index = indices.get(cid)
            if index is None:
                index = indices[cid] = MessageIndex(channel_id=cid, records=[])
            buf = cb.record_writer._buffer
            offset = buf.tell()
            index.records.append((t, offset))
            cb.num_messages += 1
            buf.write(pack(_MESSAGE_OPCODE, _MESSAGE_FIXED + len(data), cid, seq, t, pt))
            buf.write(data)
            if offset + 9 + _MESSAGE_FIXED + len(data) > limit:
                self._Writer__maybe_finalize_chunk()  # type: ignore[attr-defined]

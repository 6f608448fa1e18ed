"""viser's websocket frames read as the page reads them, written here from its wire layout (two
little-endian sizes, a zstd-compressed msgpack of the messages, then raw buffers), so that a test
can see what the server sends and in which order."""

from __future__ import annotations

from typing import Any

import msgspec
import zstandard


def messages(frame: bytes) -> list[dict[str, Any]]:
    """The messages of one server-to-page websocket frame, in their order."""
    size, compressed = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed], max_output_size=size)
    return list(msgspec.msgpack.decode(inner)["messages"])


def answers(batch: list[dict[str, Any]]) -> list[bytes]:
    """What a page sends back for ``batch``: the answer to each local-storage read in it."""
    return [
        msgspec.msgpack.encode(
            {
                "type": "LocalStorageGetItemResponseMessage",
                "value": None,
                "error": None,
                "request_uuid": m["request_uuid"],
            }
        )
        for m in batch
        if m["type"] == "LocalStorageGetItemRequestMessage"
    ]

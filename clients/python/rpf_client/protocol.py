"""The Foxglove WebSocket protocol as rpf's live view speaks it (subprotocol
``foxglove.sdk.v1``; docs/live.md, "Scripting"): the few messages a client needs, as pure
functions over bytes and JSON, so they are tested without a server."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple, Union

SUBPROTOCOL = "foxglove.sdk.v1"

# Binary opcodes (all integers little-endian).
MESSAGE_DATA = 0x01  # server → client: op u8, subscription id u32, log time u64, payload
SERVICE_CALL = 0x02  # client → server: op u8, service id u32, call id u32, enc len u32, enc, payload
SERVICE_RESPONSE = 0x03  # server → client: the same layout as a call


def subscribe(subscriptions: Dict[int, int]) -> str:
    """A ``subscribe`` text message: subscription id → advertised channel id."""
    subs = [{"id": sid, "channelId": cid} for sid, cid in subscriptions.items()]
    return json.dumps({"op": "subscribe", "subscriptions": subs})


def service_call(service_id: int, call_id: int, request: Dict[str, Any]) -> bytes:
    """A service call with a JSON request."""
    payload = json.dumps(request).encode()
    encoding = b"json"
    return struct.pack("<BIII", SERVICE_CALL, service_id, call_id, len(encoding)) + encoding + payload


@dataclass(frozen=True)
class Data:
    """A message on a subscribed channel."""

    subscription: int
    log_time_ns: int
    payload: bytes


@dataclass(frozen=True)
class Response:
    """A service's answer (``serviceCallFailure`` has ``error`` set)."""

    call_id: int
    payload: Optional[Dict[str, Any]]
    error: Optional[str] = None


def parse_binary(message: bytes) -> Union[Data, Response, None]:
    """A binary message from the server; ``None`` for one a client need not read."""
    if len(message) < 1:
        return None
    op = message[0]
    if op == MESSAGE_DATA and len(message) >= 13:
        subscription, log_time = struct.unpack_from("<IQ", message, 1)
        return Data(subscription, log_time, bytes(message[13:]))
    if op == SERVICE_RESPONSE and len(message) >= 13:
        _service, call_id, n = struct.unpack_from("<III", message, 1)
        body = bytes(message[13 + n :])
        try:
            payload = json.loads(body) if body else {}
        except ValueError:
            payload = {"message": body.decode(errors="replace")}
        return Response(call_id, payload)
    return None


def parse_text(message: str) -> Tuple[str, Dict[str, Any]]:
    """A text message from the server: its ``op`` and the whole object."""
    value = json.loads(message)
    return str(value.get("op", "")), value


def failure(value: Dict[str, Any]) -> Response:
    """A ``serviceCallFailure`` as the response it answers."""
    return Response(int(value.get("callId", -1)), None, str(value.get("message", "")))


# foxglove.Log, protobuf: level (2, varint) and message (3, string) are all a script reads.
LOG_LEVELS = {1: "debug", 2: "info", 3: "warning", 4: "error", 5: "fatal"}


def _varint(data: bytes, i: int) -> Tuple[int, int]:
    value, shift = 0, 0
    while i < len(data):
        b = data[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7
        if shift > 63:
            break
    raise ValueError("a truncated varint")


def parse_log(payload: bytes) -> Tuple[str, str]:
    """A ``foxglove.Log`` message: (level, text); fields it does not know are skipped."""
    level, text, i = 0, "", 0
    while i < len(payload):
        key, i = _varint(payload, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(payload, i)
            if field == 2:
                level = value
        elif wire == 2:
            n, i = _varint(payload, i)
            chunk = payload[i : i + n]
            i += n
            if field == 3:
                text = chunk.decode(errors="replace")
        elif wire == 1:
            i += 8
        elif wire == 5:
            i += 4
        else:
            raise ValueError(f"protobuf wire type {wire}")
    return LOG_LEVELS.get(level, "unknown"), text

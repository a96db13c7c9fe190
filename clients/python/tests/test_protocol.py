"""The client's wire code and state, without a server: ``python3 -m unittest`` in
clients/python/tests (the Rust test tests/e2e/scripting.rs runs it too)."""

import json
import struct
import unittest

from rpf_client import protocol
from rpf_client.state import parse_rows


class Protocol(unittest.TestCase):
    def test_a_service_call_is_laid_out_as_the_protocol_says(self) -> None:
        call = protocol.service_call(7, 3, {"drone": "cf1"})
        op, service, call_id, n = struct.unpack_from("<BIII", call)
        self.assertEqual((op, service, call_id, n), (0x02, 7, 3, 4))
        self.assertEqual(call[13:17], b"json")
        self.assertEqual(json.loads(call[17:]), {"drone": "cf1"})

    def test_answers_data_and_failures_are_read(self) -> None:
        answer = struct.pack("<BIII", 0x03, 7, 3, 4) + b"json" + b'{"accepted":true,"message":"ok","t":1.5}'
        r = protocol.parse_binary(answer)
        self.assertIsInstance(r, protocol.Response)
        assert isinstance(r, protocol.Response)
        self.assertEqual((r.call_id, r.payload, r.error), (3, {"accepted": True, "message": "ok", "t": 1.5}, None))
        data = struct.pack("<BIQ", 0x01, 2, 99) + b"{}"
        d = protocol.parse_binary(data)
        self.assertEqual(d, protocol.Data(2, 99, b"{}"))
        self.assertIsNone(protocol.parse_binary(b"\x01\x00"))
        op, value = protocol.parse_text('{"op":"serviceCallFailure","serviceId":1,"callId":4,"message":"already holding"}')
        self.assertEqual(op, "serviceCallFailure")
        self.assertEqual(protocol.failure(value), protocol.Response(4, None, "already holding"))

    def test_a_log_message_reads_its_level_and_text(self) -> None:
        text = "cf1 lands: pose lost".encode()
        # timestamp (1, message), level (2) = 3 warning, message (3), name (4)
        log = b"\x0a\x04\x08\x01\x10\x02" + b"\x10\x03" + b"\x1a" + bytes([len(text)]) + text + b"\x22\x03rpf"
        self.assertEqual(protocol.parse_log(log), ("warning", "cf1 lands: pose lost"))


class State(unittest.TestCase):
    def test_rows_read_as_drone_states(self) -> None:
        rows = {"t": 6.2, "drones": [{
            "name": "cf1", "phase": "held", "held": True, "mission_phase": "holding", "leg": 2, "legs": 2,
            "goal": {"x": 1.5, "y": 0.0, "z": 1.2}, "position": {"x": 1.49, "y": 0.01, "z": 1.2},
            "setpoint": None, "eta": None, "lambda": None, "battery_v": 4.0, "link_quality": 1.0,
            "pose_age_s": 0.004}]}
        s = parse_rows(rows)["cf1"]
        self.assertEqual((s.phase, s.held, s.arrived, s.flying, s.landed, s.ended), ("held", True, True, True, False, False))
        self.assertEqual((s.goal.z, s.setpoint, s.battery_v, s.t), (1.2, None, 4.0, 6.2))
        stopped = parse_rows({"t": 1, "drones": [{"name": "cf2", "phase": "emergency stopped"}]})["cf2"]
        self.assertTrue(stopped.ended and not stopped.landed)
        refused = parse_rows({"t": 1, "drones": [{"name": "cf3", "phase": "refused: untracked"}]})["cf3"]
        self.assertTrue(refused.ended)


if __name__ == "__main__":
    unittest.main()

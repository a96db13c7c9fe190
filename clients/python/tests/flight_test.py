"""The client against a running ``rpf sim --live`` (run by the Rust test
tests/e2e/python.rs, which starts the sim with clients/python/examples/fleet.toml and passes
the address): take off, a swap as one batch, a height, hold and resume, land one drone and
take it off again, one drone's emergency stop, land all; each refusal carries the
station's text.

    python3 flight_test.py ws://127.0.0.1:PORT
"""

from __future__ import annotations

import asyncio
import math
import sys

from rpf_client import AsyncFleet, CommandRefused, Fleet, FlightOver


def step(text: str) -> None:
    print(f"[flight_test] {text}", flush=True)


def expect_refused(call, *args, contains: str) -> str:
    try:
        call(*args)
    except CommandRefused as e:
        assert contains in e.reason, f"refused for another reason: {e.reason!r}"
        step(f"refused as expected: {e.reason}")
        return e.reason
    raise AssertionError(f"{call.__name__}{args} was taken; expected a refusal with {contains!r}")


def near(a, b, tol: float) -> bool:
    return math.hypot(a.x - b[0], a.y - b[1]) < tol


def main(url: str) -> None:
    with Fleet.connect(url) as fleet:
        assert fleet.names == ["cf1", "cf2", "cf3", "cf4"], fleet.names
        step("connected: " + ", ".join(fleet.names))
        fleet.wait_flying(timeout=60)
        step("every drone flies")
        fleet.wait_arrived(timeout=60)
        step("every drone hovers over its pad")

        # cf1 to cf3's place alone ends on cf3's goal: the station refuses it, with its text.
        reason = expect_refused(fleet.goto, "cf1", -1.0, 0.0, contains="from drone \"cf3\"'s goal")
        assert reason.startswith("drone \"cf1\"'s goal is 0.00 m from drone \"cf3\"'s goal (min_separation"), reason
        # A goal outside the geofence: the station's text, word for word.
        expect_refused(fleet.goto, "cf1", 9.0, 0.0, contains="is outside the geofence (keep x in [-1.7, 1.7]")
        expect_refused(fleet.goto, "cf9", 0.0, 0.0, contains="no drone named \"cf9\" in the fleet")
        expect_refused(fleet.goto, "cf1", 1.4, 0.0, 5.0, contains="height z = 5 m is outside")

        # The swap across the pole, as one batch; cf3 flies its leg at 1.3 m.
        answer = fleet.goals({"cf1": (-1.0, 0.0), "cf3": (1.0, 0.0, 1.3)})
        assert "cf1 → goal [-1.00, 0.00]" in answer and "cf3 → goal [1.00, 0.00] at z 1.30 m" in answer, answer
        step(f"swap taken: {answer}")
        fleet.wait_arrived(["cf1", "cf3"], timeout=90)
        cf1, cf3 = fleet.drone("cf1"), fleet.drone("cf3")
        assert near(cf1.position, (-1.0, 0.0), 0.15) and near(cf3.position, (1.0, 0.0), 0.15), (cf1, cf3)
        assert abs(cf3.position.z - 1.3) < 0.1 and abs(cf3.goal.z - 1.3) < 1e-9, cf3
        assert abs(cf1.position.z - 1.0) < 0.1, cf1
        step(f"swapped: cf1 at {cf1.position}, cf3 at {cf3.position}")

        # Hold: every drone in the air reads "held", in the client as in the table.
        fleet.hold_all()
        fleet.wait_until(lambda f: all(s.phase == "held" and s.held for s in f.drones.values()), timeout=10)
        expect_refused(fleet.hold_all, contains="already holding")
        step("held: " + ", ".join(f"{n} {s.phase}" for n, s in fleet.drones.items()))
        fleet.resume_all()
        fleet.wait_until(lambda f: not any(s.held for s in f.drones.values()), timeout=10)
        step("resumed")

        # Land one drone; the others fly on. Then it takes off again where it landed.
        fleet.land("cf1")
        expect_refused(fleet.land, "cf1", contains="drone \"cf1\" is already landing")
        fleet.wait_landed("cf1", timeout=30)
        down = fleet.drone("cf1").position
        assert down is not None
        assert all(fleet.drone(n).flying for n in ("cf2", "cf3", "cf4")), fleet.drones
        step(f"cf1 landed at {down}; the others fly")
        expect_refused(fleet.takeoff, "cf2", contains="only a drone that landed takes off again")
        fleet.takeoff("cf1")
        fleet.wait_arrived("cf1", timeout=40)
        up = fleet.drone("cf1").position
        assert up is not None
        assert near(up, (down.x, down.y), 0.15) and up.z > 0.8, (down, up)
        step(f"cf1 took off again: {up}")

        # One drone's emergency stop: its motors, no one else's.
        fleet.emergency_stop("cf4")
        fleet.wait_until(lambda f: f.drone("cf4").mission_phase == "emergency stopped", timeout=10)
        assert all(fleet.drone(n).flying for n in ("cf1", "cf2", "cf3")), fleet.drones
        expect_refused(fleet.emergency_stop, "cf4", contains="there is no motor to stop")
        step("cf4 stopped alone")

        fleet.land_all()
        expect_refused(fleet.goto, "cf2", 0.0, 0.5, contains="the fleet is landing (a stop was asked)")
        try:
            fleet.wait_landed(timeout=60)
        except FlightOver:
            pass  # the flight may end before the last state reaches us
        for name in ("cf1", "cf2", "cf3"):
            assert fleet.drone(name).landed or fleet.closed, fleet.drone(name)
        lines = [text for _, text in fleet.log]
        assert any(t.startswith("operator: hold all") for t in lines), lines
        warnings = [text for level, text in fleet.log if level == "warning"]
        assert any("refused from client" in w for w in warnings), warnings
        step("every drone landed")


async def async_smoke(url: str) -> None:
    """The asyncio API reads the same fleet (run before the flight's commands)."""
    async with await AsyncFleet.connect(url) as fleet:
        assert fleet.names == ["cf1", "cf2", "cf3", "cf4"], fleet.names
        await fleet.wait_until(lambda f: f.t > 0, timeout=10)
        step(f"asyncio client: t = {fleet.t:.1f} s, {len(fleet.drones)} drones")


if __name__ == "__main__":
    address = sys.argv[1]
    asyncio.run(async_smoke(address))
    main(address)
    print("[flight_test] ok", flush=True)

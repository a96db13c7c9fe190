"""Stock cflib (from PyPI) against `rpf sim --serve`: scan, connect, take off, land.

The workflow of cflib's own examples: `scan_interfaces()` probes the UDP ports 19850-19859
from a socket of its own, then `SyncCrazyflie` connects from another. A real Crazyflie has
no client lock, so the served drone must take the second socket once the first went quiet.

Run by `tests/e2e/cflib.rs` (release, CI), which starts `rpf sim --serve` first. Prints one
line per step and exits non-zero, naming the step, on the first failure.
"""

import sys
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crazyflie.syncLogger import SyncLogger

FLYING = 0x0010


def fail(step, why):
    print(f"FAIL {step}: {why}", flush=True)
    sys.exit(1)


def sample(scf, names):
    config = LogConfig(name="check", period_in_ms=100)
    for name in names:
        config.add_variable(name)
    with SyncLogger(scf, config) as logger:
        for _, data, _ in logger:
            return data
    return {}


def main():
    expected = sys.argv[1] if len(sys.argv) > 1 else None
    cflib.crtp.init_drivers()
    found = [uri for uri, _ in cflib.crtp.scan_interfaces() if uri.startswith("udp://")]
    print(f"scan: {found}", flush=True)
    if not found:
        fail("scan", "no udp:// drone answered")
    uri = expected if expected else found[0]
    if expected and expected not in found:
        fail("scan", f"{expected} not among {found}")
    with SyncCrazyflie(uri, cf=Crazyflie(rw_cache=None)) as scf:
        print(f"connected: {uri}", flush=True)
        cf = scf.cf
        start = sample(scf, ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "supervisor.info"])
        print(f"on the pad: {start}", flush=True)
        x, y = start["stateEstimate.x"], start["stateEstimate.y"]
        # A mocap bridge of one: the drone's pad as its external position until take-off.
        for _ in range(20):
            cf.extpos.send_extpos(x, y, start["stateEstimate.z"])
            time.sleep(0.05)
        hl = cf.high_level_commander
        hl.takeoff(0.5, 2.0)
        time.sleep(3.0)
        up = sample(scf, ["stateEstimate.z", "supervisor.info"])
        print(f"in the air: {up}", flush=True)
        if up["stateEstimate.z"] < 0.3 or not up["supervisor.info"] & FLYING:
            fail("take off", f"not flying at 0.5 m: {up}")
        hl.land(0.0, 2.0)
        deadline = time.time() + 8.0
        while True:
            down = sample(scf, ["stateEstimate.z", "supervisor.info"])
            if down["stateEstimate.z"] < 0.1 and not down["supervisor.info"] & FLYING:
                break
            if time.time() > deadline:
                fail("land", f"still flying 8 s after the landing: {down}")
            time.sleep(0.2)
        print(f"landed: {down}", flush=True)
        hl.stop()
    print("PASS scan, connect, take off, land", flush=True)


if __name__ == "__main__":
    main()

"""Hello world: one drone up, a metre across, and everyone down.

    rpf sim clients/python/examples/fleet.toml      # or rpf fly with your fleet
    python3 clients/python/examples/hello.py [ws://127.0.0.1:8765]
"""

import sys

from rpf_client import Fleet

url = sys.argv[1] if len(sys.argv) > 1 else "ws://127.0.0.1:8765"
with Fleet.connect(url) as fleet:
    print("fleet:", ", ".join(fleet.names))
    fleet.wait_flying()  # the fleet takes off together by itself
    cf1 = fleet.drone("cf1")
    print("cf1 is", cf1.phase, "at", cf1.position)
    print(fleet.goto("cf1", cf1.goal.x, cf1.goal.y + 0.5))
    fleet.wait_arrived("cf1")
    print(fleet.land_all())
    fleet.wait_landed()
    print("landed")

"""A swap: two drones trade places across the arena, as one batch of goals (each goal
alone would end on the other drone's place, and the station refuses it).

    rpf sim clients/python/examples/fleet.toml
    python3 clients/python/examples/swap.py [ws://127.0.0.1:8765]
"""

import sys

from rpf_client import CommandRefused, Fleet

url = sys.argv[1] if len(sys.argv) > 1 else "ws://127.0.0.1:8765"
with Fleet.connect(url) as fleet:
    fleet.wait_arrived()  # up, and hovering over their pads
    a, b = fleet.drone("cf1").goal, fleet.drone("cf3").goal
    try:
        fleet.goto("cf1", b.x, b.y)
    except CommandRefused as e:
        print("one at a time:", e.reason)
    print(fleet.goals({"cf1": (b.x, b.y), "cf3": (a.x, a.y, 1.3)}))  # cf3 crosses higher
    fleet.wait_arrived(["cf1", "cf3"])
    print("swapped; landing")
    fleet.land_all()
    fleet.wait_landed()

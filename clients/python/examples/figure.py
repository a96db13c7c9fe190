"""A figure drawn by waypoints: cf2 flies a square at two heights, one goal at a time,
while the others hover.

    rpf sim clients/python/examples/fleet.toml
    python3 clients/python/examples/figure.py [ws://127.0.0.1:8765]
"""

import sys

from rpf_client import Fleet

url = sys.argv[1] if len(sys.argv) > 1 else "ws://127.0.0.1:8765"
with Fleet.connect(url) as fleet:
    fleet.wait_arrived()
    start = fleet.drone("cf2").goal  # over its pad
    square = [(0.5, 0.5, 1.0), (-0.5, 0.5, 1.4), (-0.5, 1.3, 1.4), (0.5, 1.3, 1.0), (start.x, start.y, 1.0)]
    for x, y, z in square:
        print(fleet.goto("cf2", x, y, z))
        fleet.wait_arrived("cf2")
        print("  at", fleet.drone("cf2").position)
    fleet.land_all()
    fleet.wait_landed()

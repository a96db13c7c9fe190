"""A formation change with asyncio: hold everyone, send the whole fleet to a line as one
batch, resume, and land once the line is formed.

    rpf sim clients/python/examples/fleet.toml
    python3 clients/python/examples/formation.py [ws://127.0.0.1:8765]
"""

import asyncio
import sys

from rpf_client import AsyncFleet


async def main(url: str) -> None:
    async with await AsyncFleet.connect(url) as fleet:
        await fleet.wait_arrived()
        await fleet.hold_all()
        names = fleet.names
        spacing = 0.6
        line = {n: (-spacing * (len(names) - 1) / 2 + spacing * k, -0.8) for k, n in enumerate(names)}
        print(await fleet.goals(line))  # checked together: no two end closer than min_separation
        await fleet.resume_all()
        await fleet.wait_arrived()
        for name, state in fleet.drones.items():
            print(f"{name}: {state.phase} at {state.position}")
        await fleet.land_all()
        await fleet.wait_landed()


asyncio.run(main(sys.argv[1] if len(sys.argv) > 1 else "ws://127.0.0.1:8765"))

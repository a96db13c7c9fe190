"""The blocking client: :class:`AsyncFleet` on an event loop of its own, in a thread, for
scripts that do not use asyncio."""

from __future__ import annotations

import asyncio
import threading
from typing import Any, Callable, Coroutine, Dict, List, Mapping, Optional, Tuple, TypeVar

from .aio import AsyncFleet, Drones, Point
from .state import DroneState

T = TypeVar("T")


class Fleet:
    """A blocking connection to rpf's live view: the same methods as
    :class:`AsyncFleet`, each returning when the station has answered (docs/python.md)."""

    def __init__(self, fleet: AsyncFleet, loop: asyncio.AbstractEventLoop, thread: threading.Thread) -> None:
        self._fleet = fleet
        self._loop = loop
        self._thread = thread

    @classmethod
    def connect(cls, url: str = "ws://127.0.0.1:8765", timeout: float = 10.0) -> "Fleet":
        """Connects to the live view at ``url`` (see :meth:`AsyncFleet.connect`)."""
        loop = asyncio.new_event_loop()
        thread = threading.Thread(target=loop.run_forever, name="rpf-client", daemon=True)
        thread.start()
        try:
            fleet = asyncio.run_coroutine_threadsafe(AsyncFleet.connect(url, timeout), loop).result()
        except BaseException:
            loop.call_soon_threadsafe(loop.stop)
            thread.join()
            loop.close()
            raise
        return cls(fleet, loop, thread)

    def _run(self, coro: Coroutine[Any, Any, T]) -> T:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result()

    def close(self) -> None:
        """Closes the connection (the flight goes on)."""
        if self._loop.is_closed():
            return
        self._run(self._fleet.close())
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join()
        self._loop.close()

    def __enter__(self) -> "Fleet":
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()

    @property
    def names(self) -> List[str]:
        """The enabled drones, in the fleet file's order."""
        return self._fleet.names

    @property
    def drones(self) -> Dict[str, DroneState]:
        """Each enabled drone's latest state, by name."""
        return self._fleet.drones

    def drone(self, name: str) -> DroneState:
        """Drone ``name``'s latest state."""
        return self._fleet.drone(name)

    @property
    def t(self) -> float:
        """Station time of the latest state, s."""
        return self._fleet.t

    @property
    def log(self) -> List[Tuple[str, str]]:
        """The station's lines to the operator since the connection opened."""
        return self._fleet.log

    @property
    def closed(self) -> bool:
        """The flight is over."""
        return self._fleet.closed

    def call(self, service: str, request: Optional[Mapping[str, Any]] = None, timeout: float = 10.0) -> str:
        """See :meth:`AsyncFleet.call`."""
        return self._run(self._fleet.call(service, request, timeout))

    def goto(self, drone: str, x: float, y: float, z: Optional[float] = None) -> str:
        """See :meth:`AsyncFleet.goto`."""
        return self._run(self._fleet.goto(drone, x, y, z))

    def goals(self, goals: Mapping[str, Point]) -> str:
        """See :meth:`AsyncFleet.goals`."""
        return self._run(self._fleet.goals(goals))

    def land(self, drone: str) -> str:
        """See :meth:`AsyncFleet.land`."""
        return self._run(self._fleet.land(drone))

    def takeoff(self, drone: str) -> str:
        """See :meth:`AsyncFleet.takeoff`."""
        return self._run(self._fleet.takeoff(drone))

    def land_all(self) -> str:
        """See :meth:`AsyncFleet.land_all`."""
        return self._run(self._fleet.land_all())

    def hold_all(self) -> str:
        """See :meth:`AsyncFleet.hold_all`."""
        return self._run(self._fleet.hold_all())

    def resume_all(self) -> str:
        """See :meth:`AsyncFleet.resume_all`."""
        return self._run(self._fleet.resume_all())

    def emergency_stop(self, drone: Optional[str] = None) -> str:
        """See :meth:`AsyncFleet.emergency_stop`."""
        return self._run(self._fleet.emergency_stop(drone))

    def wait_until(self, predicate: Callable[["Fleet"], bool], timeout: float = 60.0) -> None:
        """See :meth:`AsyncFleet.wait_until`; ``predicate`` is given this :class:`Fleet`."""
        self._run(self._fleet.wait_until(lambda _: predicate(self), timeout))

    def wait_flying(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """See :meth:`AsyncFleet.wait_flying`."""
        self._run(self._fleet.wait_flying(drones, timeout))

    def wait_arrived(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """See :meth:`AsyncFleet.wait_arrived`."""
        self._run(self._fleet.wait_arrived(drones, timeout))

    def wait_landed(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """See :meth:`AsyncFleet.wait_landed`."""
        self._run(self._fleet.wait_landed(drones, timeout))

"""The asyncio client: one connection to a running ``rpf sim`` or ``rpf fly``."""

from __future__ import annotations

import asyncio
import json
import math
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import websockets
from websockets.typing import Subprotocol

from . import protocol
from .errors import CommandRefused, DroneFailed, FlightOver, RpfError, Timeout
from .state import DroneState, parse_rows

DRONES_TOPIC = "/station/drones"
LOG_TOPIC = "/station/log"

#: A goal: ``(x, y)`` or ``(x, y, z)``, m.
Point = Sequence[float]
#: Drones to wait on: one name, several, or ``None`` for every drone of the fleet.
Drones = Union[str, Iterable[str], None]


def _goal(drone: str, point: Point) -> Dict[str, Any]:
    if len(point) not in (2, 3):
        raise ValueError(f"{drone}: a goal is (x, y) or (x, y, z), m; got {tuple(point)}")
    goal: Dict[str, Any] = {"drone": drone, "x": float(point[0]), "y": float(point[1])}
    if len(point) == 3:
        goal["z"] = float(point[2])
    return goal


class AsyncFleet:
    """A connection to rpf's live view (docs/python.md).

    Open it with :meth:`connect`; it reads the fleet's state as it streams
    (:attr:`drones`, :attr:`log`) and sends the operator's commands, each checked by the
    station: a refused one raises :class:`CommandRefused` with the station's reason.
    """

    def __init__(self, ws: Any) -> None:
        self._ws = ws
        self._channels: Dict[str, int] = {}
        self._services: Dict[str, int] = {}
        self._subscribed: Dict[int, str] = {}
        self._drones: Dict[str, DroneState] = {}
        self._t = 0.0
        self._log: List[Tuple[str, str]] = []
        self._calls: Dict[int, "asyncio.Future[protocol.Response]"] = {}
        self._next_call = 1
        self._sent_goals: Dict[str, Tuple[float, float]] = {}
        # Station time each drone's (and every drone's) last command was taken at: a state
        # published before it says nothing of what the command did.
        self._after: Dict[str, float] = {}
        self._after_all = float("-inf")
        self._changed = asyncio.Event()
        self._closed = False
        self._reader: Optional["asyncio.Task[None]"] = None

    @classmethod
    async def connect(cls, url: str = "ws://127.0.0.1:8765", timeout: float = 10.0) -> "AsyncFleet":
        """Connects to the live view at ``url`` (``rpf sim`` prints it: ``live view:
        ws://…``) and waits, at most ``timeout`` s, until the fleet's first state and the
        station's services are known."""
        try:
            ws = await websockets.connect(
                url, subprotocols=[Subprotocol(protocol.SUBPROTOCOL)], max_size=None, open_timeout=timeout
            )
        except (OSError, asyncio.TimeoutError, websockets.exceptions.WebSocketException) as e:
            raise RpfError(f"cannot connect to {url}: {e}") from e
        fleet = cls(ws)
        fleet._reader = asyncio.get_running_loop().create_task(fleet._read())
        try:
            await fleet.wait_until(lambda f: bool(f._drones) and "goal" in f._services, timeout)
        except BaseException:
            await fleet.close()
            raise
        return fleet

    async def close(self) -> None:
        """Closes the connection (the flight goes on)."""
        await self._ws.close()
        if self._reader is not None:
            try:
                await self._reader
            except Exception:
                pass

    async def __aenter__(self) -> "AsyncFleet":
        return self

    async def __aexit__(self, *_: Any) -> None:
        await self.close()

    # What the station says.

    @property
    def names(self) -> List[str]:
        """The enabled drones, in the fleet file's order."""
        return list(self._drones)

    @property
    def drones(self) -> Dict[str, DroneState]:
        """Each enabled drone's latest state, by name."""
        return dict(self._drones)

    def drone(self, name: str) -> DroneState:
        """Drone ``name``'s latest state."""
        try:
            return self._drones[name]
        except KeyError:
            raise RpfError(f"no drone named {name!r} streams (it has {', '.join(self._drones)})") from None

    @property
    def t(self) -> float:
        """Station time of the latest state, s."""
        return self._t

    @property
    def log(self) -> List[Tuple[str, str]]:
        """Every line the station told the operator since the connection opened:
        ``(level, text)``, level ``"info"`` or ``"warning"``."""
        return list(self._log)

    @property
    def closed(self) -> bool:
        """The station closed the connection: the flight is over."""
        return self._closed

    # Commands.

    async def call(self, service: str, request: Optional[Mapping[str, Any]] = None, timeout: float = 10.0) -> str:
        """Calls one of the station's services (docs/live.md, "Services"); returns its
        answer's message, or raises :class:`CommandRefused` with the station's reason."""
        answer = await self._call(service, request, timeout)
        drones: List[str] = []
        if request and isinstance(request.get("drone"), str):
            drones = [request["drone"]]
        elif request and isinstance(request.get("goals"), list):
            drones = [str(g.get("drone")) for g in request["goals"] if isinstance(g, Mapping)]
        t = answer.get("t")
        if isinstance(t, (int, float)):
            if drones:
                for d in drones:
                    self._after[d] = float(t)
            else:
                self._after_all = float(t)
        return str(answer.get("message", ""))

    async def _call(self, service: str, request: Optional[Mapping[str, Any]], timeout: float) -> Dict[str, Any]:
        if self._closed:
            raise FlightOver("the flight is over: the station closed the connection")
        if service not in self._services:
            raise RpfError(f"the station has no service {service!r} (it has {', '.join(sorted(self._services))})")
        call_id = self._next_call
        self._next_call += 1
        answer: "asyncio.Future[protocol.Response]" = asyncio.get_running_loop().create_future()
        self._calls[call_id] = answer
        await self._ws.send(protocol.service_call(self._services[service], call_id, dict(request or {})))
        try:
            response = await asyncio.wait_for(answer, timeout)
        except asyncio.TimeoutError:
            raise Timeout(f"{service}: no answer within {timeout} s") from None
        finally:
            self._calls.pop(call_id, None)
        if response.error is not None:
            raise CommandRefused(service, response.error)
        return dict(response.payload or {})

    async def goto(self, drone: str, x: float, y: float, z: Optional[float] = None) -> str:
        """Sends ``drone`` to (x, y), m, at height ``z`` if given (else the height it flies
        at), to land there once the fleet has arrived; it replaces its remaining legs."""
        point = (x, y) if z is None else (x, y, z)
        answer = await self.call("goal", _goal(drone, point))
        self._sent_goals[drone] = (float(x), float(y))
        return answer

    async def goals(self, goals: Mapping[str, Point]) -> str:
        """Goals for several drones, checked together and taken or refused as one (a
        swap: each goal alone would end on the other drone's): ``{"cf1": (x, y), "cf2":
        (x, y, z)}``."""
        batch = [_goal(d, p) for d, p in goals.items()]
        answer = await self.call("goals", {"goals": batch})
        for g in batch:
            self._sent_goals[g["drone"]] = (g["x"], g["y"])
        return answer

    async def land(self, drone: str) -> str:
        """Lands ``drone`` where it is."""
        return await self.call("land", {"drone": drone})

    async def takeoff(self, drone: str) -> str:
        """Takes a drone that landed off again: it hovers where it stands until sent a goal
        (the fleet takes off together by itself; docs/live.md, "Mission rules")."""
        answer = await self.call("takeoff", {"drone": drone})
        self._sent_goals.pop(drone, None)
        return answer

    async def land_all(self) -> str:
        """Lands every drone (as Ctrl-C); the flight then ends."""
        return await self.call("land_all")

    async def hold_all(self) -> str:
        """Every flying drone holds where it is until :meth:`resume_all`."""
        return await self.call("hold_all")

    async def resume_all(self) -> str:
        """Ends :meth:`hold_all`: the drones fly on."""
        return await self.call("resume_all")

    async def emergency_stop(self, drone: Optional[str] = None) -> str:
        """Motors off now: on ``drone`` alone, or (``None``) on every drone, which ends the
        flight. A stopped drone falls and needs a reboot."""
        return await self.call("emergency_stop", {} if drone is None else {"drone": drone})

    # Waiting.

    async def wait_until(self, predicate: Callable[["AsyncFleet"], bool], timeout: float = 60.0) -> None:
        """Waits until ``predicate(fleet)`` holds, re-checked at every state; raises
        :class:`Timeout` after ``timeout`` s, :class:`FlightOver` if the flight ends first."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while not predicate(self):
            if self._closed:
                raise FlightOver("the flight ended before the wait was over")
            left = deadline - loop.time()
            if left <= 0:
                raise Timeout(f"not within {timeout} s")
            event = self._changed
            try:
                await asyncio.wait_for(event.wait(), left)
            except asyncio.TimeoutError:
                pass

    def _names(self, drones: Drones) -> List[str]:
        if drones is None:
            return self.names
        names = [drones] if isinstance(drones, str) else list(drones)
        for n in names:
            self.drone(n)
        return names

    async def _wait_each(self, drones: Drones, what: str, done: Callable[[str, DroneState], bool],
                         hopeless: Callable[[DroneState], bool], timeout: float) -> None:
        names = self._names(drones)

        def check(f: "AsyncFleet") -> bool:
            for n in names:
                s = f._drones[n]
                if f._current(n, s) and not done(n, s) and hopeless(s):
                    raise DroneFailed(n, s.phase, what)
            return all(f._current(n, f._drones[n]) and done(n, f._drones[n]) for n in names)

        await self.wait_until(check, timeout)

    async def wait_flying(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """Waits until the drones are in the air under the planner (flying or holding)."""
        await self._wait_each(drones, "flying", lambda _, s: s.flying,
                              lambda s: s.ended or s.mission_phase == "landing", timeout)

    def _current(self, name: str, s: DroneState) -> bool:
        """Whether ``s`` was published after this client's last command to the drone."""
        return s.t > max(self._after.get(name, float("-inf")), self._after_all)

    def _at_goal(self, name: str, s: DroneState) -> bool:
        sent = self._sent_goals.get(name)
        same = sent is None or math.hypot(s.goal.x - sent[0], s.goal.y - sent[1]) < 1e-6
        return s.arrived and same

    async def wait_arrived(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """Waits until the drones hover at their goals (the last goal sent to them, if
        this client sent one)."""
        await self._wait_each(drones, "arriving", self._at_goal,
                              lambda s: s.ended or s.mission_phase == "landing", timeout)

    async def wait_landed(self, drones: Drones = None, timeout: float = 60.0) -> None:
        """Waits until the named drones have landed (raising :class:`DroneFailed` for one
        that ends otherwise); with ``None``, until every drone's mission has ended, however.

        The flight ends once every mission has: the station then closes the connection,
        maybe before its last state reaches this client. That end counts as landed for
        every drone whose last state was not a failure (the summary says how each ended)."""
        names = self._names(drones)
        try:
            if drones is None:
                await self.wait_until(
                    lambda f: all(f._current(n, s) and s.ended for n, s in f._drones.items()), timeout
                )
            else:
                await self._wait_each(names, "landed", lambda _, s: s.landed, lambda s: s.ended, timeout)
        except FlightOver:
            for n in names if drones is not None else []:
                s = self._drones[n]
                if s.ended and not s.landed:
                    raise DroneFailed(n, s.phase, "landed") from None

    # The connection.

    def _touch(self) -> None:
        event, self._changed = self._changed, asyncio.Event()
        event.set()

    async def _read(self) -> None:
        try:
            async for message in self._ws:
                if isinstance(message, str):
                    await self._on_text(message)
                else:
                    self._on_binary(message)
        except websockets.exceptions.ConnectionClosed:
            pass
        finally:
            self._closed = True
            for answer in self._calls.values():
                if not answer.done():
                    answer.set_exception(FlightOver("the station closed the connection before answering"))
            self._touch()

    async def _on_text(self, message: str) -> None:
        op, value = protocol.parse_text(message)
        if op == "advertise":
            for ch in value.get("channels", []):
                self._channels[str(ch["topic"])] = int(ch["id"])
            wanted = {}
            for topic in (DRONES_TOPIC, LOG_TOPIC):
                cid = self._channels.get(topic)
                if cid is not None and topic not in self._subscribed.values():
                    sid = len(self._subscribed) + 1
                    self._subscribed[sid] = topic
                    wanted[sid] = cid
            if wanted:
                await self._ws.send(protocol.subscribe(wanted))
        elif op == "advertiseServices":
            for s in value.get("services", []):
                self._services[str(s["name"])] = int(s["id"])
            self._touch()
        elif op == "serviceCallFailure":
            self._answer(protocol.failure(value))

    def _on_binary(self, message: bytes) -> None:
        parsed = protocol.parse_binary(message)
        if isinstance(parsed, protocol.Response):
            self._answer(parsed)
        elif isinstance(parsed, protocol.Data):
            topic = self._subscribed.get(parsed.subscription)
            if topic == DRONES_TOPIC:
                rows = json.loads(parsed.payload)
                self._drones = parse_rows(rows)
                self._t = float(rows.get("t", self._t))
                self._touch()
            elif topic == LOG_TOPIC:
                self._log.append(protocol.parse_log(parsed.payload))
                self._touch()

    def _answer(self, response: protocol.Response) -> None:
        answer = self._calls.get(response.call_id)
        if answer is not None and not answer.done():
            answer.set_result(response)

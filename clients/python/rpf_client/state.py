"""What the station says of each drone, as ``/station/drones`` streams it (docs/live.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional

# Mission phases after which a drone will do nothing more in this flight.
ENDED = ("done", "link lost", "land timeout", "emergency stopped")
# Phases in the air under the planner.
FLYING = ("flying", "holding")


@dataclass(frozen=True)
class Vec3:
    """A point, m, in the arena's frame (z up)."""

    x: float
    y: float
    z: float


@dataclass(frozen=True)
class DroneState:
    """One drone's row of ``/station/drones``.

    ``phase`` is what the operator reads ("flying", "held", "landing", …); ``mission_phase``
    is the mission's own, held or not ("holding": arrived at its goal and hovering there).
    """

    name: str
    phase: str
    mission_phase: str
    held: bool
    leg: int
    legs: int
    goal: Vec3
    position: Optional[Vec3]
    setpoint: Optional[Vec3]
    battery_v: Optional[float]
    link_quality: Optional[float]
    pose_age_s: Optional[float]
    eta: Optional[float]
    lambda_: Optional[float]
    t: float

    @property
    def flying(self) -> bool:
        """In the air under the planner (flying to its goal, or holding at it)."""
        return self.mission_phase in FLYING

    @property
    def arrived(self) -> bool:
        """At its goal and hovering there."""
        return self.mission_phase == "holding"

    @property
    def landed(self) -> bool:
        """Landed (and disarmed if it needed arming)."""
        return self.mission_phase == "done"

    @property
    def ended(self) -> bool:
        """Its mission is over, well or not (landed, refused, lost, stopped)."""
        return self.mission_phase in ENDED or self.mission_phase.startswith("refused")


def _vec(value: Any) -> Optional[Vec3]:
    if not isinstance(value, Mapping):
        return None
    try:
        return Vec3(float(value["x"]), float(value["y"]), float(value.get("z", 0.0)))
    except (KeyError, TypeError, ValueError):
        return None


def _num(value: Any) -> Optional[float]:
    return float(value) if isinstance(value, (int, float)) else None


def parse_rows(message: Mapping[str, Any]) -> Dict[str, DroneState]:
    """A ``/station/drones`` message as each drone's state, by name."""
    t = float(message.get("t", 0.0))
    out: Dict[str, DroneState] = {}
    for row in message.get("drones", []):
        phase = str(row.get("phase", ""))
        goal = _vec(row.get("goal")) or Vec3(float("nan"), float("nan"), float("nan"))
        out[str(row["name"])] = DroneState(
            name=str(row["name"]),
            phase=phase,
            mission_phase=str(row.get("mission_phase", phase)),
            held=bool(row.get("held", False)),
            leg=int(row.get("leg", 1)),
            legs=int(row.get("legs", 1)),
            goal=goal,
            position=_vec(row.get("position")),
            setpoint=_vec(row.get("setpoint")),
            battery_v=_num(row.get("battery_v")),
            link_quality=_num(row.get("link_quality")),
            pose_age_s=_num(row.get("pose_age_s")),
            eta=_num(row.get("eta")),
            lambda_=_num(row.get("lambda")),
            t=t,
        )
    return out

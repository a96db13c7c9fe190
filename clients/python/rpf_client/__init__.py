"""Script an rpf flight from Python (docs/python.md).

``Fleet`` blocks; ``AsyncFleet`` is the same for asyncio. Both connect to the live view of
a running ``rpf sim`` or ``rpf fly`` and send the operator's commands, each checked by the
station's rules.
"""

from .aio import AsyncFleet
from .errors import CommandRefused, DroneFailed, FlightOver, RpfError, Timeout
from .state import DroneState, Vec3
from .sync import Fleet

__all__ = [
    "AsyncFleet",
    "CommandRefused",
    "DroneFailed",
    "DroneState",
    "Fleet",
    "FlightOver",
    "RpfError",
    "Timeout",
    "Vec3",
]
__version__ = "0.1.0"

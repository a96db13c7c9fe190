"""The errors a script meets: a refusal carries the station's own reason."""

from __future__ import annotations


class RpfError(Exception):
    """Anything that went wrong talking to the station."""


class CommandRefused(RpfError):
    """The station refused a command; ``reason`` is its text, word for word.

    A refused command changed nothing (docs/live.md, "Control").
    """

    def __init__(self, command: str, reason: str) -> None:
        super().__init__(f"{command}: refused: {reason}")
        self.command = command
        self.reason = reason


class FlightOver(RpfError):
    """The station closed the connection: the flight has ended."""


class DroneFailed(RpfError):
    """A drone waited on ended in a phase that is not the one waited for (refused, link
    lost, land timeout, emergency stopped)."""

    def __init__(self, drone: str, phase: str, waiting_for: str) -> None:
        super().__init__(f"{drone} is {phase}: it will not be {waiting_for}")
        self.drone = drone
        self.phase = phase
        self.waiting_for = waiting_for


class Timeout(RpfError):
    """A wait ran out."""

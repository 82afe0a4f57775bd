"""Stand-ins for a robot process's links, for tests that step a ``RobotService`` by hand."""

from __future__ import annotations


class FakeLink:
    """The team link of a robot whose station says nothing and takes everything."""

    def poll(self, t: float) -> list:
        return []

    def take_events(self) -> list:
        return []

    def send(self, msg: object, t: float) -> None: ...

    def heartbeat_due(self, t: float) -> bool:
        return False

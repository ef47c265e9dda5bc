"""Who may talk to the studio: the Host and Origin policy shared by the HTTP API and the 3D scene.

Any web page the user opens can send requests to 127.0.0.1, so the studio answers only requests
addressed to itself (``Host`` is one of its own names: defeats DNS rebinding) and accepts
state-changing requests and websocket connections only from its own pages (``Origin`` absent, as
from curl or a script, or one of the studio's own origins).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LOOPBACK_NAMES", "OriginPolicy"]

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")


def _host_name(host: str) -> str:
    host = host.strip().lower()
    if ":" in host and not host.startswith("["):
        return f"[{host}]"  # a bare IPv6 address, as it appears in a Host header
    return host


@dataclass(frozen=True)
class OriginPolicy:
    """The names and ports the studio serves.

    Attributes:
        names: host names the studio answers to (lower case, IPv6 in brackets).
        ports: the ports it serves (the page and API, the 3D scene).
    """

    names: frozenset[str]
    ports: frozenset[int]

    @classmethod
    def for_server(cls, host: str, ports: tuple[int, ...]) -> OriginPolicy:
        """The policy of a studio bound to host (plus the loopback names) on these ports."""
        names = set(LOOPBACK_NAMES)
        if host not in ("0.0.0.0", "::", ""):
            names.add(_host_name(host))
        return cls(frozenset(names), frozenset(int(p) for p in ports))

    def host_allowed(self, host: str | None) -> bool:
        """Whether a Host header names this studio (a name it serves, and one of its ports if given)."""
        if not host:
            return False
        host = host.strip().lower()
        name, _, port = host.rpartition(":") if not host.endswith("]") else (host, "", "")
        if not name:  # no port
            name, port = host, ""
        if port and (not port.isdigit() or int(port) not in self.ports):
            return False
        return name in self.names

    def origin_allowed(self, origin: str | None) -> bool:
        """Whether an Origin header is absent (not a browser) or one of the studio's own pages."""
        if origin is None:
            return True
        origin = origin.strip().lower()
        for scheme in ("http://", "https://"):
            if origin.startswith(scheme):
                rest = origin[len(scheme) :]
                return "/" not in rest and ":" in rest.replace("[::1]", "") and self.host_allowed(rest)
        return False  # "null" (sandboxed frames, file://) and anything else

"""Who may talk to the studio: the Host and Origin policy shared by the HTTP API and the 3D scene.

Any web page the user opens can send requests to 127.0.0.1, so the studio answers only requests
addressed to itself (``Host`` is one of its own names: defeats DNS rebinding) and accepts
state-changing requests, websocket connections and the API's reads only from its own pages
(:meth:`OriginPolicy.request_allowed`).

A browser says who asks in two headers. ``Origin`` names the page, but a plain ``<img>`` or
``<script>`` GET carries none. ``Sec-Fetch-Site`` (Fetch Metadata, sent by Chromium, Firefox and
Safari on every request, and not settable by a page) says how the page relates to the studio:
``same-origin``, ``same-site`` (another port of the same host: the 3D scene, but also any other
server on 127.0.0.1), ``cross-site``, or ``none`` (the user typed the address or opened a bookmark).
Clients that are not browsers (curl, scripts) send neither header and are accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LOOPBACK_NAMES", "PAGE_PORT", "SCENE_PORT", "OriginPolicy"]

PAGE_PORT = 8000  # the default port of the page and the API
SCENE_PORT = 8080  # the default port of the 3D scene (viser)

_OWN_SITE = ("same-origin", "none")  # the studio's own page, or the user at the address bar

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

    def request_allowed(self, fetch_site: str | None, origin: str | None) -> bool:
        """Whether a request comes from the studio's own pages (or from no browser at all).

        Args:
            fetch_site: the ``Sec-Fetch-Site`` header, or None (curl, scripts, old browsers).
            origin: the ``Origin`` header, or None.

        An ``Origin`` that is present must be the studio's. A browser request from another site or
        another port (``cross-site``, ``same-site``) must also carry one: without it (an ``<img>``, a
        ``<script>``, a link) nothing says which page sent it, and another server on 127.0.0.1 is
        ``same-site`` too. The scene's page on the studio's other port sends its ``Origin`` with
        what it fetches, so it is accepted.
        """
        if not self.origin_allowed(origin):
            return False
        if fetch_site is None:
            return True
        fetch_site = fetch_site.strip().lower()
        if fetch_site in _OWN_SITE:
            return True
        return fetch_site in ("same-site", "cross-site") and origin is not None

    def page_origins(self, exclude_port: int | None = None) -> list[str]:
        """The studio's origins (``http://NAME:PORT``) on its ports but exclude_port, sorted, as a
        Content-Security-Policy source list accepts them.

        IPv6 names ([::1]) are left out: CSP's host-source grammar has no IPv6 literals (Chromium
        refuses ``http://[::1]:8000`` with a console error), so a page opened at [::1] cannot name
        itself; open it at 127.0.0.1 or localhost.
        """
        ports = sorted(p for p in self.ports if p != exclude_port)
        names = sorted(name for name in self.names if not name.startswith("["))
        return [f"http://{name}:{port}" for port in ports for name in names]

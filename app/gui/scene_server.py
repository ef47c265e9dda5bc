"""Start the viser server of the 3D scene without its own address banner.

The studio prints one address at start (its page, which embeds the scene); viser's banner would
print a second one that users do not need to open.
"""

from __future__ import annotations

import contextlib
import io

__all__ = ["open_scene_server"]


def open_scene_server(host: str, port: int, label: str = "Teaching studio"):
    """A ``viser.ViserServer`` on host:port, its start-up banner swallowed (nothing else is)."""
    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        return viser.ViserServer(host=host, port=port, label=label, verbose=False)

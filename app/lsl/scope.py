"""Where LSL discovery looks: this machine only, unless the user says otherwise.

LSL finds streams by multicast, which can reach the whole local network. liblsl reads its
configuration once, lazily, at its first use (the first outlet, inlet or resolve; neither
``import pylsl`` nor ``local_clock()`` reads it). pylsl 1.18.6 loads the bundled
``pylsl/lib/liblsl.so`` with ctypes when it is imported, and liblsl then takes its configuration,
in this order, from ``set_config_content``, the file named by ``LSLAPICFG``, ``lsl_api.cfg`` in
the working directory, ``~/lsl_api/lsl_api.cfg`` and ``/etc/lsl_api/lsl_api.cfg``.

So every module of this package reaches pylsl through :func:`lsl`, which fixes the scope first:
it writes a small configuration file, points ``LSLAPICFG`` at it (child processes inherit it) and
hands the same text to ``set_config_content`` (which wins over any file a user left lying around).
Under the machine scope every socket liblsl opens listens on loopback only (:mod:`app.lsl.loopback`).
"""

from __future__ import annotations

import os
import tempfile
import threading
from pathlib import Path
from types import ModuleType

from app.lsl.errors import StreamScopeError

__all__ = ["SCOPES", "applied_scope", "config_text", "lsl", "set_scope"]

SCOPES = ("machine", "link", "site", "organization", "global")  # liblsl's ResolveScope values
DEFAULT_SCOPE = "machine"

_lock = threading.Lock()
_applied: str | None = None  # the scope liblsl was configured with, once it was
_module: ModuleType | None = None


def config_text(scope: str) -> str:
    """The liblsl configuration (INI text) of a named scope.

    Args:
        scope: one of :data:`SCOPES`. ``machine`` also disables IPv6 and binds the discovery
            responder to 127.0.0.1, so that nothing is sent beyond the loopback interface (and
            :mod:`app.lsl.loopback` binds the outlets' data and time sockets there too).
    """
    if scope not in SCOPES:
        raise StreamScopeError(f"unknown LSL scope {scope!r}; valid scopes are {', '.join(SCOPES)} or a .cfg file")
    text = f"[multicast]\nResolveScope = {scope}\n"
    if scope == "machine":
        text += "ListenAddress = 127.0.0.1\n[ports]\nIPv6 = disable\n"
    # liblsl's own log (INFO lines at start, an ERR line when an outlet closes) would interleave with
    # our messages, which already say when a stream is stale, lost or back.
    return text + "[log]\nlevel = -3\n"


def _write_config(scope: str) -> tuple[Path, str]:
    """The configuration file and its text for a scope name or an existing .cfg path."""
    if scope in SCOPES:
        text = config_text(scope)
        folder = Path(tempfile.gettempdir()) / f"teaching-studio-lsl-{os.getuid() if hasattr(os, 'getuid') else 0}"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"lsl_api_{scope}.cfg"
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            part = path.with_name(f".{path.name}.{os.getpid()}.part")
            part.write_text(text, encoding="utf-8")
            os.replace(part, path)  # atomic: another process never reads half a file
        return path, text
    path = Path(scope).expanduser()
    if not path.is_file():
        raise StreamScopeError(
            f"the LSL scope {scope!r} is neither a scope name ({', '.join(SCOPES)}) nor an existing .cfg file"
        )
    try:
        return path.resolve(), path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise StreamScopeError(f"cannot read the LSL configuration {path}: {error}") from None


def set_scope(scope: str = DEFAULT_SCOPE) -> Path:
    """Fix the discovery scope before liblsl's first use.

    Args:
        scope: a name of :data:`SCOPES` (``machine``: this computer only) or the path of a liblsl
            configuration file (``lsl_api.cfg``) to use as it is.

    Returns:
        The configuration file ``LSLAPICFG`` now names.

    Raises:
        StreamScopeError: an unknown name or a missing file, or a different scope after liblsl
            was configured (it reads its configuration only once per process).
    """
    global _applied
    if scope not in SCOPES and not Path(scope).expanduser().is_file():
        raise StreamScopeError(
            f"the LSL scope {scope!r} is neither a scope name ({', '.join(SCOPES)}) nor an existing .cfg file"
        )
    with _lock:
        if _applied is not None:
            if _applied != scope:
                raise StreamScopeError(
                    f"LSL is already running with scope {_applied!r} in this process; the scope {scope!r} "
                    "must be chosen before the first stream is discovered or opened (restart with --lsl-scope)"
                )
            return Path(os.environ["LSLAPICFG"])
        path, text = _write_config(scope)
        os.environ["LSLAPICFG"] = str(path)
        import pylsl  # loads liblsl; its configuration is read later, at first use

        pylsl.set_config_content(text)
        if scope == "machine":  # liblsl binds its data and time sockets to every interface: loopback instead
            from pylsl.lib import libpath

            from app.lsl.loopback import bind_loopback

            bind_loopback(libpath)
        _applied = scope
        return path


def applied_scope() -> str | None:
    """The scope liblsl runs with in this process, or None before the first use."""
    return _applied


def lsl() -> ModuleType:
    """The pylsl module, with the scope fixed (machine scope unless :func:`set_scope` said otherwise)."""
    global _module
    if _module is None:
        if _applied is None:
            set_scope(DEFAULT_SCOPE)
        import pylsl

        _module = pylsl
    return _module

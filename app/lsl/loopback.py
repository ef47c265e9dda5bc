"""Under the machine scope, every socket liblsl opens listens on the loopback interface only.

liblsl's configuration can keep discovery on this machine (``ResolveScope = machine``) and bind the
discovery responder to an address (``ListenAddress``), but an outlet's data server (TCP) and its
time service (UDP) always bind to every interface (liblsl 1.16-1.18, ``bind_port_in_range`` binds
``endpoint(protocol, port)``): anyone on the network could connect to the Stiffness outlet and read
the live stiffness of the person at the armband.

So, for the machine scope, :func:`bind_loopback` replaces liblsl's own entry for ``bind`` (its
global offset table slot: liblsl calls the C library's ``bind`` through it) with a function that
turns the wildcard address (0.0.0.0, ::) into the loopback address (127.0.0.1, ::1) before calling
the C library's ``bind``. Nothing else changes: the same ports, the same protocol, the same
behaviour for a caller on this machine. The replacement is installed once per process, before
liblsl opens its first socket; other libraries' ``bind`` calls are untouched. Where it cannot be
installed (not Linux, an unexpected library layout) it says so and changes nothing.
"""

from __future__ import annotations

import ctypes
import logging
import os
import struct
import threading

__all__ = ["bind_loopback", "installed"]

log = logging.getLogger(__name__)

_AF_INET, _AF_INET6 = 2, 10
_RELOCATIONS = {  # e_machine -> relocation types that fill a slot with a symbol's address
    62: (6, 7),  # x86-64: R_X86_64_GLOB_DAT, R_X86_64_JUMP_SLOT
    183: (1025, 1026),  # AArch64: R_AARCH64_GLOB_DAT, R_AARCH64_JUMP_SLOT
}
_BIND = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_uint32, use_errno=True)

_lock = threading.Lock()
_installed: str | None = None  # the library path the replacement was installed in
_keep: list = []  # the callback and the C library handle must live as long as the process


def installed() -> str | None:
    """The library whose ``bind`` goes to the loopback interface, or None."""
    return _installed


def _slots(path: str, symbol: str) -> list[int]:
    """Offsets (from the load address) of the slots through which a shared library calls ``symbol``."""
    with open(path, "rb") as handle:
        data = handle.read()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise OSError("not a 64-bit little-endian ELF library")
    machine = struct.unpack_from("<H", data, 18)[0]
    if machine not in _RELOCATIONS:
        raise OSError(f"unsupported machine {machine}")
    section_offset = struct.unpack_from("<Q", data, 40)[0]
    entry_size, count = struct.unpack_from("<HH", data, 58)
    sections = []
    for k in range(count):
        name, kind, _, _, offset, size, link, _, _, entsize = struct.unpack_from(
            "<IIQQQQIIQQ", data, section_offset + k * entry_size
        )
        sections.append((kind, offset, size, link, entsize))
    out = []
    for kind, offset, size, link, entsize in sections:
        if kind != 4 or entsize != 24:  # SHT_RELA
            continue
        _, symbols_offset, symbols_size, strings_index, _ = sections[link]
        strings_offset = sections[strings_index][1]
        for position in range(offset, offset + size, 24):
            r_offset, r_info, _ = struct.unpack_from("<QQq", data, position)
            if (r_info & 0xFFFFFFFF) not in _RELOCATIONS[machine]:
                continue
            index = r_info >> 32
            if (index + 1) * 24 > symbols_size:
                continue
            name_offset = struct.unpack_from("<I", data, symbols_offset + index * 24)[0]
            end = data.index(b"\0", strings_offset + name_offset)
            if data[strings_offset + name_offset : end] == symbol.encode():
                out.append(r_offset)
    return out


def _load_address(path: str) -> int:
    """Where the library is mapped in this process (its mapping of file offset 0)."""
    real = os.path.realpath(path)
    with open("/proc/self/maps") as maps:
        for line in maps:
            fields = line.split()
            if len(fields) >= 6 and os.path.realpath(fields[5]) == real and int(fields[2], 16) == 0:
                return int(fields[0].split("-")[0], 16)
    raise OSError(f"{real} is not mapped in this process")


def _loopback_bind(libc):
    real = libc.bind
    real.argtypes = (ctypes.c_int, ctypes.c_void_p, ctypes.c_uint32)
    real.restype = ctypes.c_int

    def bind(fd: int, address: int, length: int) -> int:
        if address and length >= 16:
            family = ctypes.c_ushort.from_address(address).value
            raw = ctypes.string_at(address, length)
            if family == _AF_INET and raw[4:8] == b"\0\0\0\0":
                loop = ctypes.create_string_buffer(raw[:4] + b"\x7f\0\0\x01" + raw[8:], length)
                return real(fd, ctypes.addressof(loop), length)
            if family == _AF_INET6 and length >= 24 and raw[8:24] == bytes(16):
                loop = ctypes.create_string_buffer(raw[:8] + bytes(15) + b"\x01" + raw[24:], length)
                return real(fd, ctypes.addressof(loop), length)
        return real(fd, address, length)

    return _BIND(bind)


def _writable(address: int) -> bool:
    """Whether the page holding address is mapped writable now (/proc/self/maps)."""
    with open("/proc/self/maps") as maps:
        for line in maps:
            span, perms = line.split()[:2]
            low, high = (int(x, 16) for x in span.split("-"))
            if low <= address < high:
                return "w" in perms
    raise OSError(f"address {address:#x} is not mapped")


def _write_slot(libc, slot: int, value: int) -> None:
    """Write a pointer into a library's slot; a read-only page (RELRO) is opened for the write and closed again."""
    if _writable(slot):
        ctypes.c_void_p.from_address(slot).value = value
        return
    page = os.sysconf("SC_PAGE_SIZE")
    start = ctypes.c_void_p(slot & ~(page - 1))
    mprotect = libc.mprotect
    mprotect.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int)
    if mprotect(start, page, 0x1 | 0x2) != 0:  # PROT_READ | PROT_WRITE
        raise OSError(ctypes.get_errno(), "cannot make the library's slot writable")
    ctypes.c_void_p.from_address(slot).value = value
    mprotect(start, page, 0x1)  # PROT_READ, as it was


def bind_loopback(library_path: str) -> bool:
    """Make every ``bind`` of a loaded library (liblsl) listen on loopback instead of every interface.

    Args:
        library_path: the shared library (``pylsl.lib.libpath``), already loaded in this process.

    Returns:
        True when installed (now or before), False when it could not be (logged once).
    """
    global _installed
    with _lock:
        if _installed is not None:
            return True
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            slots = _slots(library_path, "bind")
            if not slots:
                raise OSError("the library calls no bind")
            base = _load_address(library_path)
            replacement = _loopback_bind(libc)
            pointer = ctypes.cast(replacement, ctypes.c_void_p).value
            for slot in slots:
                _write_slot(libc, base + slot, pointer)
        except (OSError, ValueError, struct.error, AttributeError) as error:
            log.warning("LSL outlets will listen on every interface, not on loopback only: %s", error)
            return False
        _keep.extend([replacement, libc])
        _installed = os.path.realpath(library_path)
        return True

"""Parsing an uploaded file off the server's threads: a large text is parsed in a child process.

Parsing millions of rows is Python work that holds the GIL; in a thread of the server's process it
would starve the event loop (the page and /api/health would stall for seconds). The child ends with
the studio (:func:`_watch_parent`).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from app.errors import StorageError

__all__ = ["parse_in_child"]

_PARSE_IN_PROCESS_CHARS = 4 * 2**20  # larger texts are parsed in a child process
_PARSER: ProcessPoolExecutor | None = None
_PARSER_LOCK = threading.Lock()
_ORPHAN_POLL_S = 0.2  # how often the parser's child looks whether the studio is still there


def _watch_parent(parent: int) -> None:
    """In the parser's child: exit as soon as the studio that started it is gone (killed, even by SIGKILL).

    A thread polls the parent's pid: when the parent dies, the child is re-parented and os.getppid()
    changes. (PR_SET_PDEATHSIG would fire when the *thread* that spawned the child ends, and the
    studio spawns it from a worker thread that may end while the studio runs.) Once the child is
    gone, multiprocessing's resource tracker sees its pipe close and ends too.
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_ORPHAN_POLL_S)
        os._exit(0)

    if os.getppid() != parent:
        os._exit(0)
    threading.Thread(target=watch, name="studio-parent-watch", daemon=True).start()


def parse_in_child(parse, text: str):
    """parse(text), in a child process for large texts.

    Parsing millions of rows is Python work that holds the GIL; in a thread of this process it
    would starve the server's event loop (the page and /api/health would stall for seconds). The
    child ends with the studio (:func:`_watch_parent`).
    """
    global _PARSER
    if len(text) < _PARSE_IN_PROCESS_CHARS:
        return parse(text)
    for attempt in range(2):
        with _PARSER_LOCK:
            if _PARSER is None:
                _PARSER = ProcessPoolExecutor(
                    max_workers=1,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_watch_parent,
                    initargs=(os.getpid(),),
                )
            pool = _PARSER
        try:
            return pool.submit(parse, text).result()
        except BrokenProcessPool:  # the child was killed (out of memory, say): a new one, once
            with _PARSER_LOCK:
                if _PARSER is pool:
                    _PARSER = None
            if attempt:
                raise StorageError("the file could not be parsed: its parser process ended; try again") from None
    raise AssertionError("unreachable")

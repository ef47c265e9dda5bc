"""server.py whose atomic writes stop half-way while a flag file exists, for the kill-during-save test.

The flag's path is in the environment (STUDIO_TEST_HOLD_WRITES); the test creates it before the save
it kills, so earlier saves run at full speed. The pause is injected here, in the test's own process,
not in the production code.
"""

import os
import sys
import threading
from pathlib import Path

import app.io.atomic as atomic
from app.cli.serve import main

FLAG = Path(os.environ["STUDIO_TEST_HOLD_WRITES"])
_STOP = threading.Event()  # never set: the wait below ends when the flag goes (or the test kills the server)


def _held_write(handle, text: str) -> None:
    half = len(text) // 2
    handle.write(text[:half])
    handle.flush()
    while FLAG.exists() and not _STOP.wait(0.05):  # held half-written while the test wants it so
        pass
    handle.write(text[half:])


atomic._write = _held_write

if __name__ == "__main__":
    sys.exit(main())

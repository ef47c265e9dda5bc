"""server.py with every atomic write paused half-way (3 s), for the kill-during-save test.

The pause is injected here, in the test's own process, not in the production code.
"""

import sys
import time

import app.io.atomic as atomic
from app.cli.serve import main


def _slow_write(handle, text: str) -> None:
    half = len(text) // 2
    handle.write(text[:half])
    handle.flush()
    time.sleep(3.0)
    handle.write(text[half:])


atomic._write = _slow_write

if __name__ == "__main__":
    sys.exit(main())

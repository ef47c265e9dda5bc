"""The studio's state, shared by the HTTP API, the 3D GUI and every browser tab.

:class:`Studio` (app.studio.facade) is the one object every face calls; behind it, one module a concept:
the current calibration (``calibration``), the admission of heavy work (``admission``), what exports derive
from a result (``exports``), the results it hands out (``stored``) and the parsing of large uploads in a
child process (``parser``).
"""

from app.studio.calibration import CALIBRATION_FILE
from app.studio.facade import Studio
from app.studio.stored import Export, StoredResult

__all__ = ["CALIBRATION_FILE", "Export", "StoredResult", "Studio"]

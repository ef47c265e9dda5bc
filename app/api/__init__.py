"""The HTTP API (FastAPI): one router module per concept, composed in app/api/app.py."""

from app.api.app import create_app
from app.api.schema import OptimizeRequest
from app.api.uploads import MAX_UPLOAD_BYTES

__all__ = ["MAX_UPLOAD_BYTES", "OptimizeRequest", "create_app"]

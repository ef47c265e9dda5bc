"""The HTTP API (FastAPI)."""

from app.api.routes import MAX_UPLOAD_BYTES, OptimizeRequest, create_app

__all__ = ["MAX_UPLOAD_BYTES", "OptimizeRequest", "create_app"]

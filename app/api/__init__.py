"""The studio's REST API (FastAPI): routes over :class:`app.service.Studio`, errors mapped in one place.

``create_app`` (:mod:`app.main`) installs :func:`install_error_handlers` and includes
:data:`router` (``/api/...`` plus the landing page).
"""

from app.api.errors import install_error_handlers
from app.api.routes import router

__all__ = ["install_error_handlers", "router"]

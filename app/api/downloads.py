"""Files sent as downloads: the body, its media type and a Content-Disposition with the file's name."""

from __future__ import annotations

from fastapi import Response

from app.io.trajectories import TrajectoryFile


def attachment(file: TrajectoryFile, headers: dict[str, str] | None = None) -> Response:
    """``file`` as a download named by its file name, with extra ``headers``."""
    disposition = f'attachment; filename="{file.filename}"'
    return Response(
        file.content,
        media_type=file.media_type,
        headers={"Content-Disposition": disposition, **(headers or {})},
    )

"""Drake's Meshcat, bound to localhost, and the recording of a run as one HTML file."""

from __future__ import annotations

from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams


def start_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on localhost only (Drake's default host binds every interface).

    Args:
        port: TCP port; None lets Drake pick a free one (7000 and up).
    """
    params = MeshcatParams()
    params.host = "localhost"
    if port is not None:
        params.port = port
    return Meshcat(params)


def save_recording(meshcat: Meshcat, path) -> Path:
    """Write the Meshcat scene (with its published recording) as one self-contained HTML
    file: Drake's JavaScript is embedded, no server or internet is needed to replay it."""
    path = Path(path)
    path.write_text(meshcat.StaticHtml())
    return path

"""Visualisation: meshcat scenes (live server or static page) and matplotlib figures.

- :func:`show` starts a meshcat server on 127.0.0.1 and sends it the animated scene of a
  trajectory; it returns a :class:`Viewer` whose ``url`` to open and ``stop()`` to end it.
- :func:`export_html` writes the same scene as a self-contained HTML page.

Both take anything with ``t`` (N,) and ``q`` (N, nq) and optional ``aero_frames`` (see
:mod:`insectdyn.viz.export` for the keys and the saved-file format). meshcat, Pinocchio's
visualiser and ZeroMQ are imported only when a scene is built, so importing this package is cheap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pathlib import Path

    from insectdyn.viz.meshcat_scene import SceneOptions, SceneSummary
    from insectdyn.viz.server import MeshcatServer

__all__ = ["Viewer", "export_html", "show"]


@dataclass
class Viewer:
    """A live scene: the server showing it, its URL and the scene summary."""

    server: MeshcatServer
    summary: SceneSummary

    @property
    def url(self) -> str:
        return self.server.web_url

    def stop(self) -> None:
        """Stop the server process (and everything in its process group)."""
        self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def show(
    result_or_trajectory: Any,
    model: Any = None,
    *,
    port: int | None = None,
    search_port: bool = True,
    options: SceneOptions | None = None,
    open_browser: bool = False,
) -> Viewer:
    """Serve the animated scene of a trajectory on 127.0.0.1; returns the running :class:`Viewer`.

    ``port`` is the first web port tried (default 7000, the next free one if busy); with
    ``search_port=False`` a busy port raises :class:`insectdyn.viz.server.PortInUseError`.
    ``model`` defaults to the recording's URDF, else ``insectdyn.load_model()``.
    """
    from insectdyn.viz.export import as_recording, record_scene, resolve_model
    from insectdyn.viz.server import start_server

    rec = as_recording(result_or_trajectory)
    commands, summary = record_scene(resolve_model(model, rec), rec, options)
    server = start_server(port, search=search_port)
    try:
        server.send_commands(commands)
    except BaseException:
        server.stop()
        raise
    if open_browser:
        import webbrowser

        webbrowser.open(server.web_url, new=2)
    return Viewer(server, summary)


def export_html(
    result_or_trajectory: Any,
    path: str | Path,
    model: Any = None,
    *,
    options: SceneOptions | None = None,
    title: str = "insectdyn",
) -> SceneSummary:
    """Write the animated scene as one self-contained HTML file (no server, no network)."""
    from insectdyn.viz import export

    return export.export_html(result_or_trajectory, path, model, options, title)

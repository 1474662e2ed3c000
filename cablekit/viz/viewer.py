"""The viewer interface every visualisation backend implements."""

from __future__ import annotations

import abc
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from numpy.typing import ArrayLike

from cablekit.errors import CablekitError, ViewerError
from cablekit.robots import CableRobot

__all__ = ["Viewer"]


class Viewer(abc.ABC):
    """A 3-D scene of cable robots that can be exported as one HTML file.

    Cables are drawn as the polylines given (straight routes or sagging
    catenary curves) and coloured by tension (see :mod:`cablekit.viz.colors`).
    Use as a context manager so a backend's server never outlives its scene.
    """

    @abc.abstractmethod
    def show(
        self,
        robot: CableRobot,
        q: ArrayLike,
        *,
        tensions: ArrayLike | None = None,
        cable_points: Sequence[ArrayLike] | None = None,
    ) -> None:
        """Draw ``robot`` at configuration ``q`` (nq,).

        Args:
            robot: The robot.
            q: Configuration ``(nq,)``.
            tensions: ``(m,)`` cable tensions [N]; ``None`` draws the static
                equilibrium tensions.
            cable_points: Per cable a ``(k, 3)`` polyline [m], winch end first;
                ``None`` draws the straight route.
        """

    @abc.abstractmethod
    def animate(
        self,
        robot: CableRobot,
        times: ArrayLike,
        qs: ArrayLike,
        *,
        tensions: ArrayLike | None = None,
        cable_points: Sequence[ArrayLike] | None = None,
        speed: float = 1.0,
    ) -> None:
        """Draw ``robot`` moving through ``qs`` ``(n, nq)`` at ``times`` ``(n,)`` [s].

        Args:
            robot: The robot.
            times: Sample times [s], increasing.
            qs: Configurations ``(n, nq)``.
            tensions: ``(n, m)`` tensions [N], or ``None`` for static equilibrium.
            cable_points: Per cable ``(n, k, 3)`` polylines [m], or ``None``
                for straight routes; ``k`` is fixed per cable.
            speed: Playback speed factor (2 plays twice as fast) [-].
        """

    @abc.abstractmethod
    def show_urdf(
        self,
        urdf: str | Path,
        q: ArrayLike | None = None,
        *,
        package_dirs: Sequence[str | Path] = (),
        meshes: str = "visual",
    ) -> None:
        """Draw any URDF with its meshes at ``q`` (default: the neutral configuration)."""

    @abc.abstractmethod
    def frame(
        self,
        *,
        azimuth: float = -60.0,
        elevation: float = 25.0,
        around: ArrayLike | None = None,
    ) -> None:
        """Point the camera so everything drawn (or the points ``around``) fills the view."""

    @abc.abstractmethod
    def static_html(self) -> str:
        """The scene as one self-contained HTML page."""

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` and return it.

        Raises:
            ViewerError: The file cannot be written (the message says why).
        """
        from cablekit.io import write_text

        target = Path(path)
        text = self.static_html()
        try:
            write_text(target, text)  # atomically: a killed run leaves no half page
        except CablekitError as exc:
            raise ViewerError(
                f"cannot write the scene: {exc}; give a writable file path", target
            ) from None
        return target

    def close(self) -> None:  # noqa: B027  (no-op unless the backend holds resources)
        """Release the backend's resources (servers, sockets)."""

    def __enter__(self) -> Viewer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

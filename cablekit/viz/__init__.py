"""Visual checks: meshcat scenes of cable robots, exported as self-contained HTML.

One interface (:class:`Viewer`), one backend (:class:`MeshcatViewer`); the
tension colour scale is documented in :mod:`cablekit.viz.colors`.
"""

from cablekit.viz.cable_state import static_tensions
from cablekit.viz.colors import INFEASIBLE_COLOR, TensionColorScale
from cablekit.viz.framing import CameraView, fit_camera
from cablekit.viz.meshcat_scene import MeshcatViewer
from cablekit.viz.static_html import EmbeddedScene, SceneRecorder, scene_page
from cablekit.viz.viewer import Viewer

__all__ = [
    "INFEASIBLE_COLOR",
    "CameraView",
    "EmbeddedScene",
    "MeshcatViewer",
    "SceneRecorder",
    "TensionColorScale",
    "Viewer",
    "fit_camera",
    "scene_page",
    "static_tensions",
]

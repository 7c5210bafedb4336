"""viz: MeshCat views of pkm-kinematics robots (depends on pkm; pkm never imports it).

Install with ``pip install 'pkm-kinematics[viz]'``.
"""

from __future__ import annotations

from .server import MeshcatServer
from .viewer import DEFAULT_COLOURS, Viewer, case_viewer, default_task, import_meshcat, kappa_colour

__all__ = [
    "DEFAULT_COLOURS",
    "MeshcatServer",
    "Viewer",
    "case_viewer",
    "default_task",
    "import_meshcat",
    "kappa_colour",
]

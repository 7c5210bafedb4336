"""viz: MeshCat views of pkm-kinematics robots (depends on pkm; pkm never imports it).

Install with ``pip install 'pkm-kinematics[viz]'``.
"""

from __future__ import annotations

from .server import MeshcatServer
from .viewer import Viewer, case_viewer, import_meshcat, kappa_colour

__all__ = ["MeshcatServer", "Viewer", "case_viewer", "import_meshcat", "kappa_colour"]

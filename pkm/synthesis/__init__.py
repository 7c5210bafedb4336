"""Dimensional synthesis of any closed-loop robot (``pkm-kinematics synthesize``).

Choose a robot's design parameters so that its task Jacobian is best conditioned
(the paper's isotropy criterion, generalised), over a task region it must reach, or
trade objectives on a Pareto front; the evaluations run on Dask.

- :mod:`~pkm.synthesis.parametric`: parametric robots (a xacro file whose
  ``<xacro:arg>`` are the design parameters, a Python callable, the paper's machine);
- :mod:`~pkm.synthesis.region`: task regions (point, box, disk, file of points);
- :mod:`~pkm.synthesis.objectives`: isotropy, kappa_max, gci, workspace, size;
- :mod:`~pkm.synthesis.evaluate`: one design evaluated (failures are records, not errors);
- :mod:`~pkm.synthesis.engine`: evaluations on a Dask cluster (or in this process);
- :mod:`~pkm.synthesis.optimize`: differential evolution + polish, NSGA-II;
- :mod:`~pkm.synthesis.run`: :func:`synthesize`, the whole run and its output folder.

Needs the ``[synthesis]`` extra (xacro, dask[distributed], pymoo).
"""

from __future__ import annotations

import importlib

__all__ = [
    "CallableRobot",
    "PaperMachine",
    "Parameter",
    "Problem",
    "Region",
    "XacroRobot",
    "engine",
    "evaluate",
    "objectives",
    "optimize",
    "parametric",
    "region",
    "run",
    "synthesize",
]

_ATTRS = {
    "CallableRobot": "parametric",
    "PaperMachine": "parametric",
    "Parameter": "parametric",
    "XacroRobot": "parametric",
    "Problem": "evaluate",
    "Region": "region",
    "synthesize": "run",
}


def __getattr__(name: str):
    """Submodules (and the names above) load on first attribute access."""
    if name in _ATTRS:
        return getattr(importlib.import_module(f"{__name__}.{_ATTRS[name]}"), name)
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""Reproducing the paper: isotropy, workspaces, singularities, condition maps, the
three cases, the velocity-error study, figures and reports."""

from __future__ import annotations

__all__ = ["cases", "condition", "error_study", "figures", "isotropy", "report_jacobian", "reproduce", "singularity", "workspace"]

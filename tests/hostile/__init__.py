"""Hostile-input corpus (issue 13): generator (``corpus``), child-process runner (``child``)
and the parent that runs it in batches with timeouts and memory limits (``run``)."""

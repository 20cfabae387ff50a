"""Bring-up of the fxtsmc graph: processes, domains, the start gate, the run and its stop; the three nodes composed in one process; launch files."""

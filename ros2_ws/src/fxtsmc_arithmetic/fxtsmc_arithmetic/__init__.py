"""The same numbers on every machine: the pinned arithmetic of every process (pinning) and small linear algebra off BLAS (small_linalg)."""

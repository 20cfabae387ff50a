"""The scipy internals the continuous-time run borrows: the one module that names them
(docs/architecture.md, "Borrowed internals").

Written against scipy 1.18.1, the version pinned in constraints.txt;
tests/test_borrowed_internals.py fails if the installed scipy is another version or the hook
below is gone, has another signature, or is no longer what `step()` calls.

scipy's RK45 has no option for the norm of its error test (it uses the RMS norm); ode45 and
Simulink use the max norm. Its `RungeKutta._step_impl` computes the norm in the overridable
`_estimate_error_norm(K, h, scale)`, from `_estimate_error(K, h)` (the embedded error,
K.T·E·h): overriding the first is the smallest change that gives the max norm, every other
step of the method staying scipy's.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import RK45

DISTRIBUTION = "scipy"
WRITTEN_AGAINST = "1.18.1"
# The borrowed names and their signatures (without self), as the test checks them.
BORROWED = {"_estimate_error_norm": ("K", "h", "scale"), "_estimate_error": ("K", "h")}


class MaxNormRK45(RK45):
    """scipy's Dormand–Prince 5(4) with the max-norm error test of ode45, counting the step
    attempts (accepted and rejected) in `attempts`."""

    attempts = 0

    def _estimate_error_norm(self, K, h, scale):
        self.attempts += 1
        return float(np.max(np.abs(self._estimate_error(K, h) / scale)))

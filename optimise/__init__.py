"""The analytic optimiser (see README.md).

BLAS threads: the optimiser's linear algebra is stacks of 3x3 to 15x15 matrices, where a BLAS
thread pool only adds synchronisation, and the sweep's worker processes already keep every core
busy (threads would spin against each other; docs/decisions.md has the measurements). So the
pool is limited to one thread unless the user set it. This takes effect only when
``optimise`` is imported before numpy (as the ``optimise`` command, the sweep's workers and the
tests do); a host program that imported numpy first keeps its own setting.
"""

import os as _os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_name, "1")

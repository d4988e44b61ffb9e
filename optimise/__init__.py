"""The analytic optimiser (see README.md).

BLAS threads: the optimiser's linear algebra is stacks of 3x3 to 15x15 matrices, where a BLAS
thread pool only adds synchronisation. Measured on this 2-core machine (gait 2, warm solve at
0.82 m/s): 1.28 s with OpenBLAS's default two threads against 1.02 s with one, and 2.6 s against
1.1 s when two solves run at once, as the sweep's processes do (the threads spin while waiting).
So the pool is limited to one thread unless the user set it. This takes effect only when
``optimise`` is imported before numpy (as the ``optimise`` command, the sweep's workers and the
tests do); a host program that imported numpy first keeps its own setting.
"""

import os as _os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_name, "1")

"""Imported first by a sweep's forkserver (and only there: importing it sets the process's
environment): the numerical libraries' thread counts set to one before numpy (and its BLAS) is
loaded, so that every worker forked from it computes on one thread (a BLAS reads its variable
once, when it loads; the workers are the parallelism)."""

import os

from railcorr._threads import THREAD_VARIABLES

for _name in THREAD_VARIABLES:
    os.environ[_name] = "1"

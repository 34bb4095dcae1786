"""The thread-count variables of the numerical libraries (no side effects on import)."""

#: The variables a sweep's workers set to one thread (OpenMP, OpenBLAS, MKL).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

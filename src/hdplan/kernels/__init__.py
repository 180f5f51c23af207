"""The compiled kernels: numba functions on flat arrays, in and out."""

"""Physics kernels: numpy and numba only, never gymnasium.

Every function here works in SI units on plain floats and arrays. Kernels decorated with
``@njit(cache=True)`` take arrays in and write into preallocated outputs.
"""

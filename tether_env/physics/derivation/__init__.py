"""Symbolic derivations (sympy) that back the numerical physics kernels."""

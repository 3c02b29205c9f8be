"""Pure physics correlations, SI in and SI out, compiled with numba so the model can call them.

Each function also runs as plain Python on floats (``func.py_func``), which is how the unit
tests check them against closed-form values.
"""

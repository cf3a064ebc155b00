"""The compiled (numba) path of the model: only kernels and the flat arrays they read.

    buffers.py    BodyArrays, Buffers (NamedTuples of the arrays every kernel shares), make_buffers
    pack.py       pack(model) -> Packed (E table + flat P of the effects' compiled_params)
    sweep.py      the MDE sweeps (rk2, magnus4) -> M, C, f_g, tip; gravity stiffness
    linalg.py     Cholesky / LU solves, dense solve and inverse, accelerations
    evaluate.py   xdot, the effects' K and D, the Newton matrix and its Schur-complement solve
    step.py       one trapezoid step (relinearized or frozen Newton) and the loop over a grid

The public API and the Python reference path are ``core.dynamics`` (Lagrangian), ``core.model``
(evaluate, newton_jacobian) and ``core.integrate`` (TrapezoidStepper, simulate); the tests compare
the two paths (``test/test_fast.py``).
"""

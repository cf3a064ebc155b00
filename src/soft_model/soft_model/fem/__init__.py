"""Finite-element characterization of the soft body (seed section 3.6.1-3.6.2, CONTRACT section 7).

Layer between ``core`` and ``tools``: it may use gmsh (meshing, OCC kernel) and scikit-fem
(assembly), which ``core`` (numpy/scipy/numba only) must not. ``core`` never imports ``fem``;
``fem`` never imports ``ros``.

Modules: ``geometry`` (body, material, load descriptions), ``mesh`` (gmsh), ``solve``
(hyper-elastic quasi-statics with follower pressure, Newton with load stepping), ``recovery``
(end-cap pose, eq. 3.44, backbone deviation), ``fit`` (eq. 3.45-3.47), ``contact`` (fold gap
measurement), ``characterize`` (the two load sweeps and the heading sweep, cached).
"""

"""System identification and diagnosis of soft-robot models from recorded experiments.

One concept per module (docs/ARCHITECTURE.md): ``experiment`` (the Experiment type the bag reader
returns), ``signals``, ``models`` (editing a model's effects), ``simulation`` (as soft-sim),
``parameters``, ``equation_error``, ``output_error``, ``uncertainty``, ``starts`` (start values),
``fit``, ``multistart`` (several starts; what soft-identify runs), ``numerics`` (the integrator
rate below the noise), ``metrics``, ``windows``, ``regimes``, ``findings``, ``analysis``,
``significance``, ``ranking`` and ``executor`` (where parallel jobs run). Imports
``soft_model.core``; never ROS or the tools.
"""

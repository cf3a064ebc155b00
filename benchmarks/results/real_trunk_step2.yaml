robot:
  name: caasenbrood_trunk
  gravity: [0.0, 0.0, 9.81]
  links:
  - {length: 0.0644, mass: 0.0173, radius: 0.013, bellows: 3, bellow_area: 7.9e-05,
    bellow_radius: 0.008}
  payload_mass: 0.0
effects:
  gravity: {}
  linear_elasticity:
    k_e: [48237.75094847332]
    k_b: [0.009975018677317909]
  rayleigh_damping:
    r_eps: [19978.854938587952]
    r_kappa: [5.57432574512977e-07]
  pneumatic_actuation:
    a_eps: [0.0015414043398536586]
    a_kappa: [1.3249505410060686e-08]
  radial_asymmetry:
    gain: [0.06862349085555909]
  sensor_misalignment:
    angle: [2.0858911284171864]
fit:
  bags: [openloop_p123_first25s, oscill_b17]
  nrmse: 0.13647393277143272
  cost_start: 211.8582055350202
  cost: 21.17570150553012
  n_residuals: 3427
  n_params: 8
  n_initial_state_params: 2
  parameters:
    linear_elasticity.k_e[0]: {value: 48237.75094847332, stderr: 10494.94135737025,
      rel_stderr: 0.21756697090999857}
    linear_elasticity.k_b[0]: {value: 0.009975018677317909, stderr: 0.0001822087197290529,
      rel_stderr: 0.018266504116265507}
    rayleigh_damping.r_eps[0]: {value: 19978.854938587952, stderr: 2342056.2652675114,
      rel_stderr: 117.22675160646826}
    rayleigh_damping.r_kappa[0]: {value: 5.57432574512977e-07, stderr: 1.1224645535357097e-08,
      rel_stderr: 0.020136328676457333}
    pneumatic_actuation.a_eps[0]: {value: 0.0015414043398536586, stderr: 0.00028835431163412773,
      rel_stderr: 0.187072466437654}
    pneumatic_actuation.a_kappa[0]: {value: 1.3249505410060686e-08, stderr: 2.2863602820965963e-10,
      rel_stderr: 0.017256193430137436}
    radial_asymmetry.gain[0]: {value: 0.06862349085555909, stderr: 0.014236980456487741,
      rel_stderr: 0.20746511550183583}
    sensor_misalignment.angle[0]: {value: 2.0858911284171864, stderr: 0.006088688861749685,
      rel_stderr: 0.0029189868918853387}
  correlations:
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_eps[0]', corr: 0.9942}
  - {a: 'linear_elasticity.k_b[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 0.9504}
  correlation_matrix:
    names: ['linear_elasticity.k_e[0]', 'linear_elasticity.k_b[0]', 'rayleigh_damping.r_eps[0]',
      'rayleigh_damping.r_kappa[0]', 'pneumatic_actuation.a_eps[0]', 'pneumatic_actuation.a_kappa[0]',
      'radial_asymmetry.gain[0]', 'sensor_misalignment.angle[0]']
    values:
    - [1.0, 0.0098, 0.024, 0.0002, 0.9942, 0.011, 0.0307, 0.3774]
    - [0.0098, 1.0, 0.0037, 0.521, 0.0096, 0.9504, -0.116, -0.0158]
    - [0.024, 0.0037, 1.0, 0.01, 0.0015, -0.1963, -0.0177, 0.3731]
    - [0.0002, 0.521, 0.01, 1.0, -0.0002, 0.4805, -0.1464, 0.02]
    - [0.9942, 0.0096, 0.0015, -0.0002, 1.0, 0.0193, 0.037, 0.4398]
    - [0.011, 0.9504, -0.1963, 0.4805, 0.0193, 1.0, 0.0508, -0.062]
    - [0.0307, -0.116, -0.0177, -0.1464, 0.037, 0.0508, 1.0, 0.0423]
    - [0.3774, -0.0158, 0.3731, 0.02, 0.4398, -0.062, 0.0423, 1.0]
  warnings: ['linear_elasticity.k_e[0] does not change the simulated signals of these
      bags: it is not identifiable from them (kept at its start value)', 'rayleigh_damping.r_eps[0]
      does not change the simulated signals of these bags: it is not identifiable
      from them (kept at its start value)', 'linear_elasticity.k_b[0] and pneumatic_actuation.a_kappa[0]
      are 0.95 correlated: only their ratio is identifiable from these bags', 'the
      output-error fit stopped at its evaluation budget: it may not have converged']
  simulations: 91
  elapsed_s: 15.73
  optimizer: The maximum number of function evaluations is exceeded. (status 0, 9
    iterations)
  equation_error: {rows: 2293, cost: 1383.6306166597728, status: 1, cost_before: 211.8582055350202,
    cost_after: 1636.403261451099, scale_factor: 0.253155458247698, cost_after_scale: 1636.3929995377478,
    accepted: false}

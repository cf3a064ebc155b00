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
    k_e: [5463.389353495816]
    k_b: [0.022114379260284936]
  rayleigh_damping:
    r_eps: [554.3165094862704]
    r_kappa: [8.612769553045167e-07]
  pneumatic_actuation:
    a_eps: [0.00015788166255679368]
    a_kappa: [2.772041065454207e-08]
  sensor_misalignment:
    angle: [2.0849326642332877]
fit:
  bags: [openloop_p123_first25s, oscill_b17]
  nrmse: 0.14737246856345002
  cost_start: 189.7789031463868
  cost: 49.153668202253314
  n_residuals: 3427
  n_params: 7
  n_initial_state_params: 2
  parameters:
    linear_elasticity.k_e[0]: {value: 5463.389353495816, stderr: 107888.04760940903,
      rel_stderr: 19.747457233736334}
    linear_elasticity.k_b[0]: {value: 0.022114379260284936, stderr: 0.0011902047785448623,
      rel_stderr: 0.05382040185420637}
    rayleigh_damping.r_eps[0]: {value: 554.3165094862704, stderr: 16198.767522666425,
      rel_stderr: 29.222957002812567}
    rayleigh_damping.r_kappa[0]: {value: 8.612769553045167e-07, stderr: 7.260253130852908e-08,
      rel_stderr: 0.08429638208868531}
    pneumatic_actuation.a_eps[0]: {value: 0.00015788166255679368, stderr: 8.518936459966648e-05,
      rel_stderr: 0.5395773215209329}
    pneumatic_actuation.a_kappa[0]: {value: 2.772041065454207e-08, stderr: 2.3129108459124906e-09,
      rel_stderr: 0.08343710613585421}
    sensor_misalignment.angle[0]: {value: 2.0849326642332877, stderr: 0.009123198579077207,
      rel_stderr: 0.004375776127250694}
  correlations: []
  correlation_matrix:
    names: ['linear_elasticity.k_e[0]', 'linear_elasticity.k_b[0]', 'rayleigh_damping.r_eps[0]',
      'rayleigh_damping.r_kappa[0]', 'pneumatic_actuation.a_eps[0]', 'pneumatic_actuation.a_kappa[0]',
      'sensor_misalignment.angle[0]']
    values:
    - [1.0, 0.0011, -0.0088, -0.002, 0.7583, -0.7796, 0.0635]
    - [0.0011, 1.0, -0.0023, 0.6015, -0.0064, 0.6178, -0.0081]
    - [-0.0088, -0.0023, 1.0, -0.0043, -0.2151, 0.0059, 0.4495]
    - [-0.002, 0.6015, -0.0043, 1.0, -0.0025, 0.374, 0.0434]
    - [0.7583, -0.0064, -0.2151, -0.0025, 1.0, -0.5861, 0.0291]
    - [-0.7796, 0.6178, 0.0059, 0.374, -0.5861, 1.0, -0.0525]
    - [0.0635, -0.0081, 0.4495, 0.0434, 0.0291, -0.0525, 1.0]
  warnings: ['linear_elasticity.k_e[0] does not change the simulated signals of these
      bags: it is not identifiable from them (kept at its start value)', 'rayleigh_damping.r_eps[0]
      does not change the simulated signals of these bags: it is not identifiable
      from them (kept at its start value)', 'pneumatic_actuation.a_eps[0] is poorly
      determined (+-54%): these bags barely excite it', 'the output-error fit stopped
      at its evaluation budget: it may not have converged']
  simulations: 65
  elapsed_s: 9.53
  optimizer: The maximum number of function evaluations is exceeded. (status 0, 9
    iterations)
  equation_error: {rows: 2293, cost: 1459.5812781439213, status: 1, cost_before: 189.7789031463868,
    cost_after: 1238.652767881006, scale_factor: 0.9273442308454782, cost_after_scale: 1238.4035832051657,
    accepted: false}

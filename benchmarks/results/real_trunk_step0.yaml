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
    k_e: [442.47083524411204]
    k_b: [7.309222104554784e-05]
  rayleigh_damping:
    r_eps: [0.003371330861254246]
    r_kappa: [4.12401018081498e-07]
  pneumatic_actuation:
    a_eps: [4.582170886372674e-06]
    a_kappa: [2.0688270620205666e-30]
fit:
  bags: [openloop_p123_first25s, oscill_b17]
  nrmse: 1.0178382155590473
  cost_start: 1073.431453166662
  cost: 1005.8625410835702
  n_residuals: 3427
  n_params: 6
  n_initial_state_params: 2
  parameters:
    linear_elasticity.k_e[0]: {value: 442.47083524411204, stderr: 986.2365319084595,
      rel_stderr: 2.2289300296241015}
    linear_elasticity.k_b[0]: {value: 7.309222104554784e-05, stderr: 0.00043547041544916626,
      rel_stderr: 5.95782162889537}
    rayleigh_damping.r_eps[0]: {value: 0.003371330861254246, stderr: 0.20041235057024595,
      rel_stderr: 59.44606412664166}
    rayleigh_damping.r_kappa[0]: {value: 4.12401018081498e-07, stderr: 5.8770540009553125e-08,
      rel_stderr: 0.1425082321158067}
    pneumatic_actuation.a_eps[0]: {value: 4.582170886372674e-06, stderr: 0.00043236994575353516,
      rel_stderr: 94.35919272225283}
    pneumatic_actuation.a_kappa[0]: {value: 2.0688270620205666e-30, stderr: 0.0, rel_stderr: 0.0}
  correlations:
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_eps[0]', corr: 0.9962}
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: -1.0}
  - {a: 'linear_elasticity.k_b[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: -1.0}
  - {a: 'rayleigh_damping.r_eps[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'rayleigh_damping.r_kappa[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'pneumatic_actuation.a_eps[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  correlation_matrix:
    names: ['linear_elasticity.k_e[0]', 'linear_elasticity.k_b[0]', 'rayleigh_damping.r_eps[0]',
      'rayleigh_damping.r_kappa[0]', 'pneumatic_actuation.a_eps[0]', 'pneumatic_actuation.a_kappa[0]']
    values:
    - [1.0, -0.2341, -0.6818, -0.1938, 0.9962, -1.0]
    - [-0.2341, 1.0, 0.1757, 0.3679, -0.2511, -1.0]
    - [-0.6818, 0.1757, 1.0, 0.1412, -0.6585, 1.0]
    - [-0.1938, 0.3679, 0.1412, 1.0, -0.2013, 1.0]
    - [0.9962, -0.2511, -0.6585, -0.2013, 1.0, 1.0]
    - [-1.0, 1.0, 1.0, -1.0, -1.0, 1.0]
  warnings: ['pneumatic_actuation.a_kappa[0] does not change the simulated signals
      of these bags: it is not identifiable from them (kept at its start value)',
    'linear_elasticity.k_e[0] and pneumatic_actuation.a_eps[0] are 1.00 correlated:
      only their ratio is identifiable from these bags', 'linear_elasticity.k_e[0]
      is poorly determined (+-223%): these bags barely excite it', 'linear_elasticity.k_b[0]
      is poorly determined (+-596%): these bags barely excite it', 'rayleigh_damping.r_eps[0]
      is poorly determined (+-5945%): these bags barely excite it', 'pneumatic_actuation.a_eps[0]
      is poorly determined (+-9436%): these bags barely excite it', 'the output-error
      fit stopped at its evaluation budget: it may not have converged']
  simulations: 67
  elapsed_s: 3.16
  optimizer: The maximum number of function evaluations is exceeded. (status 0, 9
    iterations)
  equation_error: {rows: 2293, cost: 1723.4433413080446, status: 1, cost_before: 1992.1970548614165,
    cost_after: 1079.753009818382, scale_factor: 1.2058458958092568, cost_after_scale: 1073.431453166662,
    accepted: true}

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
    k_e: [370.59486611977223]
    k_b: [0.02066938989562127]
  rayleigh_damping:
    r_eps: [1.1398087203401321]
    r_kappa: [1.468892937405915e-06]
  pneumatic_actuation:
    a_eps: [0.0054142417058727806]
    a_kappa: [8.15424836824479e-08]
  sensor_misalignment:
    angle: [2.0708310378895667]
fit:
  bags: [/work/shared/data/caasenbrood_trunk/openloop_p123_first25s, /work/shared/data/caasenbrood_trunk/oscill_b17]
  nrmse: 0.18291396080869893
  cost_start: 388.82819680387036
  cost: 40.42947341699828
  n_residuals: 1861
  n_params: 7
  n_initial_state_params: 2
  parameters:
    linear_elasticity.k_e[0]: {value: 370.59486611977223, stderr: 164.2657653509941,
      rel_stderr: 0.4432488962162395}
    linear_elasticity.k_b[0]: {value: 0.02066938989562127, stderr: 0.004699744664118092,
      rel_stderr: 0.2273770385991758}
    rayleigh_damping.r_eps[0]: {value: 1.1398087203401321, stderr: 2.1385798294934615,
      rel_stderr: 1.876262035313508}
    rayleigh_damping.r_kappa[0]: {value: 1.468892937405915e-06, stderr: 2.807573663175111e-07,
      rel_stderr: 0.19113535041793614}
    pneumatic_actuation.a_eps[0]: {value: 0.0054142417058727806, stderr: 0.0036069970339317726,
      rel_stderr: 0.6662053949344918}
    pneumatic_actuation.a_kappa[0]: {value: 8.15424836824479e-08, stderr: 2.251311097550349e-08,
      rel_stderr: 0.2760905721632987}
    sensor_misalignment.angle[0]: {value: 2.0708310378895667, stderr: 0.024792022870723532,
      rel_stderr: 0.011972016266469366}
  correlations:
  - {a: 'linear_elasticity.k_e[0]', b: 'rayleigh_damping.r_eps[0]', corr: -0.9081}
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_eps[0]', corr: 0.9994}
  correlation_matrix:
    names: ['linear_elasticity.k_e[0]', 'linear_elasticity.k_b[0]', 'rayleigh_damping.r_eps[0]',
      'rayleigh_damping.r_kappa[0]', 'pneumatic_actuation.a_eps[0]', 'pneumatic_actuation.a_kappa[0]',
      'sensor_misalignment.angle[0]']
    values:
    - [1.0, -0.0478, -0.9081, -0.0377, 0.9994, 0.6106, -0.0276]
    - [-0.0478, 1.0, -0.0121, 0.889, -0.0558, 0.754, -0.0082]
    - [-0.9081, -0.0121, 1.0, -0.0184, -0.8998, -0.5839, 0.0252]
    - [-0.0377, 0.889, -0.0184, 1.0, -0.0463, 0.6707, 0.0023]
    - [0.9994, -0.0558, -0.8998, -0.0463, 1.0, 0.6061, -0.0277]
    - [0.6106, 0.754, -0.5839, 0.6707, 0.6061, 1.0, -0.0249]
    - [-0.0276, -0.0082, 0.0252, 0.0023, -0.0277, -0.0249, 1.0]
  warnings: ['linear_elasticity.k_e[0] and pneumatic_actuation.a_eps[0] are 1.00 correlated:
      only their ratio is identifiable from these bags', 'rayleigh_damping.r_eps[0]
      is poorly determined (+-188%): these bags barely excite it', 'pneumatic_actuation.a_eps[0]
      is poorly determined (+-67%): these bags barely excite it', 'the output-error
      fit stopped at its evaluation budget: it may not have converged', 'the winning
      start (''parent, added effects seeded from the data, parameters on bounds released'')
      stopped at its evaluation budget (83 simulations); starts tried: parent optimum,
      added effects neutral: cost 494.9 (budget); parent, added effects seeded from
      the data, parameters on bounds released: cost 40.43 (budget); description start
      values, added effects seeded from the data: cost 196.2 (budget). Raise --max-nfev
      to let it converge']
  simulations: 83
  elapsed_s: 173.74
  optimizer: The maximum number of function evaluations is exceeded. (status 0, 9
    iterations)
  equation_error:
    rows: 2648
    cost: 3063.7060640901454
    status: 1
    cost_before: 504.27206750431986
    cost_after: 981.2999197265113
    scale_factor: 1.54491970002347
    cost_after_scale: 968.9839914667856
    accepted: false
    start_grid:
      cost_start: 504.27206750431986
      points: 12
      sensor_misalignment:
        angle: [1.5707963267948966]
      cost_best: 388.82819680387036
      accepted: true
      elapsed_s: 29.21
  start: parent, added effects seeded from the data, parameters on bounds released
  starts_tried:
  - {start: 'parent optimum, added effects neutral', cost_start: 512.7143715771857,
    cost: 494.904096156378, nrmse: 0.9337635554685573, stopped_at_budget: true, simulations: 83,
    optimizer: 'The maximum number of function evaluations is exceeded. (status 0,
      9 iterations)'}
  - {start: 'parent, added effects seeded from the data, parameters on bounds released',
    cost_start: 388.82819680387036, cost: 40.42947341699828, nrmse: 0.18291396080869893,
    stopped_at_budget: true, simulations: 83, optimizer: 'The maximum number of function
      evaluations is exceeded. (status 0, 9 iterations)'}
  - {start: 'description start values, added effects seeded from the data', cost_start: 409.61279911870537,
    cost: 196.23500565876935, nrmse: 0.2915151639863816, stopped_at_budget: true,
    simulations: 74, optimizer: 'The maximum number of function evaluations is exceeded.
      (status 0, 9 iterations)'}
  parent_cost: 536.2458489152195
  collapsed_parameters: []
  multistart_warnings: ['the winning start (''parent, added effects seeded from the
      data, parameters on bounds released'') stopped at its evaluation budget (83
      simulations); starts tried: parent optimum, added effects neutral: cost 494.9
      (budget); parent, added effects seeded from the data, parameters on bounds released:
      cost 40.43 (budget); description start values, added effects seeded from the
      data: cost 196.2 (budget). Raise --max-nfev to let it converge']
  integrator:
    f_s: 400.0
    error_bound: {link1_curvature_x: 0.0010641131245250463, link1_curvature_y: 0.0019476853199417955}
    noise: {link1_curvature_x: 0.011390456349812181, link1_curvature_y: 0.018513741100069835}
    target_ratio: 0.25
    met: true
    tried:
    - {f_s: 400.0, worst_ratio: 0.10520214738956508}
  per_bag:
    openloop_p123_first25s[train]:
      nrmse: 0.15230987293228251
      q_rms: {link1_curvature_x: 0.19117492089015856, link1_curvature_y: 0.36534501426559135}
      curvature_rms: 0.29156888536509135
      tip_rms_mm: null
    oscill_b17[train]:
      nrmse: 1.3780430943163646
      q_rms: {link1_curvature_x: 1.5696539713970663}
      curvature_rms: 1.569653971397066
      tip_rms_mm: null
  hold_out: 0.4
  heldout:
    openloop_p123_first25s[test]:
      nrmse: 0.15373135906429736
      q_rms: {link1_curvature_x: 0.5308982403062739, link1_curvature_y: 0.5229715153306632}
      curvature_rms: 0.5269497829051399
      tip_rms_mm: null
    oscill_b17[test]:
      nrmse: 1.3160458667994943
      q_rms: {link1_curvature_x: 0.047077465124068324}
      curvature_rms: 0.047077465124068324
      tip_rms_mm: null
  fixed: []
  start_model: /tmp/rt/quick/real_trunk_step0.yaml
  added: [sensor_misalignment]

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
    k_e: [66.41139739731385]
    k_b: [0.013744107180986486]
  rayleigh_damping:
    r_eps: [0.00458812948052561]
    r_kappa: [8.442231467160679e-07]
  pneumatic_actuation:
    a_eps: [0.0014051745827434088]
    a_kappa: [9.771071094274133e-31]
fit:
  bags: [/work/shared/data/caasenbrood_trunk/openloop_p123_first25s, /work/shared/data/caasenbrood_trunk/oscill_b17]
  nrmse: 0.9351846400001929
  cost_start: 677.7795973843884
  cost: 500.65154800937796
  n_residuals: 1861
  n_params: 6
  n_initial_state_params: 2
  parameters:
    linear_elasticity.k_e[0]: {value: 66.41139739731385, stderr: 860.3184972962143,
      rel_stderr: 12.954380287306103}
    linear_elasticity.k_b[0]: {value: 0.013744107180986486, stderr: 0.001454301315046304,
      rel_stderr: 0.10581271638060095}
    rayleigh_damping.r_eps[0]: {value: 0.00458812948052561, stderr: 0.04966883017112664,
      rel_stderr: 10.825507514978991}
    rayleigh_damping.r_kappa[0]: {value: 8.442231467160679e-07, stderr: 8.71544481415932e-08,
      rel_stderr: 0.10323626932122638}
    pneumatic_actuation.a_eps[0]: {value: 0.0014051745827434088, stderr: 0.017077775764019,
      rel_stderr: 12.153490373186944}
    pneumatic_actuation.a_kappa[0]: {value: 9.771071094274133e-31, stderr: 0.0, rel_stderr: 0.0}
  correlations:
  - {a: 'linear_elasticity.k_e[0]', b: 'rayleigh_damping.r_eps[0]', corr: 0.9936}
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_eps[0]', corr: 0.9955}
  - {a: 'linear_elasticity.k_e[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'linear_elasticity.k_b[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'rayleigh_damping.r_eps[0]', b: 'pneumatic_actuation.a_eps[0]', corr: 0.9994}
  - {a: 'rayleigh_damping.r_eps[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'rayleigh_damping.r_kappa[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  - {a: 'pneumatic_actuation.a_eps[0]', b: 'pneumatic_actuation.a_kappa[0]', corr: 1.0}
  correlation_matrix:
    names: ['linear_elasticity.k_e[0]', 'linear_elasticity.k_b[0]', 'rayleigh_damping.r_eps[0]',
      'rayleigh_damping.r_kappa[0]', 'pneumatic_actuation.a_eps[0]', 'pneumatic_actuation.a_kappa[0]']
    values:
    - [1.0, 0.0658, 0.9936, 0.0374, 0.9955, 1.0]
    - [0.0658, 1.0, 0.0754, 0.7106, 0.0703, 1.0]
    - [0.9936, 0.0754, 1.0, 0.048, 0.9994, 1.0]
    - [0.0374, 0.7106, 0.048, 1.0, 0.0441, 1.0]
    - [0.9955, 0.0703, 0.9994, 0.0441, 1.0, 1.0]
    - [-1.0, -1.0, -1.0, -1.0, -1.0, 1.0]
  warnings: ['pneumatic_actuation.a_kappa[0] does not change the simulated signals
      of these bags: it is not identifiable from them (kept at its start value)',
    'linear_elasticity.k_e[0] and rayleigh_damping.r_eps[0] are 0.99 correlated: only
      their ratio is identifiable from these bags', 'linear_elasticity.k_e[0] and
      pneumatic_actuation.a_eps[0] are 1.00 correlated: only their ratio is identifiable
      from these bags', 'rayleigh_damping.r_eps[0] and pneumatic_actuation.a_eps[0]
      are 1.00 correlated: only their ratio is identifiable from these bags', 'linear_elasticity.k_e[0]
      is poorly determined (+-1295%): these bags barely excite it', 'rayleigh_damping.r_eps[0]
      is poorly determined (+-1083%): these bags barely excite it', 'pneumatic_actuation.a_eps[0]
      is poorly determined (+-1215%): these bags barely excite it', 'the output-error
      fit stopped at its evaluation budget: it may not have converged', 'pneumatic_actuation.a_kappa[0]
      collapsed onto a bound; restarted from the description''s values: pneumatic_actuation.a_kappa[0]
      collapsed again or the restart fitted no better: the model cannot explain these
      data with them (run soft-diagnose)', 'the winning start (''the given start'')
      stopped at its evaluation budget (83 simulations); starts tried: the given start:
      cost 500.7 (budget); restart of ''the given start'' with pneumatic_actuation.a_kappa[0]
      released: cost 515.8 (budget). Raise --max-nfev to let it converge']
  simulations: 83
  elapsed_s: 225.06
  optimizer: The maximum number of function evaluations is exceeded. (status 0, 9
    iterations)
  equation_error: {rows: 2648, cost: 3880.9042151793656, status: 1, cost_before: 1308.9323057932677,
    cost_after: 691.3953578934393, scale_factor: 1.2320627731250364, cost_after_scale: 677.7795973843884,
    accepted: true}
  start: the given start
  starts_tried:
  - {start: the given start, cost_start: 677.7795973843884, cost: 500.65154800937796,
    nrmse: 0.9351846400001929, stopped_at_budget: true, simulations: 83, optimizer: 'The
      maximum number of function evaluations is exceeded. (status 0, 9 iterations)'}
  - {start: 'restart of ''the given start'' with pneumatic_actuation.a_kappa[0] released',
    cost_start: 677.9723276254, cost: 515.8112191750429, nrmse: 0.9380279058591106,
    stopped_at_budget: true, simulations: 75, optimizer: 'The maximum number of function
      evaluations is exceeded. (status 0, 9 iterations)'}
  parent_cost: null
  collapsed_parameters: ['pneumatic_actuation.a_kappa[0]']
  multistart_warnings: ['pneumatic_actuation.a_kappa[0] collapsed onto a bound; restarted
      from the description''s values: pneumatic_actuation.a_kappa[0] collapsed again
      or the restart fitted no better: the model cannot explain these data with them
      (run soft-diagnose)', 'the winning start (''the given start'') stopped at its
      evaluation budget (83 simulations); starts tried: the given start: cost 500.7
      (budget); restart of ''the given start'' with pneumatic_actuation.a_kappa[0]
      released: cost 515.8 (budget). Raise --max-nfev to let it converge']
  integrator:
    f_s: 1600.0
    error_bound: {link1_curvature_x: 0.0001671556501218714, link1_curvature_y: 1.6013631835335565e-05}
    noise: {link1_curvature_x: 0.011390456349812181, link1_curvature_y: 0.018513741100069835}
    target_ratio: 0.25
    met: true
    tried:
    - {f_s: 1600.0, worst_ratio: 0.014675061734873129}
  per_bag:
    openloop_p123_first25s[train]:
      nrmse: 1.0128006484752647
      q_rms: {link1_curvature_x: 1.7893709526119264, link1_curvature_y: 1.8910890253858994}
      curvature_rms: 1.8409326587339236
      tip_rms_mm: null
    oscill_b17[train]:
      nrmse: 0.4841969447834636
      q_rms: {link1_curvature_x: 0.5515224164268461}
      curvature_rms: 0.5515224164268461
      tip_rms_mm: null
  hold_out: 0.4
  heldout:
    openloop_p123_first25s[test]:
      nrmse: 1.0398946487630925
      q_rms: {link1_curvature_x: 3.6162273894772183, link1_curvature_y: 3.514832211021883}
      curvature_rms: 3.5658902117172784
      tip_rms_mm: null
    oscill_b17[test]:
      nrmse: 0.9937494218802274
      q_rms: {link1_curvature_x: 0.03554830795100024}
      curvature_rms: 0.03554830795100024
      tip_rms_mm: null
  fixed: []
  start_model: baseline at start values
  added: []

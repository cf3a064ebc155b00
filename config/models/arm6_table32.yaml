# The seed's Example 3.6 / Table 3.2 benchmark arm: six identical links of 25 mm and 50 g
# (L = 0.15 m), hanging down, the hyper-elastic material of Table 3.1 (one reading for the whole
# repository: soft_model/core/seed_tables.py) with the example's altered bending pair (0.425 and
# 0.4 N m/rad, read as a4 and a5 of CONTRACT section 5: k_b = 0.025 N m/rad straight, stiffening
# with bending), the Rayleigh damping of Example 3.4 and the seed's fitted actuation gains. Input of
# the benchmark (eq. 3.58): 125 kPa cos(pi t) on the bellows of link 1 only (benchmarks/table_3_2.py).
robot:
  name: arm6
  gravity: [0.0, 0.0, 9.81]
  links:
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
    - length: 0.025
      mass: 0.05
      radius: 0.02
      bellows: 3
      bellow_area: 1.13e-04
      bellow_radius: 0.012
  payload_mass: 0.0
effects:
  gravity: {}
  hyperelastic_stiffening:
    # Table 3.1 as read in soft_model/core/seed_tables.py (a1, a2 = 2.23, 1.74 J; a3 = -455; a6 = -0.229)
    # with Example 3.6's bending pair a4, a5 = 0.425, 0.4 N m/rad on every link
    alpha_from: {table: table_3_1, bending: [0.425, 0.4]}
  rayleigh_damping:
    r_eps: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    r_kappa: [1.05e-5, 1.05e-5, 1.05e-5, 1.05e-5, 1.05e-5, 1.05e-5]
  pneumatic_actuation:
    a_eps: [2.34e-7, 2.34e-7, 2.34e-7, 2.34e-7, 2.34e-7, 2.34e-7]
    a_kappa: [1.61e-8, 1.61e-8, 1.61e-8, 1.61e-8, 1.61e-8, 1.61e-8]
fit: {}

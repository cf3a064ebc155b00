# The thesis's one-link trunk (seed chapter 3, Fig. 3.1) for soft-characterize (CONTRACT section 7).
# Every number that is not in the seed is an ESTIMATE; sources (see docs/fem.md, "The thesis robot"):
name: trunk_thesis
geometry:
  length: 0.0644            # seed section 3.7: L = 64.4 mm (data README: the same)
  outer_radius: 0.021       # estimate: end-cap radius, 1 mm beyond the bellows (repo trunk description: 0.02)
  chambers: 3               # seed: three parallel bellows
  chamber_radius: 0.004     # estimate: fold roots; mean radius r_c + d/2 = 5.5 mm gives A_c = 9.5e-5 m^2,
                            #   near the description's bellow_area 1.13e-4 m^2 (itself an estimate, data README)
  chamber_offset: 0.012     # estimate: the description's bellow_radius (12 mm)
  cap_thickness: 0.004      # estimate: solid printed end plates of about 4 mm (Fig. 3.1)
  convolutions: 6           # estimate: folds counted on the photograph of Fig. 3.1 (not given in the text)
  convolution_depth: 0.003  # estimate: radial fold depth
  wall_thickness: 0.001     # estimate: SLS-printed TPU bellow wall (about the process's minimum wall, 1 mm);
                            #   separate bellows joined only by the end caps (Fig. 3.1)
material:
  model: saint_venant_kirchhoff   # seed eq. 3.42
  youngs_modulus: 8.0e+7    # seed section 3.6.1: E0 = 80 MPa
  poisson_ratio: 0.4        # seed section 3.6.1: nu0 = 0.4
  density: 1200.0           # estimate: sintered TPU
mesh:
  size: 0.003               # coarse: one to two quadratic elements through the wall (see docs/fem.md)
  order: 2
loads:                      # seed section 3.6.1 ranges; 10 + 19 + 12 = 41 load cases
  elongation: [-20000, -15000, -10000, -5000, 5000, 10000, 15000, 20000, 25000, 30000]
  bending: [-30000, -20000, -10000, 5000, 10000, 15000, 20000, 25000, 30000, 35000, 40000, 45000, 50000,
            55000, 60000, 65000, 70000, 75000, 80000]
  heading_pressure: 40000
  headings: 12

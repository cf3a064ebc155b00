# A small soft body (E = 100 kPa) that soft-characterize solves in minutes: the end-to-end check of docs/fem.md.
name: tiny
geometry: {length: 0.06, outer_radius: 0.015, chambers: 3, chamber_radius: 0.004, chamber_offset: 0.008, cap_thickness: 0.004}
material: {model: saint_venant_kirchhoff, youngs_modulus: 1.0e5, poisson_ratio: 0.3}
mesh: {size: 0.008, order: 2}
loads: {elongation: [-2000, 2000, 4000, 6000], bending: [-2000, 2000, 4000, 6000], headings: 3, heading_pressure: 4000}

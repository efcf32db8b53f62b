# Section V.B: the calibrated case, initial radius 3654.4 km (so that the extensible tether
# without heating captures), thermal model on, coefficient of thermal expansion xi = 1e-5.
base: paper_calibrated.yaml
name: paper_thermal
approach:
  initial_radius_km: 3654.4
thermal:
  enabled: true
  expansion_coefficient_per_K: 1.0e-5
model:
  kind: lumped

# The paper's marginal case: Table 1 with approach eccentricity 1.56925428, inside the rounding
# of the printed 1.569. With it the rigid tether reaches the paper's minimum eccentricity 0.999974.
base: paper_table1.yaml
name: paper_calibrated
approach:
  eccentricity: 1.56925428

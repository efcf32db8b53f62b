"""Physical constants and unit factors, in SI, each with its source.

Everything inside the package is SI (m, s, kg, K, N, W). Units other than SI appear only in
scenario-file keys and CLI flags, and are converted once, in :mod:`tether_env.scenario`.
"""

#: Stefan-Boltzmann constant, W / (m^2 K^4) (CODATA 2018, exact in the 2019 SI).
STEFAN_BOLTZMANN = 5.670374419e-8

# Unit factors: multiply a value in the named unit to get SI.
KM = 1.0e3  # m per km
MM = 1.0e-3  # m per mm
GPA = 1.0e9  # Pa per GPa
DEG = 0.017453292519943295  # rad per degree (pi / 180)

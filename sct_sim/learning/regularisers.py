"""Default regularisers of the reference distribution (paper §III-B), m²: why they are 1e-8 is
in :mod:`sct_sim.learning.reference`. A module of plain numbers, so that ``sct-sim learn``'s
flags show them without importing numpy and SciPy."""

#: Default ``cov_floor``, m²: (0.1 mm)², below the demonstrations' agreement.
COV_FLOOR = 1e-8
#: Default ``reg_covar`` of the GMM fit, m² and s².
REG_COVAR = 1e-8

"""Bounds on the numbers of an SCT file and of the learner's parameters, plain numbers that
:mod:`sct_sim.sct.entries` checks a file against and ``sct-sim learn``'s flags show without
importing numpy."""

#: Directrix points N allowed. The paper uses 100; the KMP solves a 3N × 3N system, so 1000
#: points (sub-millimetre spacing on a 0.5 m path, a 72 MB matrix, ~1 s) is the useful limit.
MAX_N_POINTS = 1000
#: Cylinder size c allowed, standard deviations. The paper uses 5; at 1000 the tube is metres
#: wide for any demonstration spread and constrains nothing, and c² must stay finite.
MAX_N_STD = 1000.0
#: Bound on every number stored in an SCT file. Its quantities are metres, m², seconds and
#: dimensionless gains of order 1e-6…1e2; 1e6 is far outside any real one, and keeps every
#: product and square the learning code forms finite (a corrupted 1e300 would overflow).
MAX_ABS = 1e6
#: Bound on a null-space action's ξ̂. ξ̂ is a displacement (m) over the projector P(ŝ, ŝ) (eq 3),
#: which is of the order of the demonstrations' variance (m²) relative to the kernel's unit
#: variance: where they agree to 0.1 mm, 10 cm takes ξ̂ ~ 1e7, and a regulariser of 1e-12 m²
#: ~ 1e11. 1e15 still keeps every product of ξ̂ with a kernel value finite.
MAX_XI_HAT = 1e15

"""Command-line front ends of ``sct-sim`` (one module per subcommand, see :mod:`sct_sim.cli`)."""

"""Benchmarks run by ``sct-sim bench NAME`` (docs/design.md §6.4); they print ratios from
one run."""

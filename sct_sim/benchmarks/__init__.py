"""Benchmarks run by ``sct-sim bench NAME`` (DESIGN.md §9); they print ratios from one run."""

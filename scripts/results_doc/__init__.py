"""The sections of docs/results.md, one module each, for scripts/make_results.py."""

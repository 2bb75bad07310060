"""Benchmarks: `python -m baselines.bench.env`, `.nmpc`, `.agents`, `.vector`, `.memory`."""

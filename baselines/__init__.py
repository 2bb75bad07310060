"""Scripts around fishenv, run from the repository root (not installed with the wheel).

`baselines.evaluate` is the main job; `harness/` holds what it is made of (episode records,
metrics, figures, the policy protocol, command-line types); `bench/` the benchmarks;
`peers/` the Python/CasADi implementations they compare against; `learning/` training and
demonstrations for learned policies (optional extras).
"""

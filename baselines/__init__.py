"""Scripts around fishenv: the evaluation (the main job), benchmarks, demos."""

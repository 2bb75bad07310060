"""The evaluation harness: one episode record, its metrics and figures, the policy protocol
and the shared command-line types (`baselines.evaluate` is its command)."""

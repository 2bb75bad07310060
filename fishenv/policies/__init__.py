"""Shipped learned-policy weights (`.npz`, loaded by `fishenv.agents.MLP`)."""

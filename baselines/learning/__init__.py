"""Learned policies (optional extras): SB3 and RLlib training, Minari demonstrations, BC."""

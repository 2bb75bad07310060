"""Peers for comparison only: CasADi + IPOPT NMPC, a NumPy DWA, a NumPy fish (single and batch)."""

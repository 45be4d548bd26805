"""Dynamics: the reduced model of Eq. (19) on Pinocchio, the plant interface the
controller and simulations use, time integration, and the independent Lagrange model
of Appendices A-B (the oracle).
"""

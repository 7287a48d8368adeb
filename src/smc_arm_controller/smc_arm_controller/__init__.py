"""Dynamic sliding-mode control of the 3-DOF arm (Ge et al. 2008, eqs. 13-38) with NTSM, linear-
surface, and computed-torque variants.
"""

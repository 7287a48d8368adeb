"""Kinematic sliding-mode trajectory tracking of the differential-drive platform (Ge et al. 2008,
eqs. 1-12) with singularity-free SMC and Kanayama variants.
"""

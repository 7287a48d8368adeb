"""Analysis of runs: the tracking report of a bag (metrics, per-axis plots) and the Monte Carlo
robustness study of the laws.
"""

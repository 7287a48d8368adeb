"""Shared sliding-mode primitives (sat, sig, angle wrap), metrics and parameter specifications for
the mobile-manipulator SMC suite.
"""

"""Integral block control + H-infinity + sliding-mode controller (Loukianov et al. 2009, Sec. III) on a
1 kHz timer, with baselines.
"""

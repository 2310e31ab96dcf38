"""Bringup of the EH tracking loop: offline closed loop (eh-sim), multi-process bringup, launch files,
presets, benchmarks.
"""

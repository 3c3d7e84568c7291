"""The input files: scenarios, thruster faults, campaigns, tunings and overrides, read and
validated.
"""

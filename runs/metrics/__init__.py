"""Run metrics: definitions on whole signals, the streaming counterparts, survey, faults and
estimation.
"""

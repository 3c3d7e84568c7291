"""The closed loop: its records, stages, the chunk driver and ``run``."""

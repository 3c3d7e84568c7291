"""The closed loop: its records, stages, the one stage list, the chunk driver and ``run``."""

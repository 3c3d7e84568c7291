"""Sensor models and the state estimator of the closed loop's measurement stage."""

"""Controllers of the paper and the kinematics, references and objective regions they share."""

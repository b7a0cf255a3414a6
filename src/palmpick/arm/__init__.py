"""The arm: D-H model and servo calibration (model), FK/IK (kinematics), the four-step choice (selection)."""

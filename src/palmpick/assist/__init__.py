"""The picking assist: the operator shows which fruit, the robot, seeing it, finishes the approach.

Modes (config [assist], the interface's settings): `off` the paper's behaviour; `snap` the target is
blended toward the fruit the palm is heading for; `auto` a confirmed fruit is approached and picked by the
arm itself. The assist never overrides the safety gate or the stop: it changes the target the gate is given.
"""

"""Robots as data: the parameters of a design (Tables 1-2), the URDF and closure
sidecar written from them, and the impact configurations of Table 4.

Nothing here knows Pinocchio: a design is a value, :mod:`rmin_pin.core` builds the
robot from it.
"""

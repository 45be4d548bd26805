"""The robot: Pinocchio's opened tree, its planar loop closures, named points and
the potential energy with its exact derivatives. No solver lives here: the solvers
of :mod:`rmin_pin.statics` and :mod:`rmin_pin.dynamics` take a robot as argument.
"""

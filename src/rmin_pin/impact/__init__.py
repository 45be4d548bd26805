"""Impacts (Sec. 5): the impact force measurement device and its foam contact, the
approach, the plants and the closed loop of an impact run, one scenario simulated,
the permissible speeds and the campaign of Sec. 5.2.

Modules, in layer order: :mod:`~rmin_pin.impact.ifmd` (device), :mod:`~rmin_pin.impact.foam`
(contact law), :mod:`~rmin_pin.impact.rigid` (point-mass check),
:mod:`~rmin_pin.impact.capsules` (links as capsules), :mod:`~rmin_pin.impact.contact`
(contact evaluations), :mod:`~rmin_pin.impact.plants`, :mod:`~rmin_pin.impact.loop`,
:mod:`~rmin_pin.impact.approach`, :mod:`~rmin_pin.impact.result`,
:mod:`~rmin_pin.impact.scenario`, :mod:`~rmin_pin.impact.permissible`,
:mod:`~rmin_pin.impact.analysis`, :mod:`~rmin_pin.impact.campaign`.
"""

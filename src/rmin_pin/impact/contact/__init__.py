"""The physics of contact and of the IFMD (Sec. 5.1.2); imports nothing of the other rooms.

:mod:`~rmin_pin.impact.contact.ifmd` (the device), :mod:`~rmin_pin.impact.contact.impactor`
(its impactor on the guide), :mod:`~rmin_pin.impact.contact.sensor_filter` (the sensor's
low-pass filter), :mod:`~rmin_pin.impact.contact.foam_laws` and
:mod:`~rmin_pin.impact.contact.foam` (the pad's laws, strip by strip),
:mod:`~rmin_pin.impact.contact.strip_grid` and :mod:`~rmin_pin.impact.contact.strip_kernel`
(the same law, vectorised and compiled), :mod:`~rmin_pin.impact.contact.capsules` (the
links as capsules, Eq. 1), :mod:`~rmin_pin.impact.contact.model` (the contact models in
tree coordinates), :mod:`~rmin_pin.impact.contact.link_compliance` (bending of the distal
tubes) and :mod:`~rmin_pin.impact.contact.rigid` (the point-mass check).
"""

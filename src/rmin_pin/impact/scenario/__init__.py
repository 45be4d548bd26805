"""One impact scenario from approach to peak (Sec. 5.2-5.3); imports :mod:`rmin_pin.impact.contact`
and never :mod:`rmin_pin.impact.studies`.

:mod:`~rmin_pin.impact.scenario.setting` (what a scenario is),
:mod:`~rmin_pin.impact.scenario.model_options`, :mod:`~rmin_pin.impact.scenario.robot_model`
and :mod:`~rmin_pin.impact.scenario.contact_options` (modelling choices, as data),
:mod:`~rmin_pin.impact.scenario.approach` (the approach to the IFMD),
:mod:`~rmin_pin.impact.scenario.plants` and :mod:`~rmin_pin.impact.scenario.loop` (the plants
and the sampled closed loop), :mod:`~rmin_pin.impact.scenario.run` (one scenario simulated),
:mod:`~rmin_pin.impact.scenario.result` and :mod:`~rmin_pin.impact.scenario.saved` (its
result and its files), :mod:`~rmin_pin.impact.scenario.mujoco_peer` (a second
computation in MuJoCo), and the same scenario for any mechanism:
:mod:`~rmin_pin.impact.scenario.mechanism_robot` (the adapter),
:mod:`~rmin_pin.impact.scenario.mechanism_control` (its approach and controller) and
:mod:`~rmin_pin.impact.scenario.mechanism_run` (its run and its files).
"""

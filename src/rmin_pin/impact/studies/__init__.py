"""Studies over many impact scenarios; the top room of :mod:`rmin_pin.impact`.

:mod:`~rmin_pin.impact.studies.permissible` (the permissible speed by simulation),
:mod:`~rmin_pin.impact.studies.campaign` and :mod:`~rmin_pin.impact.studies.analysis` (the
campaign of Sec. 5.2.2 and its analysis, Sec. 5.3, on the executor of
:mod:`rmin_pin.executor`), :mod:`~rmin_pin.impact.studies.records` (its stored records),
:mod:`~rmin_pin.impact.studies.model_study`, :mod:`~rmin_pin.impact.studies.model_study_table`
and :mod:`~rmin_pin.impact.studies.model_combination` (the model-form study, issue 18) and
:mod:`~rmin_pin.impact.studies.safety_map_checks` (safety maps checked by simulation).
"""

"""The paper-reproduction report (``rmin-pin report``): sections registered in
:mod:`rmin_pin.report.sections`, assembled by :mod:`rmin_pin.report.builder`.
"""

from rmin_pin.report.builder import SECTIONS, ReportSettings, Section, section, write_report

__all__ = ["SECTIONS", "ReportSettings", "Section", "section", "write_report"]

"""Safety indicators: stiffness at a point (Appendix C), effective mass, the
ISO/TS 15066 Annex A transient-contact model and their assessment at the
configurations of Table 4.
"""

"""Any planar closed-loop mechanism: a description as data and a generic core on it.

``description`` (frozen records) -> ``files`` (URDF + example-parallel-robots YAML) ->
``model`` (Pinocchio tree, exact planar derivatives) -> ``gsm`` (geometrico-static
model, Eqs. 2-6) -> ``kinematostatics`` (Eqs. 7-10, singularities) -> ``workspace`` and
``dynamics`` (Eq. 19) -> ``stiffness`` (Appendix C) and ``effective_mass`` (Annex A's
m_eff) at any contact point; ``configurations`` are its impact configurations as data;
``builtins`` generates the 3-RRR, R-Min with torsion springs and the R-Min family's
designs (issue 22).
"""

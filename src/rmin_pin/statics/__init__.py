"""Statics: the geometrico-static model (Sec. 3.1.1, Eqs. 2-6) on the KKT system (4),
the kinemato-static model and singularities (Eqs. 7-10), continuation and the
workspace (Sec. 3.2).
"""

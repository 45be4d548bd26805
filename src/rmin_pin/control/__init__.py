"""Control: the reference moves (Sec. 4.3), the computed-torque controller (Eq. 22)
and closed-loop tracking.
"""

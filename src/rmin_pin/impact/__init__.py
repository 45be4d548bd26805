"""Impacts (Sec. 5): the impact force measurement device and its foam contact, one
impact scenario simulated, and the campaign of Sec. 5.2.
"""

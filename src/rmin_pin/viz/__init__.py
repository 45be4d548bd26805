"""Visualisation: the meshcat viewer, its backends, a headless browser for
screenshots, and the matplotlib figures of the report.
"""

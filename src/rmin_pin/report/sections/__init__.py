"""Report sections, one module per layer (see :mod:`rmin_pin.report.builder`)."""

"""Arguments shared by the design-study commands (``explore`` of a family design or of a
mechanism generator): the Dask TLS settings and the size of a ``--vary`` axis."""

from __future__ import annotations

import argparse
from pathlib import Path

from rmin_pin.errors import InputError, extra

__all__ = ["dask_security", "vary_axis_count"]


def dask_security(args: argparse.Namespace):
    """The TLS settings of ``--tls-ca-file/--tls-cert/--tls-key`` (None: none given); each
    file must exist and the scheduler be ``tls://``."""
    files = {"--tls-ca-file": args.tls_ca_file, "--tls-cert": args.tls_cert,
             "--tls-key": args.tls_key}  # fmt: skip
    if not any(files.values()):
        return None
    for option, name in files.items():
        if name is not None and not Path(name).is_file():
            raise InputError(f"{option} {name}: no such file")
    if not (args.scheduler or "").startswith("tls://"):
        raise InputError("--tls-ca-file, --tls-cert and --tls-key need --scheduler tls://HOST:PORT")
    with extra("study"):
        from distributed import Security

    return Security(
        tls_ca_file=args.tls_ca_file,
        tls_client_cert=args.tls_cert,
        tls_client_key=args.tls_key,
        require_encryption=True,
    )


def vary_axis_count(text: str) -> float:
    """Values of a ``--vary`` axis, from its text alone (``KEY=A:B:COUNT`` or a list)."""
    raw = text.partition("=")[2]
    if ":" in raw:
        try:
            return float(raw.split(":")[-1])
        except ValueError:
            return 1.0  # malformed: parse_vary names it
    return float(len([v for v in raw.split(",") if v.strip()]))

"""The one refusal of the regions engines: a certificate that cannot be set up (the reason is the message)."""

from __future__ import annotations

__all__ = ["Refused"]


class Refused(Exception):
    """The certificate cannot be set up (the reason is the message)."""

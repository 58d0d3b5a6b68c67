"""The perception package's error: :class:`PerceptionError`, a :class:`wbc.errors.WbcError`.

Bad settings and calibrations raise :class:`wbc.errors.ConfigError`; :class:`PerceptionError` is for what the
package is handed at run time (an image of the wrong shape or type, malformed corners) and for asking a reading for a
pose it does not have.
"""

from __future__ import annotations

from wbc.errors import WbcError


class PerceptionError(WbcError):
    """Invalid run-time input to the perception package (image, corners, stamp), or a pose that was not measured."""

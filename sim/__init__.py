"""wbc.sim: the MuJoCo plant standing in for the mobile WAM and its world (robot description in ``assets/``).

Only this subpackage touches MuJoCo state; the controller sees the robot through the robot interface.
"""

from .paths import ASSETS_DIR, MOBILE_WAM_XML

__all__ = ["ASSETS_DIR", "MOBILE_WAM_XML"]

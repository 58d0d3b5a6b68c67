"""Paths of the robot and scene descriptions shipped in ``wbc.sim``'s assets (plain paths: no MuJoCo import)."""

from __future__ import annotations

import pathlib

ASSETS_DIR = pathlib.Path(__file__).resolve().parent / "assets"
MOBILE_WAM_XML = str(ASSETS_DIR / "mobile_wam.xml")

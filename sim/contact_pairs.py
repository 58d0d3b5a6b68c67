"""Explicit MuJoCo contact pairs (``<pair>``) with a contact's parameters: the plug against the board, the floor and
the clutter."""

from __future__ import annotations


def add_pair(spec, g1: str, g2: str, c) -> None:
    """Add the pair (``g1``, ``g2``) to ``spec`` with the condim, friction (slide, slide, spin 0.005, roll 1e-4),
    solref, solimp and solreffriction of ``c`` (a :class:`wbc.sim.scene.ContactParams`) and no margin."""
    p = spec.add_pair()
    p.geomname1, p.geomname2 = g1, g2
    p.condim = c.condim
    p.friction = [c.friction, c.friction, 0.005, 0.0001, 0.0001]
    p.solref = list(c.solref)
    p.solimp = list(c.solimp)
    p.solreffriction = list(c.solreffriction)
    p.margin = 0.0


__all__ = ["add_pair"]

"""HardStop: a condition used as a monitor: the move halts within the control tick in which the value leaves the
envelope, and its result names the condition, its value and the time (a failure signal, or the stop a skill waits
for). The force safety limit that rides on every move is one (:func:`safety_constraint`)."""

from __future__ import annotations

from wbc.errors import ConstraintSpecError
from wbc.model.robot_model import RobotModel
from wbc.moves.condition import Condition, parse_axes

#: the force safety limit [N] on |F| that rides on every move unless the caller sets another (an unexpected
#: collision stops the arm)
SAFETY_FORCE = 60.0
#: stop relations ("until value <relation> bound") -> the envelope's relation (its complement)
_UNTIL = {"<": ">", "<=": ">", ">": "<", ">=": "<"}


class HardStop(Condition):
    """Halt the move when the value leaves the envelope (see the module docstring). Parameters as for
    :class:`wbc.moves.Condition`; a hard stop has none of its own."""

    mode = "hard"

    def __init__(self, quantity: str, axes, relation: str, bound: float, *, tolerance: float | None = None,
                 frame: str = "ee", name: str | None = None, robot: RobotModel | None = None, **others) -> None:
        super().__init__(quantity, axes, relation, bound, tolerance=tolerance, frame=frame, name=name, robot=robot,
                         **others)

    @classmethod
    def until(cls, quantity: str, axes, relation: str, bound: float, **kwargs) -> HardStop:
        """The hard stop that ends a move when ``value <relation> bound`` becomes true, as SPEC 8 writes them
        ("move forward until F_z <= -12 N" is ``until("force", "z", "<=", -12)``): the envelope is the complement
        (here F_z > -12 N). ``relation`` is one of "<", "<=", ">", ">=" (on continuous values "<" and "<=" do the
        same); the default name is the stop condition, e.g. ``"force z <= -12 (ee)"``."""
        if relation not in _UNTIL:
            raise ConstraintSpecError(f"unknown stop relation {relation!r}; valid: '<', '<=', '>', '>='")
        kwargs.setdefault("name", f"{quantity} {''.join(parse_axes(axes))} {relation} {bound:g} "
                                  f"({kwargs.get('frame', 'ee')})")
        return cls(quantity, axes, _UNTIL[relation], bound, **kwargs)


def safety_constraint(limit: float = SAFETY_FORCE) -> HardStop:
    """The hard stop |F_xyz| < ``limit`` [N] (ee axes) that rides on every move, named "safety_force"."""
    return HardStop("force", "xyz", "<", limit, frame="ee", name="safety_force")


__all__ = ["SAFETY_FORCE", "HardStop", "safety_constraint"]

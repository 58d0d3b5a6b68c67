"""wbc.constraints: QP rows (joint-limit dampers, velocity limits, non-holonomic base, locked joints, Cartesian
bounds) and the constrained-move constraint spec."""

__all__: list[str] = []

"""wbc.tasks: QP objectives (pose, position, orientation, manipulability, posture, base, damping)."""

__all__: list[str] = []

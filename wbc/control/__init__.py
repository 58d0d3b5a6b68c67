"""wbc.control: the controller protocol and factory, the controllers (RMRC, the weighted-QP controller, the placo
adapter), the QP problem object and its solver backends. The names load on first use."""

from __future__ import annotations

from wbc.lazy_exports import lazy_exports

_LAZY = {"QP": "qp", "RMRC": "rmrc", "PlacoController": "placo_controller", "QPController": "qp_controller",
         "available_backends": "qp_solvers", "Controller": "protocol", "make_controller": "factory"}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)

"""Controllers: one interface, a registry, one module per controller.

Registered here: ``none`` (joint position control of the planned trot),
``paper-vmc`` (the paper's virtual spring-damper, section 3.3), ``balance``
(quadvmc's balance controller: body wrench, force QP, foot placement) and
``stand`` (the minimal example controller of ``docs/controllers.md``).
"""

from quadvmc.controllers import balance, example, paper_vmc, position
from quadvmc.controllers.registry import (
    ControllerConfig,
    ControllerSpec,
    control_tick,
    controller_estimator,
    controller_names,
    controller_spec,
    make_controller,
    register_controller,
)

__all__ = [
    "ControllerConfig",
    "ControllerSpec",
    "balance",
    "control_tick",
    "controller_estimator",
    "controller_names",
    "controller_spec",
    "example",
    "make_controller",
    "paper_vmc",
    "position",
    "register_controller",
]

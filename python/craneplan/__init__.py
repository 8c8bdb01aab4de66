"""craneplan: learning-based motion planning for a hydraulic timber crane.

The crane model, its kinematics and dynamics (:class:`Crane`), obstacle scenarios and
collision queries (:class:`Scenario`) and the planners (:func:`plan`, returning a
:class:`Trajectory`) of the Rust core, with NumPy float64 arrays in and
out. Joint vectors are in natural order q1..q7 (rad, q4 in m); actuated vectors are
[q1, q2, q3, q4, q7]; positions are in the world frame (origin on the ground below the
slewing axis, z up, x towards the truck's cab), m.
"""

try:
    from . import _core  # noqa: F401
except ImportError as e:  # the source folder python/craneplan shadows the installed package
    raise ImportError(
        f"craneplan's compiled extension is missing from {__path__[0]}: install the package "
        "(pip install ./python) and import it from outside the python/ folder"
    ) from e

from ._core import (
    CORE_VERSION,
    Crane,
    CraneplanError,
    IkError,
    ModelError,
    PlanError,
    Scenario,
    ScenarioError,
    Trajectory,
    __version__,
    plan,
    planners,
    shipped_network,
)

__all__ = [
    "CORE_VERSION",
    "Crane",
    "CraneplanError",
    "IkError",
    "ModelError",
    "PlanError",
    "Scenario",
    "ScenarioError",
    "Trajectory",
    "__version__",
    "plan",
    "planners",
    "shipped_network",
]

"""Type stubs of craneplan's Rust extension (re-exported by the `craneplan` package).

Arrays are NumPy float64; joint vectors in natural order q1..q7 (rad, q4 in m), actuated
vectors [q1, q2, q3, q4, q7], states x = [q1..q7, q̇1..q̇7], positions in the world
frame (m). Arguments typed `_ArrayLike` accept anything `numpy.asarray` turns into a
float64 array of that shape; a float64 array is read without a copy.
"""

from os import PathLike
from typing import Any, Literal, TypedDict, final, type_check_only

import numpy as np
import numpy.typing as npt

__version__: str
CORE_VERSION: str

__all__ = [
    "__version__",
    "CORE_VERSION",
    "Crane",
    "Scenario",
    "CraneplanError",
    "ModelError",
    "ScenarioError",
    "IkError",
    "PlanError",
    "Trajectory",
    "plan",
    "planners",
    "shipped_network",
]

_Array = npt.NDArray[np.float64]
_ArrayLike = npt.ArrayLike
_Path = str | PathLike[str]

class CraneplanError(Exception):
    """Base class of the errors raised by craneplan's core."""

class ModelError(CraneplanError):
    """The crane description could not be loaded."""

class ScenarioError(CraneplanError):
    """A scenario could not be read, or a field is out of range (the message names it)."""

class IkError(CraneplanError):
    """No configuration reaches the target (the message gives the closest reachable point)."""

class PlanError(CraneplanError):
    """Planning failed: invalid problem, missing network, or the planner could not run."""

@type_check_only
class Limits(TypedDict):
    position_lower: _Array
    """(7,) lower position limits (q5's relative to its plumb value, see below)."""
    position_upper: _Array
    """(7,) upper position limits."""
    velocity: _Array
    """(7,) symmetric velocity limits, rad/s (m/s for q4)."""
    acceleration: _Array
    """(5,) symmetric acceleration limits of q1, q2, q3, q4, q7 (the control input)."""
    q5_relative_to_hanging: bool
    """q5's position limits are offsets from its plumb value pi/2 - q2 - q3."""

@final
class Crane:
    """The crane model: `Crane()` is the shipped crane, `Crane(path)` loads a crane.toml."""

    def __new__(cls, path: _Path | None = None) -> Crane: ...
    @property
    def name(self) -> str: ...
    @property
    def sampling_time(self) -> float:
        """Ts of the discrete dynamics (4.10), s."""
    @property
    def start_qa(self) -> _Array:
        """(5,) actuated joints of the fixed start configuration."""
    @property
    def limits(self) -> Limits:
        """The control-safe limits used for planning."""
    def fk(self, q: _ArrayLike) -> _Array:
        """Gripper point (origin of DH frame 8) for q (7,): (3,), m."""
    def fk_many(self, q: _ArrayLike) -> _Array:
        """Gripper points for configurations q (n, 7): (n, 3), m."""
    def dh_frames(self, q: _ArrayLike) -> _Array:
        """World placements of the DH frames K0..K12 for q (7,): (13, 4, 4) homogeneous."""
    def gripper_jacobian(self, q: _ArrayLike) -> _Array:
        """d(gripper point)/dq for q (7,): (3, 7)."""
    def mass_matrix(self, q: _ArrayLike) -> _Array:
        """Mass matrix D(q) of (4.4), CRBA, for q (7,): (7, 7)."""
    def bias(self, q: _ArrayLike, qd: _ArrayLike) -> _Array:
        """C(q, q̇) q̇ + g(q), RNEA, without friction, for q, q̇ (7,): (7,), N m (N for q4)."""
    def gravity(self, q: _ArrayLike) -> _Array:
        """g(q) for q (7,): (7,), N m (N for q4)."""
    def step(self, x: _ArrayLike, u: _ArrayLike) -> _Array:
        """One step (4.10) of Ts from state x (14,) with control u (5,) = accelerations of
        q1, q2, q3, q4, q7 (the free joints by (4.9)): the next state (14,)."""
    def rollout(self, x0: _ArrayLike, u: _ArrayLike) -> _Array:
        """States (n + 1, 14) from x0 (14,) under controls u (n, 5); row 0 is x0."""
    def equilibrium(self, qa: _ArrayLike) -> _Array:
        """Full configuration (7,) for qa (5,) with q5, q6 at the static hanging equilibrium."""
    def ik(self, xyz: _ArrayLike, q7: float = 0.0, seed: _ArrayLike | None = None) -> _Array:
        """Actuated joints qa (5,) putting the gripper at xyz (3,) with rotator angle q7 and
        the grapple hanging; seed (5,) prefers the nearest posture. Raises IkError."""
    def _time_fk(self, q: _ArrayLike, n: int = 100_000, repeats: int = 5) -> float:
        """Seconds per call of the Rust work behind fk, looped in Rust (benchmark baseline)."""

@type_check_only
class PairDistance(TypedDict):
    body: str
    obstacle: str
    distance: float
    """Signed distance, m (negative = penetration depth)."""
    point_on_body: _Array
    """(3,) witness point on the crane body, m."""
    point_on_obstacle: _Array
    """(3,) witness point on the obstacle, m."""
    normal: _Array
    """(3,) unit normal from the obstacle towards the body."""

@type_check_only
class Check(TypedDict):
    scenario: str
    q: _Array
    """(7,) the configuration checked."""
    collision: bool
    depth: float
    """Deepest penetration, m (0 when free)."""
    min_distance: float | None
    pairs: list[PairDistance]

@final
class Scenario:
    """A planning scenario: the truck plus no obstacle, a wall or two trees; optional start
    and goal. Constructors validate every field (ScenarioError names the field)."""

    @staticmethod
    def load(path: _Path) -> Scenario:
        """Read a scenario TOML file (format of assets/scenarios/*.toml)."""
    @staticmethod
    def builtin(name: Literal["none", "wall", "trees"]) -> Scenario: ...
    @staticmethod
    def none() -> Scenario: ...
    @staticmethod
    def wall(height: float) -> Scenario:
        """A wall of `height` m (0.3 to 3.5) beside the truck."""
    @staticmethod
    def trees(p1: tuple[float, float], p2: tuple[float, float]) -> Scenario:
        """Two trees at ground positions (x, y), m."""
    @staticmethod
    def from_toml(text: str) -> Scenario: ...
    @staticmethod
    def builtin_names() -> list[str]: ...
    def to_toml(self) -> str: ...
    def save(self, path: _Path) -> None: ...
    def __eq__(self, value: object, /) -> bool: ...
    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> Literal["none", "wall", "trees"]: ...
    @property
    def obstacles(self) -> dict[str, Any]:
        """As in the TOML file: {"kind": "wall", "height": 1.5}, {"kind": "trees",
        "positions": [[x1, y1], [x2, y2]]}, {"kind": "none"}."""
    @property
    def parameters(self) -> _Array:
        """Network context: (0,) none, (1,) [h] wall, (4,) [x1, y1, x2, y2] trees, m."""
    @property
    def start_qa(self) -> _Array | None: ...
    @property
    def goal_qa(self) -> _Array | None: ...
    def check(self, q: _ArrayLike, crane: Crane | None = None) -> Check:
        """Signed distances of every crane-body/obstacle pair at q: 7 values, or 5
        actuated ones with the grapple hanging (keys of `craneplan check --json`)."""
    def distances(self, q: _ArrayLike, crane: Crane | None = None) -> _Array:
        """(n_pairs,) signed distances, m, in the order of check()'s pairs."""
    def collision_free(self, q: _ArrayLike, crane: Crane | None = None) -> bool: ...

@type_check_only
class SwingValidation(TypedDict):
    """The swing-aware replay: the actuated motion as planned, the grapple swinging under
    the dynamics (4.9), checked densely over the motion and the settling after it."""
    collision_free: bool
    min_clearance_m: float
    max_swing_rad: float
    final_energy: float
    settle_time_s: float | None
    model: str
    validation: dict[str, Any]

@type_check_only
class Validation(TypedDict, total=False):
    points: int
    collision_free: bool
    min_clearance: float
    """Smallest signed distance over all pairs and points, m (negative = penetration)."""
    max_position_violation: float
    max_velocity_ratio: float
    max_acceleration_ratio: float
    goal_error: float
    """Distance of the final gripper point (grapple hanging) from the goal's, m."""
    swing: SwingValidation
    swing_error: str

@final
class Trajectory:
    """A planned, validated trajectory: the trajectory file `craneplan plan --out` writes.
    Arrays are read-only."""

    @staticmethod
    def load(path: _Path) -> Trajectory: ...
    def save(self, path: _Path) -> None: ...
    def to_json(self) -> str: ...
    def __len__(self) -> int: ...
    @property
    def planner(self) -> str: ...
    @property
    def t(self) -> _Array:
        """(n,) sample times k * dt, s."""
    @property
    def q(self) -> _Array:
        """(n, 7) joint positions."""
    @property
    def qd(self) -> _Array:
        """(n, 7) joint velocities."""
    @property
    def u(self) -> _Array | None:
        """(n - 1, 5) controls (iLQR-MPC, control net), else None."""
    @property
    def via_points(self) -> _Array | None:
        """(k, 5) via-points (VP-STO, via-point net), else None."""
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    @property
    def compute_time_s(self) -> float: ...
    @property
    def stop_reason(self) -> str: ...
    @property
    def stop_detail(self) -> str: ...
    @property
    def final_energy(self) -> float: ...
    @property
    def validation(self) -> Validation: ...
    @property
    def settings(self) -> dict[str, Any]:
        """The planner's settings and the facts of its run, as in the file."""
    @property
    def scenario(self) -> Scenario: ...
    @property
    def start_qa(self) -> _Array: ...
    @property
    def goal_qa(self) -> _Array: ...
    @property
    def goal_gripper(self) -> _Array:
        """(3,) gripper point of the goal, m."""

def plan(
    scenario: Scenario,
    goal: _ArrayLike,
    planner: str = "vpsto",
    seed: int | None = None,
    *,
    q7: float = 0.0,
    start: _ArrayLike | None = None,
    settings: dict[str, Any] | None = None,
    network: _Path | None = None,
    crane: Crane | None = None,
) -> Trajectory:
    """Plan from the scenario's start (or `start` (5,)) to `goal`: a gripper position (3,),
    m, solved by IK with rotator angle q7, or actuated joints (5,). planner: one of
    planners(). seed: VP-STO's seed. settings: overrides of the planner settings.
    network: a network file for the network planners (default: the shipped one). Releases
    the GIL while planning; Ctrl-C cancels."""

def planners() -> list[str]:
    """The planner names plan() accepts."""

def shipped_network(policy: Literal["via-point", "control"], kind: Literal["none", "wall", "trees"]) -> tuple[str, bytes]:
    """(file name, safetensors bytes) of the network shipped for a policy and scenario kind."""

"""Dynamics of the 3-DOF serial-parallel hybrid humanoid arm (HHA).

``M(q) q'' + C(q, q') q' + G(q) + F + tau_d = tau`` with q the slip-tube positions
(m) and tau the motor thrusts (N), derived by Lagrange (``scripts/derive_dynamics.py``)
from the geometry documented in ``hha_plant/README.md``. Pure Python floats, no numpy.
"""

from hha_plant.dynamics import (
    DISTURBANCE_COEFFICIENTS,
    Vector3,
    coriolis_matrix,
    disturbance,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    inverse_dynamics_of,
    mass_matrix,
    potential_energy,
    solve_symmetric3,
    total_energy,
)
from hha_plant.integrator import (
    PlantDivergenceError,
    StepResult,
    StrokeRangeError,
    rk4_step,
    simulate_open_loop,
)
from hha_plant.kinematics import (
    LinkageAngles,
    drawing_points,
    forward_kinematics,
    linkage_angles,
    linkage_jacobian,
    points_upper_arm_frame,
    wrist_jacobian,
)
from hha_plant.params import SINGULARITY_MARGIN, ArmParams, check_in_stroke
from hha_plant.validators import ParameterError

#: The paper's initial state reading of Fig. 6: q(0), m (at rest).
PAPER_INITIAL_POSITION = (0.22, 0.17, 0.10)

__all__ = [
    "DISTURBANCE_COEFFICIENTS",
    "PAPER_INITIAL_POSITION",
    "SINGULARITY_MARGIN",
    "ArmParams",
    "LinkageAngles",
    "ParameterError",
    "PlantDivergenceError",
    "StepResult",
    "StrokeRangeError",
    "Vector3",
    "check_in_stroke",
    "coriolis_matrix",
    "disturbance",
    "drawing_points",
    "forward_dynamics",
    "forward_kinematics",
    "gravity_vector",
    "inverse_dynamics",
    "inverse_dynamics_of",
    "linkage_angles",
    "linkage_jacobian",
    "mass_matrix",
    "points_upper_arm_frame",
    "potential_energy",
    "rk4_step",
    "simulate_open_loop",
    "solve_symmetric3",
    "total_energy",
    "wrist_jacobian",
]

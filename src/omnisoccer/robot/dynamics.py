"""The paper's rigid-body model of a wheeled robot with DC motors, as equations and as a
state-space system. It is the model for control design and the test oracle of the simulator.

Body-frame twist ``nu = (vx, vy, omega)`` (m/s, m/s, rad/s, RCS). With the wheel Jacobian W
(see ``kinematics``), the motor rim forces ``f = a U - b W nu`` and no wheel slip::

    M nu' = W^T (a U - b W nu) + m (omega vy, -omega vx, 0)
    M = diag(m, m, J) + m_rim W^T W

The last term of the first line is the Coriolis term of a rotating frame; ``m_rim`` is the rotor
inertia reflected to the rim. For three omni wheels 120 deg apart W^T W = diag(3/2, 3/2, 3 L^2),
so with m_rim = 0 this is the paper's (Kalmar-Nagy et al. 2004)::

    m P'' + (3b/2) P' = a R(theta) B U,     J theta'' + 3 b L^2 theta' = a L sum(U_i)

The pose follows ``(x, y)' = R(theta) (vx, vy)`` and ``theta' = omega``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.robot.kinematics import WheelGeometry
from omnisoccer.robot.motor import DcMotor


@dataclass(frozen=True)
class BodyModel:
    """A rigid robot body on driven wheels.

    Attributes:
        mass: body mass (kg).
        inertia: moment of inertia about the vertical axis (kg m^2).
        wheels: drive wheel geometry.
        motor: motor of every drive wheel.
        mass_matrix: (3, 3) effective inertia M including the reflected rotor inertia.
        damping: (3, 3) back-EMF damping ``b W^T W``.
        input_matrix: (3, n) voltage to generalised force ``a W^T``.
    """

    mass: float
    inertia: float
    wheels: WheelGeometry
    motor: DcMotor
    mass_matrix: NDArray[np.float64] = field(init=False, repr=False)
    damping: NDArray[np.float64] = field(init=False, repr=False)
    input_matrix: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = self.wheels.jacobian
        wtw = w.T @ w
        mm = np.diag([self.mass, self.mass, self.inertia]) + self.motor.rim_mass * wtw
        object.__setattr__(self, "mass_matrix", mm)
        object.__setattr__(self, "damping", self.motor.b * wtw)
        object.__setattr__(self, "input_matrix", self.motor.a * w.T)

    @classmethod
    def from_config(cls, robot: RobotConfig) -> BodyModel:
        """The body model of a robot preset."""
        wheels = WheelGeometry.from_config(robot.wheels)
        motor = DcMotor.from_config(robot.motor, robot.wheels.radius, robot.wheels.inertia)
        return cls(robot.mass, robot.inertia, wheels, motor)


@dataclass(frozen=True)
class LinearModel:
    """``nu' = A nu + B U``: twist dynamics without the Coriolis term (state (3,), input (n,))."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]


def state_space(model: BodyModel) -> LinearModel:
    """The linear body-frame model, exact while the robot does not turn."""
    m_inv = np.linalg.inv(model.mass_matrix)
    return LinearModel(A=-m_inv @ model.damping, B=m_inv @ model.input_matrix)


def steady_twist(model: BodyModel, voltages: ArrayLike) -> NDArray[np.float64]:
    """The body twist (3,) that constant ``voltages`` (n,) settle to (least squares for n > 3)."""
    u = model.motor.clip(voltages)
    return np.linalg.lstsq(model.damping, model.input_matrix @ u, rcond=None)[0]


def derivatives(t: float, x: ArrayLike, u: ArrayLike, model: BodyModel) -> NDArray[np.float64]:
    """Time derivative of the state ``x = [x, y, theta, vx, vy, omega]`` (FCS pose, RCS twist).

    Args:
        t: time (s), unused: the model is time invariant.
        x: (6,) state.
        u: (n,) wheel voltages (V), clipped to the supply.
        model: the robot's body model.
    """
    x = np.asarray(x, float)
    theta, nu = x[2], x[3:]
    c, s = np.cos(theta), np.sin(theta)
    coriolis = model.mass * np.array([nu[2] * nu[1], -nu[2] * nu[0], 0.0])
    force = model.input_matrix @ model.motor.clip(u) - model.damping @ nu + coriolis
    nu_dot = np.linalg.solve(model.mass_matrix, force)
    return np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2], *nu_dot])


@dataclass(frozen=True)
class Trajectory:
    """A simulated response: times (k,) in s and states (k, 6) ``[x, y, theta, vx, vy, omega]``."""

    t: NDArray[np.float64]
    x: NDArray[np.float64]


def simulate(model: BodyModel, x0: ArrayLike, voltages: ArrayLike, t_eval: ArrayLike) -> Trajectory:
    """Integrate the model under constant ``voltages`` (n,) from ``x0`` (6,) over ``t_eval`` (s)."""
    # Imported here: scipy.integrate is a third of the package's import time, and only this
    # offline check of the model integrates it.
    from scipy.integrate import solve_ivp

    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(
        derivatives,
        (float(t_eval[0]), float(t_eval[-1])),
        np.asarray(x0, float),
        t_eval=t_eval,
        args=(np.asarray(voltages, float), model),
        rtol=1e-8,
        atol=1e-10,
    )
    return Trajectory(t=sol.t, x=sol.y.T)

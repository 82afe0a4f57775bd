"""A geared DC motor driving a wheel, as a force at the wheel rim.

With gear ratio n, torque constant k_t (N m/A), back-EMF constant k_e (V s/rad), armature
resistance R_a (ohm) and wheel radius r (m), and neglecting the armature inductance, the force
the motor puts on the rim at voltage U and rim speed v is::

    f = a U - b v,     a = n k_t / (R_a r)   [N/V],     b = n^2 k_t k_e / (R_a r^2)   [N s/m]

The rotor's inertia seen at the rim adds a mass ``(J_wheel + n^2 J_rotor) / r^2`` (kg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import MotorConfig


@dataclass(frozen=True)
class DcMotor:
    """Rim-force model of one geared DC motor.

    Attributes:
        a: force per volt (N/V).
        b: force per rim speed (N s/m), the back-EMF damping.
        voltage_max: supply limit (V).
        rim_mass: rotor plus wheel inertia reflected to the rim (kg).
    """

    a: float
    b: float
    voltage_max: float
    rim_mass: float

    @classmethod
    def from_config(cls, motor: MotorConfig, wheel_radius: float, wheel_inertia: float) -> DcMotor:
        """Derive ``a`` and ``b`` from the motor's constants and the wheel radius (m)."""
        n, r = motor.gear_ratio, wheel_radius
        a = n * motor.torque_constant / (motor.resistance * r)
        b = n**2 * motor.torque_constant * motor.back_emf_constant / (motor.resistance * r**2)
        rim_mass = (wheel_inertia + n**2 * motor.rotor_inertia) / r**2
        return cls(a=a, b=b, voltage_max=motor.voltage_max, rim_mass=rim_mass)

    def clip(self, voltage: ArrayLike) -> NDArray[np.float64]:
        """Voltages limited to the supply (V)."""
        return np.clip(voltage, -self.voltage_max, self.voltage_max)

    def force(self, voltage: ArrayLike, rim_speed: ArrayLike) -> NDArray[np.float64]:
        """Rim force (N) at ``voltage`` (V, clipped to the supply) and ``rim_speed`` (m/s)."""
        return self.a * self.clip(voltage) - self.b * np.asarray(rim_speed, float)

    def voltage_for_speed(self, rim_speed: ArrayLike) -> NDArray[np.float64]:
        """Voltage (V) that holds ``rim_speed`` (m/s) with no load: U = (b/a) v."""
        return (self.b / self.a) * np.asarray(rim_speed, float)

    @property
    def free_speed(self) -> float:
        """No-load rim speed at full voltage (m/s)."""
        return self.a * self.voltage_max / self.b

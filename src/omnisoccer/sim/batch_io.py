"""The simulator's side of the 200 Hz control tick of all robots, one compiled call per stage.

Kernels and their readable NumPy twins (tested equal in ``tests/sim/test_batch_io.py``):

- :func:`_encoder_counts` (:func:`encoder_counts_reference`): every robot's quantised
  cumulative encoder counts, ``floor(angle * counts_per_rad)`` (drive and free wheels), into
  the caller's arrays;
- :func:`_put_commands` (:func:`put_commands_reference`): every robot's voltages checked
  (the sum of a robot's own ``n_i`` voltages finite, as one robot's command is checked) and
  held now (no actuation delay) or put on the delay ring at slot
  ``(tick + delay_i) % size``;
- :func:`_release_commands` (:func:`release_commands_reference`): the ring's slot
  ``tick % size`` handed to the wheels and emptied;
- :func:`_physics_steps` (:func:`physics_steps_reference`): a control period's physics steps,
  each the wheels' forces (:func:`~omnisoccer.sim.traction.traction_step`) then MuJoCo's
  ``mj_step``, called from the kernel through its C address (:func:`mj_step_address`) on the
  model's and data's C structs: one call per tick instead of two per physics step.

Arrays: ``N`` robots, ``W`` the most wheels of any robot (robot ``i``'s are its first ``n_i``
columns, the others are never read or written), ``S`` the ring's slots (the longest delay + 1,
control ticks).
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic
from numpy.typing import NDArray

from omnisoccer.sim.traction import TractionState, traction_step


def encoder_counts_reference(
    wheel_angle: NDArray[np.float64],
    counts_per_rad_drive: NDArray[np.float64],
    free_angle: NDArray[np.float64],
    counts_per_rad_free: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Cumulative encoder counts ``floor(angle * counts_per_rad)`` of every wheel.

    Args:
        wheel_angle: (N, W) drive-wheel angles (rad).
        counts_per_rad_drive: (N, 1) counts per drive-wheel radian.
        free_angle: (N, F) free-wheel angles (rad).
        counts_per_rad_free: (N, 1) counts per free-wheel radian.

    Returns:
        (N, W) drive and (N, F) free counts (int64).
    """
    drive = np.floor(wheel_angle * counts_per_rad_drive).astype(np.int64)
    free = np.floor(free_angle * counts_per_rad_free).astype(np.int64)
    return drive, free


@numba.njit(cache=True)
def _encoder_counts(
    wheel_angle, counts_per_rad_drive, free_angle, counts_per_rad_free, drive, free
):  # pragma: no cover - compiled
    """:func:`encoder_counts_reference` in one pass (the same floats: one product, floored),
    written into the caller's new ``drive`` (N, W) and ``free`` (N, F) int64 arrays: a
    compiled call boxes every array it returns, which costs more than making them outside."""
    n, w = wheel_angle.shape
    f = free_angle.shape[1]
    for i in range(n):
        cd, cf = counts_per_rad_drive[i, 0], counts_per_rad_free[i, 0]
        for j in range(w):
            drive[i, j] = np.int64(math.floor(wheel_angle[i, j] * cd))
        for j in range(f):
            free[i, j] = np.int64(math.floor(free_angle[i, j] * cf))


def put_commands_reference(
    tick: int,
    volts: NDArray[np.float64],
    n_wheels: NDArray[np.int64],
    delays: NDArray[np.int64],
    voltage: NDArray[np.float64],
    ring_volts: NDArray[np.float64],
    ring_due: NDArray[np.bool_],
) -> int:
    """Every robot's voltages applied at control tick ``tick``, in place.

    Robot ``i``'s voltages ``volts[i, :n_i]`` (V) must sum to a finite number; if one robot's
    do not, nothing changes and its index comes back. Otherwise a robot without delay
    (``delays[i] == 0``) holds them now (``voltage[i, :n_i]``), a delayed one has them put in
    slot ``(tick + delays[i]) % S`` of the ring (``ring_volts`` (S, N, W), ``ring_due``
    (S, N) set), and -1 comes back.
    """
    for i, nw in enumerate(n_wheels.tolist()):
        if not math.isfinite(sum(volts[i, :nw].tolist())):
            return i
    for i, (nw, d) in enumerate(zip(n_wheels.tolist(), delays.tolist(), strict=True)):
        if d == 0:
            voltage[i, :nw] = volts[i, :nw]
        else:
            slot = (tick + d) % ring_due.shape[0]
            ring_volts[slot, i, :nw] = volts[i, :nw]
            ring_due[slot, i] = True
    return -1


@numba.njit(cache=True)
def _put_commands(
    tick, volts, n_wheels, delays, voltage, ring_volts, ring_due
):  # pragma: no cover - compiled
    """:func:`put_commands_reference` in one pass (the sums in the same order)."""
    n = volts.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n_wheels[i]):
            s += volts[i, j]
        if not math.isfinite(s):
            return i
    size = ring_due.shape[0]
    for i in range(n):
        d = delays[i]
        if d == 0:
            for j in range(n_wheels[i]):
                voltage[i, j] = volts[i, j]
        else:
            slot = (tick + d) % size
            for j in range(n_wheels[i]):
                ring_volts[slot, i, j] = volts[i, j]
            ring_due[slot, i] = True
    return -1


def release_commands_reference(
    tick: int,
    n_wheels: NDArray[np.int64],
    voltage: NDArray[np.float64],
    ring_volts: NDArray[np.float64],
    ring_due: NDArray[np.bool_],
) -> bool:
    """The commands due at control tick ``tick`` (slot ``tick % S`` of the ring) held by the
    wheels (``voltage`` (N, W), in place) and taken off the ring; whether there were any."""
    slot = tick % ring_due.shape[0]
    due = ring_due[slot]
    if not due.any():
        return False
    for i in np.flatnonzero(due).tolist():
        nw = int(n_wheels[i])
        voltage[i, :nw] = ring_volts[slot, i, :nw]
    due[:] = False
    return True


@numba.njit(cache=True)
def _release_commands(tick, n_wheels, voltage, ring_volts, ring_due):  # pragma: no cover - compiled
    """:func:`release_commands_reference` in one pass."""
    slot = tick % ring_due.shape[0]
    any_due = False
    for i in range(ring_due.shape[1]):
        if ring_due[slot, i]:
            any_due = True
            for j in range(n_wheels[i]):
                voltage[i, j] = ring_volts[slot, i, j]
            ring_due[slot, i] = False
    return any_due


@functools.cache
def mj_step_address() -> int | None:
    """The C address of ``mj_step`` in the MuJoCo library the ``mujoco`` package loaded
    (opening it again returns the loaded copy), the one its binding calls; None where no
    such library file lies beside the package (a framework build, another layout): the
    simulator then steps through the binding."""
    here = Path(mujoco.__file__).parent
    for name in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        for lib in sorted(here.glob(name)):
            try:
                return ctypes.cast(ctypes.CDLL(str(lib)).mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):  # not loadable, or no such symbol
                continue
    return None


def physics_steps_reference(
    n: int,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qadr: NDArray[np.int64],
    dadr: NDArray[np.int64],
    dt: float,
    state: TractionState,
) -> None:
    """``n`` physics steps of ``dt`` (s) with the commands held: each the wheels' forces on
    the robots' joints (``qadr``/``dadr`` (N,): their qpos/qvel addresses) written into
    ``data.qfrc_applied``, then ``mujoco.mj_step``."""
    for _ in range(n):
        traction_step(data.qpos, data.qvel, data.qfrc_applied, qadr, dadr, dt, *state)
        mujoco.mj_step(model, data)


@intrinsic
def _call_void_pp(typingctx, fn, a, b):  # pragma: no cover - compiled
    """Call the C function ``void fn(void *a, void *b)`` at address ``fn`` (all intp)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, nogil=True)  # as the binding's mj_step, without the GIL
def _physics_steps(
    n, mj_step, model, data, qpos, qvel, qfrc, qadr, dadr, dt, *state
):  # pragma: no cover - compiled
    """:func:`physics_steps_reference` in one call: ``mj_step`` (its C address) on the
    model's and data's C structs (their addresses), ``state`` the :class:`TractionState`
    arrays in order; ``qpos``, ``qvel``, ``qfrc`` the data's own buffers.

    MuJoCo's warnings are counted in the data as ever; a MuJoCo *error* in a step (where the
    binding would raise ``mujoco.FatalError``) ends the process.
    """
    for _ in range(n):
        traction_step(qpos, qvel, qfrc, qadr, dadr, dt, *state)
        _call_void_pp(mj_step, model, data)

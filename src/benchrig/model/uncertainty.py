"""Uncertainty of the clamped-foot force prediction: GUM linear propagation and Monte Carlo.

The measurand is the predicted scale reading of one configuration, the mean over the reported
motor states of ``max(scale_sign * F_x, 0)`` with ``F = J^-T(q) tau`` (``foot_force_at_joints``),
``q_link = offset + direction * q_motor`` and ``tau_link = direction * I * k_t`` per motor
(docs/architecture.md). Its inputs carry standard uncertainties (``PredictionUncertainties``):

- link lengths (each link, or per link),
- each motor's calibration offset,
- the torque constant, relative, either one error common to both motors (one supply of
  magnets and windings, one datasheet value: the default) or one per motor,
- joint friction, a value ± its uncertainty per joint.

Friction enters as the stall of a clamped foot: the torque ramps up, the joint would turn
in the direction of its torque, so static friction opposes it and the link receives
``sign(tau) * max(|tau| - f, 0)`` (the twin's model, ``benchrig.sim.world``). This holds
while loading (the ramp up to the hold); on unloading friction would reverse. Friction is
clipped at zero; a friction known only to lie in [0, f_max] is entered as f_max/2 ± f_max/√12.

API (what the report calls per configuration, with the states it reads from the log)::

    state = ConfigurationState(
        "baseline", lengths,
        motors={"A": MotorReading(position_rad, current_a, offset_rad, direction, k_t), "D": ...},
        scale_sign=-1.0)
    p = propagate(state, PredictionUncertainties(), method="linear")   # or "monte-carlo"
    p.value_n, p.u_n, p.U_n, p.contributions     # contributions: source -> u (N), largest first
    r = ratio_uncertainties([base, rbc, en], reference="baseline")    # name -> Propagated ratio
    m = measurement_uncertainty(repeat_means_n, display_step_n=0.098, accuracy_n=...)
    normalised_error(measured_n, m.U_n, p.value_n, p.U_n)               # E_n

``position_rad`` and ``current_a`` may be arrays over the samples of a hold (the prediction is
their mean) or single values. Sources shared between configurations (the motors' offsets,
torque constants and friction; a link kept at the same length) are the same random variable
in every configuration: a common torque-constant error scales every force alike and cancels in
ratios, which the ratio's uncertainty shows. A link set to another length is another setting of
the stage, with its own independent error. Inputs are normal; the linear method uses central
differences of the model at ±u/100; Monte Carlo (JCGM 101) draws ``draws`` samples of every
input at once and evaluates the model vectorised, with a fixed seed (reproducible).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from benchrig.model.jacobian import jacobian
from benchrig.model.kinematics import (
    DEFAULT_MODE,
    FloatArray,
    assembly_branch,
    forward_kinematics,
    inverse_kinematics,
)
from benchrig.model.lengths import LINK_NAMES, LengthArrays, LinkLengths
from benchrig.model.statics import foot_force, max_force_per_nm

Method = Literal["linear", "monte-carlo"]
METHODS: tuple[str, ...] = ("linear", "monte-carlo")
MOTOR_NAMES: tuple[str, ...] = ("A", "D")
#: Coverage factor of expanded uncertainties (ISO/IEC 17043, about 95 % for a normal output).
COVERAGE_K = 2.0
DEFAULT_DRAWS = 20_000
#: Default standard uncertainty of a motor's calibration offset: 0.5 degree.
DEFAULT_OFFSET_U_RAD = math.radians(0.5)
DEFAULT_SEED = 20_260_512
#: Finite-difference step of the linear method, as a fraction of each input's uncertainty.
_FD_FRACTION = 0.01

PerItem = float | Mapping[str, float]


@dataclass(frozen=True)
class MotorReading:
    """One motor's reported state (arrays over samples, or one value) and its rig calibration."""

    position_rad: ArrayLike
    current_a: ArrayLike
    offset_rad: float
    direction: int
    torque_constant_nm_per_a: float


@dataclass(frozen=True)
class ConfigurationState:
    """A configuration as the report sees it: geometry, motor readings, scale axis."""

    name: str
    lengths: LinkLengths
    motors: Mapping[str, MotorReading]
    scale_sign: float = 1.0
    branch: str = "down"


def state_at_pose(
    name: str,
    lengths: LinkLengths,
    foot_m: tuple[float, float],
    current_a: float,
    calibration: Mapping[str, tuple[float, int]],
    torque_constant_nm_per_a: Mapping[str, float],
    scale_sign: float = 1.0,
    mode: str = DEFAULT_MODE,
) -> ConfigurationState:
    """The readings a rig would report holding the foot at ``foot_m`` with both motors at
    ``current_a`` in the signs that tension the scale (the planner's torque vertex):
    ``calibration`` maps a motor to (offset_rad, direction)."""
    state = inverse_kinematics(lengths, foot_m[0], foot_m[1], mode)
    signs = scale_sign * max_force_per_nm(jacobian(lengths, state)).signs_x
    q_link = {"A": float(state.q_a), "D": float(state.q_d)}
    motors = {}
    for i, motor in enumerate(MOTOR_NAMES):
        offset, direction = calibration[motor]
        motors[motor] = MotorReading(
            position_rad=(q_link[motor] - offset) / direction,
            current_a=direction * float(signs[i]) * current_a,
            offset_rad=offset,
            direction=direction,
            torque_constant_nm_per_a=torque_constant_nm_per_a[motor],
        )
    return ConfigurationState(name, lengths, motors, scale_sign, str(assembly_branch(state)))


@dataclass(frozen=True)
class PredictionUncertainties:
    """Standard uncertainties of the model's inputs (a number for all, or a mapping per item).

    ``link_length_m``: per link (A..N); ``offset_rad``: per motor (A, D);
    ``torque_constant_rel``: relative, common to both motors when ``torque_constant_common``;
    ``friction_nm`` ± ``friction_u_nm``: each joint's static friction and its uncertainty.
    """

    link_length_m: PerItem = 0.001
    offset_rad: PerItem = DEFAULT_OFFSET_U_RAD
    torque_constant_rel: PerItem = 0.05
    torque_constant_common: bool = True
    friction_nm: PerItem = 0.0
    friction_u_nm: PerItem = 0.0

    def __post_init__(self) -> None:
        for name in (
            "link_length_m",
            "offset_rad",
            "torque_constant_rel",
            "friction_nm",
            "friction_u_nm",
        ):
            for key, value in _items(getattr(self, name), _keys(name)).items():
                if not (math.isfinite(value) and value >= 0.0):
                    raise ValueError(f"{name}[{key}] must be a finite number >= 0, got {value!r}")


def _keys(name: str) -> tuple[str, ...]:
    return LINK_NAMES if name == "link_length_m" else MOTOR_NAMES


def _items(value: PerItem, keys: tuple[str, ...]) -> dict[str, float]:
    if isinstance(value, Mapping):
        unknown = set(value) - set(keys)
        if unknown:
            raise ValueError(f"unknown item(s) {sorted(unknown)}; expected {', '.join(keys)}")
        return {k: float(value.get(k, 0.0)) for k in keys}
    return dict.fromkeys(keys, float(value))


@dataclass(frozen=True)
class Propagated:
    """A predicted value (N, or a ratio) with its standard uncertainty and budget.

    ``contributions``: each source's share of u (|c_i| u_i for the linear method; the standard
    deviation with only that source varied for Monte Carlo), largest first. ``interval`` is the
    probabilistically symmetric 95 % coverage interval (Monte Carlo only).
    """

    value: float
    u: float
    method: str
    contributions: dict[str, float]
    k: float = COVERAGE_K
    interval: tuple[float, float] | None = None

    @property
    def U(self) -> float:  # noqa: N802 - GUM's symbol for expanded uncertainty
        """Expanded uncertainty k·u."""
        return self.k * self.u

    @property
    def value_n(self) -> float:
        """The value, in newtons when it is a force."""
        return self.value

    @property
    def u_n(self) -> float:
        """Standard uncertainty, in newtons when the value is a force."""
        return self.u

    @property
    def U_n(self) -> float:  # noqa: N802
        """Expanded uncertainty, in newtons when the value is a force."""
        return self.U


@dataclass(frozen=True)
class _Source:
    """One independent input: a named standard uncertainty and what it perturbs."""

    name: str
    kind: Literal["length", "offset", "torque_constant", "friction"]
    item: str  # link, motor, or "common"
    u: float
    length_m: float = math.nan  # the nominal length a length error belongs to


def _sources(
    states: Sequence[ConfigurationState], budget: PredictionUncertainties
) -> list[_Source]:
    out: list[_Source] = []
    u_len = _items(budget.link_length_m, LINK_NAMES)
    for link in LINK_NAMES:
        values = sorted({getattr(s.lengths, link) for s in states})
        for value in values:
            name = f"length {link}" if len(values) == 1 else f"length {link}={value * 100:g} cm"
            out.append(_Source(name, "length", link, u_len[link], value))
    for motor, u in _items(budget.offset_rad, MOTOR_NAMES).items():
        out.append(_Source(f"offset {motor}", "offset", motor, u))
    u_kt = _items(budget.torque_constant_rel, MOTOR_NAMES)
    if budget.torque_constant_common:
        out.append(_Source("torque constant", "torque_constant", "common", max(u_kt.values())))
    else:
        out.extend(
            _Source(f"torque constant {m}", "torque_constant", m, u) for m, u in u_kt.items()
        )
    for motor, u in _items(budget.friction_u_nm, MOTOR_NAMES).items():
        out.append(_Source(f"friction {motor}", "friction", motor, u))
    return [s for s in out if s.u > 0.0]


def _lengths_batch(
    state: ConfigurationState, sources: list[_Source], deltas: FloatArray
) -> LinkLengths:
    """The configuration's lengths perturbed per draw, as arrays of shape (draws, 1)."""
    values: dict[str, FloatArray | float] = dict(state.lengths.as_dict())
    for j, src in enumerate(sources):
        if src.kind == "length" and getattr(state.lengths, src.item) == src.length_m:
            values[src.item] = values[src.item] + deltas[:, j : j + 1]
    return LengthArrays(**values).as_lengths()


def _evaluate(
    state: ConfigurationState,
    sources: list[_Source],
    deltas: FloatArray,
    friction_nm: Mapping[str, float],
) -> FloatArray:
    """Predicted scale reading (N) for each row of ``deltas`` (draws x sources)."""
    q: dict[str, FloatArray] = {}
    tau: dict[str, FloatArray] = {}
    for motor in MOTOR_NAMES:
        reading = state.motors[motor]
        pos = np.atleast_1d(np.asarray(reading.position_rad, dtype=np.float64))[None, :]
        cur = np.atleast_1d(np.asarray(reading.current_a, dtype=np.float64))[None, :]
        offset = np.full((deltas.shape[0], 1), reading.offset_rad)
        kt = np.full((deltas.shape[0], 1), reading.torque_constant_nm_per_a)
        friction = np.full((deltas.shape[0], 1), friction_nm[motor])
        for j, src in enumerate(sources):
            d = deltas[:, j : j + 1]
            if src.kind == "offset" and src.item == motor:
                offset = offset + d
            elif src.kind == "torque_constant" and src.item in (motor, "common"):
                kt = kt * (1.0 + d)
            elif src.kind == "friction" and src.item == motor:
                friction = friction + d
        q[motor] = offset + reading.direction * pos
        applied = reading.direction * cur * kt
        delivered = np.maximum(np.abs(applied) - np.maximum(friction, 0.0), 0.0)
        tau[motor] = np.sign(applied) * delivered
    shape = np.broadcast_shapes(q["A"].shape, q["D"].shape, tau["A"].shape, tau["D"].shape)
    lengths = _lengths_batch(state, sources, deltas)
    fk = forward_kinematics(
        lengths, np.broadcast_to(q["A"], shape), np.broadcast_to(q["D"], shape), state.branch
    )
    force = foot_force(jacobian(lengths, fk), tau["A"], tau["D"])
    with np.errstate(invalid="ignore"):
        scale = np.maximum(state.scale_sign * force[..., 0], 0.0)
    return np.asarray(scale.mean(axis=-1), dtype=np.float64)


def _friction(budget: PredictionUncertainties) -> dict[str, float]:
    return _items(budget.friction_nm, MOTOR_NAMES)


def _outputs(
    states: Sequence[ConfigurationState],
    sources: list[_Source],
    deltas: FloatArray,
    budget: PredictionUncertainties,
) -> FloatArray:
    """Predictions of every configuration per draw, shape (draws, configurations)."""
    friction = _friction(budget)
    return np.stack([_evaluate(s, sources, deltas, friction) for s in states], axis=-1)


def _linear(
    states: Sequence[ConfigurationState],
    sources: list[_Source],
    budget: PredictionUncertainties,
    reference: int | None,
) -> list[Propagated]:
    p = len(sources)
    u = np.array([s.u for s in sources])
    steps = _FD_FRACTION * u
    deltas = np.concatenate((np.zeros((1, p)), np.diag(steps), -np.diag(steps)))
    y = _outputs(states, sources, deltas, budget)
    if reference is not None:
        y = y / y[:, reference : reference + 1]
    nominal = y[0]
    sens = (y[1 : p + 1] - y[p + 1 :]) / (2.0 * steps[:, None])  # (sources, outputs)
    contrib = np.abs(sens) * u[:, None]
    return [
        Propagated(
            float(nominal[i]),
            float(np.sqrt(np.sum(contrib[:, i] ** 2))),
            "linear",
            _budget(sources, contrib[:, i]),
        )
        for i in range(len(states))
    ]


def _monte_carlo(
    states: Sequence[ConfigurationState],
    sources: list[_Source],
    budget: PredictionUncertainties,
    reference: int | None,
    draws: int,
    seed: int,
) -> list[Propagated]:
    p = len(sources)
    rng = np.random.default_rng(seed)
    u = np.array([s.u for s in sources])
    deltas = rng.standard_normal((draws, p)) * u
    nominal = _outputs(states, sources, np.zeros((1, p)), budget)[0]
    y = _outputs(states, sources, deltas, budget)
    if reference is not None:
        nominal = nominal / nominal[reference]
        y = y / y[:, reference : reference + 1]
    one_at_a_time = np.zeros((p, len(states)))
    for j in range(p):
        only = np.zeros_like(deltas)
        only[:, j] = deltas[:, j]
        yj = _outputs(states, sources, only, budget)
        if reference is not None:
            yj = yj / yj[:, reference : reference + 1]
        one_at_a_time[j] = np.nanstd(yj, axis=0, ddof=1)
    lo, hi = np.nanquantile(y, [0.025, 0.975], axis=0)
    sd = np.nanstd(y, axis=0, ddof=1)
    return [
        Propagated(
            float(nominal[i]),
            float(sd[i]),
            "monte-carlo",
            _budget(sources, one_at_a_time[:, i]),
            interval=(float(lo[i]), float(hi[i])),
        )
        for i in range(len(states))
    ]


def _budget(sources: list[_Source], contributions: FloatArray) -> dict[str, float]:
    order = np.argsort(-contributions, kind="stable")
    return {sources[j].name: float(contributions[j]) for j in order}


def _run(
    states: Sequence[ConfigurationState],
    budget: PredictionUncertainties,
    method: str,
    reference: int | None,
    draws: int,
    seed: int,
) -> list[Propagated]:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; methods are {', '.join(METHODS)}")
    sources = _sources(states, budget)
    if not sources:
        nominal = _outputs(states, sources, np.zeros((1, 0)), budget)[0]
        if reference is not None:
            nominal = nominal / nominal[reference]
        return [Propagated(float(v), 0.0, method, {}) for v in nominal]
    if method == "linear":
        return _linear(states, sources, budget, reference)
    return _monte_carlo(states, sources, budget, reference, draws, seed)


def propagate(
    state: ConfigurationState,
    budget: PredictionUncertainties | None = None,
    method: str = "linear",
    draws: int = DEFAULT_DRAWS,
    seed: int = DEFAULT_SEED,
) -> Propagated:
    """The predicted scale reading of one configuration (N) with its uncertainty."""
    return _run([state], budget or PredictionUncertainties(), method, None, draws, seed)[0]


def propagate_all(
    states: Sequence[ConfigurationState],
    budget: PredictionUncertainties | None = None,
    method: str = "linear",
    draws: int = DEFAULT_DRAWS,
    seed: int = DEFAULT_SEED,
) -> dict[str, Propagated]:
    """Every configuration's prediction with its uncertainty, the shared sources drawn once."""
    results = _run(states, budget or PredictionUncertainties(), method, None, draws, seed)
    return {s.name: r for s, r in zip(states, results, strict=True)}


def ratio_uncertainties(
    states: Sequence[ConfigurationState],
    reference: str,
    budget: PredictionUncertainties | None = None,
    method: str = "linear",
    draws: int = DEFAULT_DRAWS,
    seed: int = DEFAULT_SEED,
) -> dict[str, Propagated]:
    """Each configuration's predicted force over the reference configuration's, with the
    ratio's uncertainty from the correlated inputs (the reference's own ratio is 1 ± 0)."""
    names = [s.name for s in states]
    if reference not in names:
        raise ValueError(f"reference {reference!r} is not among {names}")
    index = names.index(reference)
    results = _run(states, budget or PredictionUncertainties(), method, index, draws, seed)
    return dict(zip(names, results, strict=True))


# --- the measurement side and the comparison ----------------------------------------------

#: Two-sided 95 % quantiles of Student's t by degrees of freedom (GUM table G.2 values).
_T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
        9: 2.262, 10: 2.228, 12: 2.179, 15: 2.131, 20: 2.086, 25: 2.060, 30: 2.042,
        40: 2.021, 60: 2.000, 120: 1.980}  # fmt: skip


def student_t95(dof: float) -> float:
    """t_{0.975}(dof), dof truncated to an integer as GUM G.4.1 asks (1.96 for infinite)."""
    if not dof >= 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {dof!r}")
    if math.isinf(dof):
        return 1.959964
    nu = int(dof)
    if nu in _T95:
        return _T95[nu]
    keys = sorted(_T95)
    if nu > keys[-1]:
        lo_nu, hi_nu, lo_t, hi_t = keys[-1], math.inf, _T95[keys[-1]], 1.959964
    else:
        hi_nu = min(k for k in keys if k > nu)
        lo_nu = max(k for k in keys if k < nu)
        lo_t, hi_t = _T95[lo_nu], _T95[hi_nu]
    # Interpolate linearly in 1/nu, as the tables recommend.
    w = (1 / lo_nu - 1 / nu) / (1 / lo_nu - (0.0 if math.isinf(hi_nu) else 1 / hi_nu))
    return lo_t + w * (hi_t - lo_t)


@dataclass(frozen=True)
class Measured:
    """A measured mean force with its standard uncertainty, budget, degrees of freedom and k."""

    value_n: float
    u_n: float
    k: float
    dof: float
    contributions: dict[str, float] = field(default_factory=dict)

    @property
    def U_n(self) -> float:  # noqa: N802
        """Expanded uncertainty k·u (N)."""
        return self.k * self.u_n


def measurement_uncertainty(
    values_n: ArrayLike,
    display_step_n: float = 0.0,
    accuracy_n: float = 0.0,
    noise_n: float = 0.0,
    k: float | None = COVERAGE_K,
) -> Measured:
    """The mean of repeated scale readings with its uncertainty.

    Repeat scatter s/√n (Type A, n - 1 degrees of freedom); the display step d as a rectangular
    rounding error d/√12, not reduced by averaging (a steady force rounds the same way every
    time); a stated accuracy ±a as rectangular a/√3. ``noise_n`` (a reading's noise, standard)
    stands in for the scatter of a single reading. ``k=None`` takes Student's t at the
    Welch-Satterthwaite degrees of freedom (Type B counted as exact) instead of k = 2.
    """
    values = np.asarray(values_n, dtype=np.float64).ravel()
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise ValueError("no finite readings to take the mean of")
    n = values.size
    contributions: dict[str, float] = {}
    dof_a = math.inf
    if n >= 2:
        contributions["repeatability"] = float(values.std(ddof=1) / math.sqrt(n))
        dof_a = float(n - 1)
    elif noise_n > 0.0:
        contributions["noise"] = noise_n
    if display_step_n > 0.0:
        contributions["display step"] = display_step_n / math.sqrt(12.0)
    if accuracy_n > 0.0:
        contributions["accuracy"] = accuracy_n / math.sqrt(3.0)
    u = math.sqrt(sum(c * c for c in contributions.values()))
    u_a = contributions.get("repeatability", 0.0)
    dof = math.inf if u_a == 0.0 else u**4 / (u_a**4 / dof_a)
    factor = k if k is not None else student_t95(dof)
    ordered = dict(sorted(contributions.items(), key=lambda kv: -kv[1]))
    return Measured(float(values.mean()), u, factor, dof, ordered)


def normalised_error(
    measured: float, expanded_measured: float, predicted: float, expanded_predicted: float
) -> float:
    """E_n = (measured - predicted) / √(U_m² + U_p²), expanded uncertainties (ISO/IEC 17043);
    |E_n| <= 1 is satisfactory. Infinite (signed) when both uncertainties are zero and the
    values differ, 0 when they agree."""
    denom = math.hypot(expanded_measured, expanded_predicted)
    diff = measured - predicted
    if denom == 0.0:
        return 0.0 if diff == 0.0 else math.copysign(math.inf, diff)
    return diff / denom

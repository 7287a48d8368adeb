"""Arm control laws, each a named variant with its own parameters (no rclpy).

Every law computes the joint torque from the state ``(q, q')`` and the desired motion
``(q_d, q_d', q_d'')``, clamps it to the per-joint torque limits and returns an
:class:`ArmLawOutput` with the sliding variable, the error and the saturation flags.

* ``paper``  eqs. (31)-(38) exactly as printed: ``tau = g + R (q_d'' - C e' + eta xi)``,
  ``s = e' + C e``, ``eta_ij = eta+_ij`` if ``xi_j s_i < 0`` and ``eta-_ij = -eta+_ij`` if
  ``xi_j s_i > 0`` (0 when the product is 0).
* ``ntsm``   non-singular terminal sliding mode (Feng, Yu, Man 2002):
  ``s = e + (1/beta) sig(e')^(p/q)``, with the equivalent control and a reaching term, so it
  also converges from rest; optional boundary layer.
* ``linear`` the paper's surface ``s = e' + C e`` with a proper reaching law
  (``-K sat(s/phi) - Ks s`` or super-twisting) and model compensation of ``M xi``.
* ``ctc``    computed-torque PD baseline ``tau = R (q_d'' - Kd e' - Kp e) + M xi + g``.

``ntsm``, ``linear`` and ``ctc`` work on any arm (any :class:`DynamicsModel` of ``n``
joints): each per-joint gain is a list of ``n`` values, or of one that holds for every joint.
``paper`` is the 3-DOF arm's law (its ``eta`` multiplies the six products ``xi`` of three
joint velocities): on another arm it is refused, not approximated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from smc_arm_controller.coupling import BaseMotion
from smc_arm_controller.dynamics import DynamicsModel
from smc_arm_controller.model import ArmModel, xi
from smc_core.functions import clamp, sig, switching
from smc_core.law import Law, make
from smc_core.params import ParamSpec, ParamValues, odd_positive_int

#: eta+ of eq. (37), row-major 3x6.
ETA_PLUS_PAPER: tuple[float, ...] = (
    0.0, 12.0, 0.8, 0.0, 0.0, 0.0,
    0.4, 0.0, 0.0, 0.04, 0.045, 0.02,
    1.5, 0.0, 0.0, 0.88, 0.07, 0.04,
)


@dataclass
class ArmLawOutput:
    """One control step: clamped torque, raw torque, flags and the law's diagnostics."""

    tau: np.ndarray
    tau_raw: np.ndarray
    saturated: np.ndarray
    s: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray


def _joints(name: str, default: float, description: str, lo: float, hi: float) -> ParamSpec:
    """A per-joint gain: ``n`` values, or one for every joint (the default)."""
    return ParamSpec(name, [default], description + "; one value per joint, or one for all",
                     lo=lo, hi=hi, min_length=1)


def is_per_joint(spec: ParamSpec) -> bool:
    """A gain made by :func:`_joints`: a list of one value by default, 1 or ``n`` given."""
    return spec.kind is list and spec.min_length == 1 and spec.length is None \
        and len(spec.default) == 1


def check_gains(groups: dict[str, Any], n: int) -> None:
    """Every law's per-joint gains have 1 or ``n`` values (``groups``: law name -> its
    values), the inactive laws' too: a wrong length is refused when it is set, not when that
    law is switched on. ``ValueError`` naming the first."""
    for name, values in groups.items():
        for spec in LAWS[name].SPECS:
            if is_per_joint(spec):
                per_joint(f"{name}.{spec.name}", values[spec.name], n)


def per_joint(name: str, values: Any, n: int) -> np.ndarray:
    """``values`` (1 or ``n`` numbers) as ``n`` values; ``ValueError`` for another length."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size not in (1, n):
        raise ValueError(f"{name} has {v.size} values for {n} joints (give 1 or {n})")
    return np.broadcast_to(v, (n,)).copy()


class ArmLaw(Law):
    """Base of the arm laws: the model, torque clamping to the actuators' limits, the base's
    coupling as feed-forward for the model-based ones."""

    #: Adds the base's coupling torque (C2) when given the base's motion: the model-based
    #: laws do; the paper's law stays as printed.
    COUPLED: ClassVar[bool] = True

    def __init__(self, model: DynamicsModel, torque_limits: Any,
                 params: ParamValues | None = None, **values: Any):
        """``params``: the law's gains checked already (a node's binder), or ``values`` by
        name (checked here)."""
        self.model = model
        self.n = model.n
        self.torque_limits = per_joint("torque_limits", torque_limits, self.n)
        super().__init__(params, **values)

    def vector(self, name: str, values: Any) -> np.ndarray:
        return per_joint(f"{self.name}.{name}", values, self.n)

    def raw(self, q: np.ndarray, dq: np.ndarray, e: np.ndarray, e_dot: np.ndarray,
            ddq_d: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The law's unclamped torque and sliding variable from the state, the tracking error
        ``e = q - q_d``, ``e' = q' - q_d'`` and the desired acceleration."""
        raise NotImplementedError

    def compute(self, q: np.ndarray, dq: np.ndarray, q_d: np.ndarray, dq_d: np.ndarray,
                ddq_d: np.ndarray, dt: float = 1e-3, base: BaseMotion | None = None
                ) -> ArmLawOutput:
        """The torque for the state and the desired motion. ``base``: the base's motion,
        whose coupling torque (C2) a model-based law adds as feed-forward (:attr:`COUPLED`;
        ``None``: the arm on a fixed base, as the paper designs it)."""
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e, e_dot = q - q_d, dq - dq_d
        coupled = base is not None and self.COUPLED and not base.still
        #: The coupling feed-forward of this step (C2; zeros without one): seen by a law
        #: that bounds its own acceleration to what the actuators have left.
        self.feed_forward = self.model.coupling(q, dq, base) if coupled else np.zeros(self.n)
        tau_raw, s = self.raw(q, dq, e, e_dot, ddq_d, dt)
        if coupled:
            tau_raw = tau_raw + self.feed_forward
        tau, saturated = clamp(tau_raw, self.torque_limits)
        return ArmLawOutput(tau=tau, tau_raw=tau_raw, saturated=saturated, s=s,
                            e=e, e_dot=e_dot)


class PaperLaw(ArmLaw):
    """Eqs. (31)-(38) exactly as printed (the reaching rate vanishes with ``xi``)."""

    name = "paper"
    role = "paper"
    COUPLED = False
    SPECS = (
        _joints("C", 15.0, "diagonal of the surface gain C of s = e' + C e (eq. 33)", 0.0, 1e4),
        ParamSpec("eta_plus", list(ETA_PLUS_PAPER),
                  "eta+ of eq. (37), 3x6 row-major; eta- = -eta+ (eq. 38)",
                  lo=0.0, hi=1e4, length=3 * 6),
    )

    def configure(self, C: list[float], eta_plus: list[float]) -> None:
        if self.n != 3:
            raise ValueError(f"law paper is the 3-DOF arm's (eqs. 31-38: eta multiplies the six "
                             f"velocity products xi of three joints); this arm has {self.n} "
                             "joints: use ntsm, linear or ctc")
        self.C = self.vector("C", C)
        self.eta_plus = np.asarray(eta_plus, dtype=float).reshape(3, 6)

    def gains(self, s: np.ndarray, xi_v: np.ndarray) -> np.ndarray:
        """Switching gains of eq. (34): ``eta_ij = -eta+_ij sgn(xi_j s_i)``."""
        return -self.eta_plus * np.sign(np.outer(s, xi_v))

    def raw(self, q, dq, e, e_dot, ddq_d, dt):
        s = e_dot + self.C * e                                   # (33)
        xi_v = xi(dq)
        eta = self.gains(s, xi_v)                                # (34), (37)-(38)
        # (31): tau = g + R (q_d'' - C e' + eta xi), i.e. the inverse dynamics at q' = 0.
        tau = self.model.inverse_dynamics(q, np.zeros(3), ddq_d - self.C * e_dot + eta @ xi_v)
        return tau, s


def _floats(x: Any, n: int) -> list[float]:
    """``x`` (``n`` values, or one for every joint, as arrays broadcast) as ``n`` floats."""
    x = np.asarray(x, dtype=float)
    return (x if x.shape == (n,) else np.broadcast_to(x, (n,))).tolist()


def _check_pq(values: dict[str, Any]) -> None:
    p, q = values["p"], values["q"]
    if not 1.0 < p / q < 2.0:
        raise ValueError(f"ntsm needs 1 < p/q < 2, got p = {p}, q = {q}")


class NtsmLaw(ArmLaw):
    """Non-singular terminal sliding mode, Feng, Yu & Man (2002), with a reaching term.

    Surface ``s = e + (1/beta) sig(e')^(p/q)``. With
    ``e''* = -beta (q/p) sig(e')^(2 - p/q) - K sw(s) - Ks s`` and
    ``tau = R (q_d'' + e''*) + M xi + g`` the closed loop gives
    ``s' = (p / (q beta)) |e'|^(p/q - 1) (-K sw(s) - Ks s)``: ``s s' <= 0``; ``e' = 0`` with
    ``s != 0`` is not an equilibrium (``e'' = -K sw(s) - Ks s != 0``), so the surface is
    reached in finite time from rest, and on it ``e`` reaches 0 in finite time. No negative
    power of ``e'`` appears (non-singular); ``sig`` keeps every power real.
    """

    name = "ntsm"
    SPECS = (
        _joints("beta", 10.0, "surface gain beta of s = e + (1/beta) sig(e')^(p/q)", 1e-3, 1e4),
        ParamSpec("p", 5, "numerator of the exponent p/q (odd, 1 < p/q < 2)", lo=1, hi=99,
                  check=odd_positive_int("p")),
        ParamSpec("q", 3, "denominator of the exponent p/q (odd)", lo=1, hi=99,
                  check=odd_positive_int("q")),
        _joints("K", 60.0, "switching (reaching) gain K [rad/s^2]", 0.0, 1e5),
        _joints("Ks", 20.0, "proportional reaching gain Ks [rad/s^2 per rad of s]", 0.0, 1e5),
        ParamSpec("phi", 0.01, "boundary-layer width of sat(s/phi); 0 = pure sgn(s)",
                  lo=0.0, hi=10.0),
        ParamSpec("bounded", True, "keep each joint's reaching acceleration e''* within what "
                  "its torque limit leaves after the model's torque for the reference (and "
                  "the base's coupling): a weak joint then follows the sliding mode at the "
                  "acceleration it can make, not bang-bang between its limits (false: the "
                  "law as published, its torque clamped afterwards)"),
    )

    #: The share of each torque limit the bounded reaching acceleration may use.
    AUTHORITY = 0.95

    def configure(self, beta, p, q, K, Ks, phi, bounded) -> None:
        _check_pq({"p": p, "q": q})
        self.bounded = bool(bounded)
        self.beta = self.vector("beta", beta)
        self.pq = p / q
        self.K = self.vector("K", K)
        self.Ks = self.vector("Ks", Ks)
        self.phi = float(phi)
        #: Per joint: beta, -beta / (p/q), K, Ks as floats (the float path's constants).
        self._gains = (self.beta.tolist(), (-self.beta / self.pq).tolist(), self.K.tolist(),
                       self.Ks.tolist())

    def reaching(self, e: np.ndarray, e_dot: np.ndarray) -> tuple[list[float], list[float]]:
        """The surface ``s = e + sig(e')^(p/q) / beta`` and the reaching acceleration
        ``e''* = -beta/(p/q) sig(e')^(2 - p/q) - K sw(s) - Ks s`` (the class docstring).

        The two signed powers on arrays (numpy's power: a float power, the C library's,
        differs from it in the last bit on CPUs where numpy vectorises it), the rest joint
        by joint in plain floats, in the order of operations of the formulas on arrays: their
        bits on any CPU (a test holds them to it), at a fraction of the cost of a dozen numpy
        calls on a few values (this runs at every control step)."""
        pq, phi = self.pq, self.phi
        d = np.array(_floats(e_dot, self.n))
        s, dde = [], []
        for ei, a, b, beta, gain, K, Ks in zip(_floats(e, self.n), sig(d, pq).tolist(),
                                               sig(d, 2.0 - pq).tolist(), *self._gains,
                                               strict=True):
            si = ei + a / beta
            s.append(si)
            dde.append(gain * b - K * switching(si, phi) - Ks * si)
        return s, dde

    def raw(self, q, dq, e, e_dot, ddq_d, dt):
        s, dde = self.reaching(e, e_dot)
        m = self.model
        tau = m.inverse_dynamics(q, dq, np.array([a + d for a, d in zip(
            _floats(ddq_d, self.n), dde, strict=True)]))
        limit = (self.AUTHORITY * self.torque_limits).tolist()
        ff = getattr(self, "feed_forward", None)
        ff = [0.0] * self.n if ff is None else ff.tolist()
        if not self.bounded or all(abs(t + f) <= lim for t, f, lim in zip(
                tau.tolist(), ff, limit, strict=True)):
            return tau, np.array(s)   # within the actuators (the common case): as published
        s, dde = np.array(s), np.array(dde)
        ddq_d = np.array(_floats(ddq_d, self.n))
        limit, ff = np.array(limit), np.array(ff)
        # (N1) tau0 = R q_d'' + C q' + g (+ the coupling added by compute): what the
        # reference needs; each joint's e''* within (+-a L - tau0 - ff) / R_ii, a side
        # already past its limit held at zero (the law may only ease that joint)
        tau0 = m.inverse_dynamics(q, dq, ddq_d)
        R = m.R(q)
        diag = np.diag(R)
        rest = tau0 + ff
        lo = np.minimum((-limit - rest) / diag, 0.0)
        hi = np.maximum((limit - rest) / diag, 0.0)
        dde = np.clip(dde, lo, hi)
        return tau0 + R @ dde, s


class LinearLaw(ArmLaw):
    """The paper's surface ``s = e' + C e`` with a reaching law that does not vanish at rest.

    ``reaching = "sat"``: ``e''* = -C e' - K sat(s/phi) - Ks s`` (``s' = -K sat - Ks s``).
    ``reaching = "super_twisting"``: ``e''* = -C e' - k1 sig(s)^(1/2) + w``,
    ``w' = -k2 sgn(s)`` (second-order sliding, continuous command).
    """

    name = "linear"
    SPECS = (
        _joints("C", 15.0, "diagonal of the surface gain C of s = e' + C e", 0.0, 1e4),
        ParamSpec("reaching", "super_twisting", "reaching law",
                  choices=("sat", "super_twisting")),
        _joints("K", 60.0, "switching gain K of -K sat(s/phi) [rad/s^2]", 0.0, 1e5),
        _joints("Ks", 20.0, "proportional reaching gain Ks [1/s]", 0.0, 1e5),
        ParamSpec("phi", 0.05, "boundary-layer width of sat(s/phi); 0 = pure sgn(s)",
                  lo=0.0, hi=10.0),
        _joints("k1", 30.0, "super-twisting gain k1 of -k1 sig(s)^(1/2)", 0.0, 1e5),
        _joints("k2", 200.0, "super-twisting gain k2 of w' = -k2 sgn(s)", 0.0, 1e5),
    )

    def configure(self, C, reaching, K, Ks, phi, k1, k2) -> None:
        self.C = self.vector("C", C)
        self.reaching = reaching
        self.K = self.vector("K", K)
        self.Ks = self.vector("Ks", Ks)
        self.phi = float(phi)
        self.k1 = self.vector("k1", k1)
        self.k2 = self.vector("k2", k2)
        self.w = np.zeros(self.n)

    def reset(self) -> None:
        self.w = np.zeros(self.n)

    def continue_from(self, old: ArmLaw) -> None:
        if (isinstance(old, LinearLaw) and old.reaching == self.reaching == "super_twisting"
                and old.n == self.n):
            self.w = old.w.copy()

    def raw(self, q, dq, e, e_dot, ddq_d, dt):
        s = e_dot + self.C * e
        if self.reaching == "super_twisting":
            v = -self.k1 * sig(s, 0.5) + self.w
            self.w = self.w - self.k2 * np.sign(s) * dt
        else:
            v = -self.K * switching(s, self.phi) - self.Ks * s
        m = self.model
        tau = m.inverse_dynamics(q, dq, ddq_d - self.C * e_dot + v)
        return tau, s


class CtcLaw(ArmLaw):
    """Computed-torque PD baseline; ``s`` reported as ``e' + (Kp/Kd) e`` for comparison."""

    name = "ctc"
    role = "baseline"
    SPECS = (
        _joints("kp", 400.0, "proportional gain Kp [1/s^2]", 0.0, 1e6),
        _joints("kd", 40.0, "derivative gain Kd [1/s]", 1e-6, 1e4),
    )

    def configure(self, kp, kd) -> None:
        self.kp = self.vector("kp", kp)
        self.kd = self.vector("kd", kd)

    def raw(self, q, dq, e, e_dot, ddq_d, dt):
        m = self.model
        tau = m.inverse_dynamics(q, dq, ddq_d - self.kd * e_dot - self.kp * e)
        return tau, e_dot + self.kp / self.kd * e


LAWS: dict[str, type[ArmLaw]] = {c.name: c for c in (PaperLaw, NtsmLaw, LinearLaw, CtcLaw)}

#: Default per-joint torque limits [N m].
DEFAULT_TORQUE_LIMITS = (200.0, 200.0, 100.0)


def make_law(name: str, model: DynamicsModel | None = None,
             torque_limits: Any = DEFAULT_TORQUE_LIMITS, **params: Any) -> ArmLaw:
    """Build the law ``name`` with its parameters: checked values (``params=``, a
    :class:`ParamValues`) or by name (checked; raises ValueError)."""
    return make(LAWS, "arm", name, model or ArmModel(), torque_limits, **params)

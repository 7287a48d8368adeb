"""Platform control laws, each a named variant with its own parameters (no rclpy).

Inputs are the Kanayama error ``(xe, ye, the)`` of eq. (9) and the reference's feed-forward
``(v_r, omega_r, v_r')``; every function broadcasts over numpy arrays. Every law saturates
``v`` and ``omega`` (and optionally their rates) to the platform limits and reports it.

* ``paper``    eqs. (10)-(12): ``s = the``, ``v = v_r cos the + k1 xe + (ye/xe) v_r sin the``,
  ``omega = omega_r + k2 sgn(s)``. Undefined at ``xe = 0``: there the ``ye/xe`` term is left
  out, the step is flagged singular, and the command stays finite and within the limits.
* ``smc``      singularity-free SMC on the coupled surfaces ``s1 = xe``,
  ``s2 = the + atan(ky v_r ye)``, with boundary layers (or pure ``sgn`` with ``phi = 0``).
* ``kanayama`` Kanayama et al. (1990): ``v = v_r cos the + Kx xe``,
  ``omega = omega_r + v_r (Ky ye + Kth sin the)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from smc_core.functions import atan, clamp, cos, rate_limit, sgn, sin, switching
from smc_core.law import Law, make
from smc_core.params import ParamGroup, ParamSpec, ParamValues


@dataclass
class PlatformLawOutput:
    """One control step (arrays broadcast like the inputs)."""

    v: np.ndarray
    omega: np.ndarray
    v_raw: np.ndarray
    omega_raw: np.ndarray
    sat_v: np.ndarray
    sat_omega: np.ndarray
    s: tuple[np.ndarray, ...]
    singular: np.ndarray


#: Limits shared by every law (saturation happens in one place, PlatformLaw.compute).
#: The defaults fit the simulated paper robot (``PlatformBody`` in ``scripts/gen_urdf.py``):
#: with the arm's high centre of mass it tips above about 5 m/s^2 of lateral acceleration and
#: its wheels slip above about 2 m/s^2, so ``|v| <= 1.5 m/s``, ``|omega| <= 3 rad/s`` and
#: ``|v omega| <= 3 m/s^2`` keep it upright and gripping (the paper's k2 = 8 saturates at
#: 3 rad/s). A real robot's own bounds go here.
LIMIT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("v_max", 1.5, "|v| limit [m/s]", lo=0.0, hi=100.0),
    ParamSpec("omega_max", 3.0, "|omega| limit [rad/s] (the paper's k2 = 8 saturates here)",
              lo=0.0, hi=1000.0),
    ParamSpec("a_max", 0.0, "|dv/dt| limit [m/s^2]; 0 disables", lo=0.0, hi=1e4),
    ParamSpec("alpha_max", 0.0, "|domega/dt| limit [rad/s^2]; 0 disables", lo=0.0, hi=1e5),
    ParamSpec("lat_accel_max", 3.0, "|v omega| (centripetal acceleration) limit [m/s^2], "
              "enforced by reducing |omega|; 0 disables", lo=0.0, hi=1e3),
)


#: The limits as declared on the node (``limits.v_max``...).
LIMITS = ParamGroup("limits", LIMIT_SPECS)


def _no_flags(like):
    return False if isinstance(like, float) else np.zeros(np.shape(like), dtype=bool)


class PlatformLaw(Law):
    """Base of the platform laws: saturation and rate limits (:data:`LIMIT_SPECS`)."""

    SLIDING_NAMES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, limits: ParamValues | dict[str, float] | None = None,
                 params: ParamValues | None = None, **values: Any):
        """``limits`` and ``params`` checked already (:class:`ParamValues`, from a node's
        binder) or by name (checked here)."""
        self.limits = (limits if isinstance(limits, ParamValues)
                       else LIMITS.validated(limits or {}))
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        super().__init__(params, **values)

    def reset(self) -> None:
        self._prev = None

    def continue_from(self, old: PlatformLaw) -> None:
        """Take over ``old``'s last command, so a runtime parameter change (gains, limits or
        another law) is rate-limited against what was being sent: no jump beyond
        ``a_max``/``alpha_max`` at the switch."""
        self._prev = old._prev

    def sent(self, v: float, omega: float) -> None:
        """The command actually sent (limited further by the node): the rate limits go on
        from it."""
        self._prev = (v, omega)

    def raw(self, xe, ye, the, v_r, omega_r, v_r_dot):
        """``(v, omega, sliding variables, singular flags)`` before the limits."""
        raise NotImplementedError

    def compute(self, xe, ye, the, v_r, omega_r, v_r_dot=0.0, dt: float = 0.0
                ) -> PlatformLawOutput:
        scalar = (isinstance(xe, float) and isinstance(ye, float) and isinstance(the, float)
                  and isinstance(v_r, float) and isinstance(omega_r, float)
                  and isinstance(v_r_dot, float))
        if scalar:   # one robot (the node): plain floats all the way
            xe, ye, the = float(xe), float(ye), float(the)
            v_r, omega_r, v_r_dot = float(v_r), float(omega_r), float(v_r_dot)
        else:        # a batch (offline simulator, study)
            xe, ye, the = (np.asarray(a, dtype=float) for a in (xe, ye, the))
        v_raw, w_raw, s, singular = self.raw(xe, ye, the, v_r, omega_r, v_r_dot)
        v, sat_v = clamp(v_raw, self.limits["v_max"])
        w_limit = float(self.limits["omega_max"])
        lat = self.limits["lat_accel_max"]
        if lat > 0.0:
            w_limit = (min(w_limit, lat / max(abs(v), 1e-9)) if scalar
                       else np.minimum(w_limit, lat / np.maximum(np.abs(v), 1e-9)))
        w, sat_w = clamp(w_raw, w_limit)
        if self._prev is not None and dt > 0.0:
            if self.limits["a_max"] > 0.0:
                v, lim_v = rate_limit(v, self._prev[0], self.limits["a_max"] * dt)
                sat_v = sat_v | lim_v
            if self.limits["alpha_max"] > 0.0:
                w, lim_w = rate_limit(w, self._prev[1], self.limits["alpha_max"] * dt)
                sat_w = sat_w | lim_w
            # v_max/omega_max stay hard limits: a limit lowered at runtime holds at once.
            v, _ = clamp(v, self.limits["v_max"])
            w, _ = clamp(w, w_limit)
        self._prev = (v, w)
        return PlatformLawOutput(v=v, omega=w, v_raw=v_raw, omega_raw=w_raw, sat_v=sat_v,
                                 sat_omega=sat_w, s=s, singular=singular)


class PaperLaw(PlatformLaw):
    """Eqs. (10)-(12) exactly, with ``sgn``; flagged and finite where ``xe = 0``."""

    name = "paper"
    role = "paper"
    SPECS = (
        ParamSpec("k1", 8.0, "gain k1 > 0 of k1 xe in v (eq. 12)", lo=1e-9, hi=1e4),
        ParamSpec("k2", 8.0, "switching gain k2 > 0 of omega (eqs. 11-12)", lo=1e-9, hi=1e4),
        ParamSpec("xe_eps", 1e-9, "|xe| below which ye/xe is undefined (term left out, "
                  "step flagged singular) [m]", lo=0.0, hi=1.0),
    )
    SLIDING_NAMES = ("s",)

    def raw(self, xe, ye, the, v_r, omega_r, v_r_dot):
        s = the                                                            # (10)
        singular = abs(xe) <= self.xe_eps
        if isinstance(xe, float):
            ratio = 0.0 if singular else ye / xe
        else:
            ratio = np.divide(ye, xe, out=np.zeros(np.broadcast(xe, ye).shape),
                              where=~singular)
        v = v_r * cos(the) + self.k1 * xe + ratio * v_r * sin(the)         # (12)
        omega = omega_r + self.k2 * sgn(s)                                 # (11)-(12)
        return v, omega, (s,), singular


class SmcLaw(PlatformLaw):
    """Singularity-free sliding mode on ``s1 = xe``, ``s2 = the + atan(ky v_r ye)``.

    With ``alpha = atan(ky v_r ye)``, ``a = d alpha/d ye``, ``b = d alpha/d v_r``::

        omega = omega_r + a v_r sin(the) + b v_r' + Q2 s2 + P2 sw(s2 / phi2)
        v     = ye omega + v_r cos(the) + Q1 s1 + P1 sw(s1 / phi1)

    gives ``s1' = -Q1 s1 - P1 sw(s1)`` exactly and ``s2' = -Q2 s2 - P2 sw(s2) - a xe omega``.
    The one coupling term left, ``a xe omega``, is bounded (``|a| <= ky |v_r|``, ``omega``
    saturated) and vanishes exponentially with ``s1 = xe``; the law never divides (the exact
    decoupling ``omega (1 + a xe) = ...`` would be singular at ``xe = -1/a``). On ``s = 0``:
    ``the = -atan(ky v_r ye)`` so ``ye' = -v_r sin(atan(ky v_r ye))``, which drives ``ye`` to 0
    for any ``v_r != 0``, straight lines (``omega_r = 0``) included.
    """

    name = "smc"
    SPECS = (
        ParamSpec("ky", 2.0, "lateral-error weight of s2 = the + atan(ky v_r ye) [1/m]",
                  lo=1e-6, hi=1e3),
        ParamSpec("Q1", 1.0, "proportional rate of s1 = xe [1/s]", lo=0.0, hi=1e4),
        ParamSpec("P1", 0.5, "switching gain of s1 [m/s]", lo=0.0, hi=1e3),
        ParamSpec("phi1", 0.05, "boundary layer of s1 [m]; 0 = pure sgn", lo=0.0, hi=10.0),
        ParamSpec("Q2", 2.0, "proportional rate of s2 [1/s]", lo=0.0, hi=1e4),
        ParamSpec("P2", 0.5, "switching gain of s2 [rad/s]", lo=0.0, hi=1e3),
        ParamSpec("phi2", 0.05, "boundary layer of s2 [rad]; 0 = pure sgn", lo=0.0, hi=10.0),
    )
    SLIDING_NAMES = ("s1", "s2")

    def raw(self, xe, ye, the, v_r, omega_r, v_r_dot):
        u = self.ky * v_r * ye
        den = 1.0 + u * u
        a = self.ky * v_r / den          # d alpha / d ye
        b = self.ky * ye / den           # d alpha / d v_r
        s1 = xe
        s2 = the + atan(u)
        omega = (omega_r + a * v_r * sin(the) + b * v_r_dot
                 + self.Q2 * s2 + self.P2 * switching(s2, self.phi2))
        # v uses the omega actually sent, so s1' = -Q1 s1 - P1 sw(s1) holds after saturation.
        w_sent, _ = clamp(omega, self.limits["omega_max"])
        v = ye * w_sent + v_r * cos(the) + self.Q1 * s1 + self.P1 * switching(s1, self.phi1)
        return v, omega, (s1, s2), _no_flags(s1)


class KanayamaLaw(PlatformLaw):
    """Kanayama, Kimura, Miyazaki, Noguchi (1990), the baseline most users know."""

    name = "kanayama"
    role = "baseline"
    SPECS = (
        ParamSpec("Kx", 2.0, "longitudinal gain [1/s]", lo=0.0, hi=1e4),
        ParamSpec("Ky", 4.0, "lateral gain [1/m^2]", lo=0.0, hi=1e4),
        ParamSpec("Kth", 4.0, "heading gain [1/m]", lo=0.0, hi=1e4),
    )

    def raw(self, xe, ye, the, v_r, omega_r, v_r_dot):
        v = v_r * cos(the) + self.Kx * xe
        omega = omega_r + v_r * (self.Ky * ye + self.Kth * sin(the))
        return v, omega, (), _no_flags(v)


LAWS: dict[str, type[PlatformLaw]] = {c.name: c for c in (PaperLaw, SmcLaw, KanayamaLaw)}


def make_law(name: str, limits: ParamValues | dict[str, float] | None = None,
             **params: Any) -> PlatformLaw:
    """Build the law ``name`` with ``limits`` and its parameters: checked values
    (``params=``, a :class:`ParamValues`) or by name (checked; raises ValueError)."""
    return make(LAWS, "platform", name, limits, **params)

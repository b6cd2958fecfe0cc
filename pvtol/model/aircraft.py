"""A physical PVTOL aircraft in SI units, and the exact map to the normalized model of eq. (1).

The aircraft (python-control's ``examples/pvtol.py``, the ducted fan of Åström & Murray's
*Feedback Systems*): mass m [kg], moment of inertia J [kg m²] about the roll axis, a thrust F2 [N]
along the body axis through the centre of mass, a lateral force F1 [N] across it, applied at the
distance r [m] from the centre of mass (J θ̈ = r F1), gravity g [m/s²] and linear drag c [N s/m]:

    m Ẍ = F1 cos θ − F2 sin θ − c Ẋ
    m Ÿ = F1 sin θ + F2 cos θ − m g − c Ẏ
    J θ̈ = r F1

(capitals: positions in metres, dots: derivatives in seconds). Choose a length unit L [m] and the
time unit T = √(L/g) [s]; write X = L x, Y = L y, t_SI = T t, so that Ẍ = (L/T²) x'' with ' the
derivative in normalized time. With the rolling moment per inertia in normalized time,
u2 = θ'' = T² θ̈, the lateral force is F1 = J θ̈ / r = J u2 / (r T²), and dividing the first line
by m L/T² gives

    x'' = −(T² F2 / (m L)) sin θ + (J / (m r L)) cos θ · u2 − (c T / m) x'

and the same for y with −1 for gravity (g T²/L = 1). So the normalized model is eq. (1) with

    u1 = F2 / (m g)          (thrust, in units of the weight)
    u2 = T² θ̈ = T² r F1 / J  (rolling moment per inertia, in 1/T²)
    ε  = J / (m r L)         (the paper's coupling)
    drag = c T / m           (ẍ gets −drag·ẋ, ÿ gets −drag·ẏ)
    gravity = 1

and the states scale as (x, y) = (X, Y)/L, θ unchanged, (ẋ, ẏ) = (Ẋ, Ẏ)·T/L, θ̇ = θ̇_SI·T.

In SI the inputs are given here as (thrust F2 [N], rolling moment τ = r F1 [N m]), in the order of
(u1, u2); `Aircraft.forces` gives python-control's (F1, F2) [N] instead. A limit on the
lateral force |F1| <= ρ F2 (python-control clips with ρ = 0.1) is |u2| <= (ρ/ε) u1:
`Aircraft.u2_per_u1`.

r = inf is allowed: the rolling moment is a pure couple (a quadrotor's differential thrust), there
is no lateral force, and ε = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .._validate import PvtolInputError, _float, _show, finite_array, finite_float, label, number_text
from .params import N_INPUTS, N_STATES, Params

#: the keys of an aircraft spec ("m=4,J=0.0475,r=0.25"): spec key -> field
SPEC_KEYS = {"m": "m", "J": "J", "r": "r", "g": "g", "c": "c", "L": "length_unit"}
#: SI units of the states (x, y, θ, ẋ, ẏ, θ̇) and of the inputs (thrust, rolling moment)
STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")
INPUT_UNITS = ("N", "N m")


@dataclass(frozen=True)
class Aircraft:
    """A PVTOL aircraft in SI units (see the module's docstring for the map and its derivation).

    Parameters
    ----------
    m : float
        The mass [kg] (> 0).
    J : float
        The moment of inertia about the roll axis [kg m²] (> 0).
    r : float
        The distance from the centre of mass at which the lateral force F1 acts [m] (> 0; inf: the
        moment is a pure couple, no lateral force, ε = 0).
    g : float
        The gravity [m/s²] (> 0; default 9.81).
    c : float
        The linear drag [N s/m] (>= 0; default 0).
    length_unit : float
        L, the metres per normalized length unit (> 0; default 1 m, so positions read in metres;
        `with_eps` chooses L for a given ε instead).
    name : str
        A label (presets set it); not part of equality.

    Raises
    ------
    PvtolInputError
        For a mass, inertia, arm, gravity, drag or length unit that is not a finite positive number
        (r may be inf; c >= 0).
    """

    m: float
    J: float
    r: float
    g: float = 9.81
    c: float = 0.0
    length_unit: float = 1.0
    name: str = field(default="", compare=False)

    def __post_init__(self):
        for key, what in (
            ("m", "mass [kg]"),
            ("J", "moment of inertia [kg m^2]"),
            ("g", "gravity [m/s^2]"),
            ("length_unit", "length unit [m]"),
        ):
            object.__setattr__(self, key, _positive(key, getattr(self, key), what))
        r = _float("r", self.r)  # a number; +inf allowed
        if not r > 0:  # NaN too
            raise PvtolInputError(
                f"{label('r')} (the lever arm of the lateral force [m]) must be > 0 (inf: a pure "
                f"couple, no lateral force), got {r}"
            )
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "c", finite_float("c", self.c, nonnegative=True))
        if not isinstance(self.name, str):
            raise PvtolInputError(f"name must be a string, got {_show(self.name)}")
        try:  # every scale of the map must be a positive finite number (eps and drag may be 0)
            scales = [*self.state_scale, *self.input_scale, self.time_unit]
            usable = all(0 < v < math.inf for v in scales) and math.isfinite(self.eps) and math.isfinite(self.drag)
        except (ZeroDivisionError, OverflowError):  # a product that underflowed to 0, or overflowed
            usable = False
        if not usable:
            raise PvtolInputError(
                f"aircraft {self._describe()} gives a normalized model beyond the float range "
                "(a scale of the map is 0 or infinite); use the figures of a real vehicle"
            )

    # -- the scales
    @property
    def time_unit(self) -> float:
        """T = √(L/g): seconds per normalized time unit."""
        return math.sqrt(self.length_unit / self.g)

    @property
    def velocity_unit(self) -> float:
        """L/T [m/s] per normalized velocity unit."""
        return self.length_unit / self.time_unit

    @property
    def eps(self) -> float:
        """ε = J / (m r L), the coupling of eq. (1) (0 for r = inf)."""
        return self.J / (self.m * self.r * self.length_unit)

    @property
    def drag(self) -> float:
        """The normalized drag c T / m."""
        return self.c * self.time_unit / self.m

    @property
    def weight(self) -> float:
        """m g [N]: the thrust F2 of u1 = 1 (hover)."""
        return self.m * self.g

    @property
    def moment_unit(self) -> float:
        """J / T² [N m]: the rolling moment of u2 = 1."""
        return self.J / self.time_unit**2

    def params(self) -> Params:
        """The normalized plant: Params(eps, gravity=1, drag)."""
        return Params(eps=self.eps, gravity=1.0, drag=self.drag)

    def plant_kwargs(self) -> dict:
        """eps, gravity and drag for ``pvtol.simulate(x0, t_final, **aircraft.plant_kwargs())``."""
        return {"eps": self.eps, "gravity": 1.0, "drag": self.drag}

    def with_length_unit(self, length_unit: float) -> Aircraft:
        """The same aircraft with another length unit L [m].

        Parameters
        ----------
        length_unit : float
            L, the metres per normalized length unit (> 0).

        Returns
        -------
        Aircraft
            The aircraft with that length unit.

        Raises
        ------
        PvtolInputError
            For a length unit that is not a finite positive number.
        """
        return replace(self, length_unit=length_unit)

    def with_eps(self, eps: float) -> Aircraft:
        """The same aircraft with the length unit L = J / (m r ε) that makes its ε equal to eps.

        Parameters
        ----------
        eps : float
            The coupling ε wanted (> 0).

        Returns
        -------
        Aircraft
            The aircraft with that length unit.

        Raises
        ------
        PvtolInputError
            For an eps that is not a finite positive number, or an aircraft without lateral force
            (r = inf: its ε is 0 at every length unit).
        """
        eps = finite_float("eps", eps, positive=True)
        if self.r == math.inf:
            raise PvtolInputError(
                f"{label('eps')}: this aircraft has no lateral force (r = inf), so its eps is 0 at every length unit"
            )
        return replace(self, length_unit=self.J / (self.m * self.r * eps))

    def u2_per_u1(self, lateral_per_thrust: float) -> float:
        """k of the simulator's limit |u2| <= k·u1 (``simulate(..., u2_per_u1=k)``) for a limit on the lateral force.

        The limit |F1| <= ρ·F2 of the lateral force by the thrust reads

            |J u2 / (r T²)| <= ρ m g u1  ⇔  |u2| <= ρ (m g r T² / J) u1 = (ρ / ε) u1.

        Parameters
        ----------
        lateral_per_thrust : float
            ρ (>= 0; python-control's ducted fan: 0.1).

        Returns
        -------
        float
            k = ρ / ε.

        Raises
        ------
        PvtolInputError
            For a ρ that is not a finite number >= 0, or an aircraft without lateral force (r = inf:
            bound its rolling moment with u_max instead).
        """
        rho = finite_float("lateral_per_thrust", lateral_per_thrust, nonnegative=True)
        if self.r == math.inf:
            raise PvtolInputError(
                f"{label('lateral_per_thrust')}: this aircraft has no lateral force (r = inf); "
                f"bound its rolling moment with {label('u_max')} instead"
            )
        return rho * self.m * self.g * self.r * self.time_unit**2 / self.J

    # -- conversions, both ways (arrays of any leading shape; the last axis as named)
    def time_to_si(self, t):
        """Normalized times to seconds.

        Parameters
        ----------
        t : array_like
            Normalized times.

        Returns
        -------
        ndarray
            The times in seconds.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("t", t, None) * self.time_unit

    def time_from_si(self, t_si):
        """Seconds to normalized times.

        Parameters
        ----------
        t_si : array_like
            Times in seconds.

        Returns
        -------
        ndarray
            The normalized times.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("t_si", t_si, None) / self.time_unit

    @property
    def state_scale(self) -> np.ndarray:
        """SI per normalized unit of each state: (L, L, 1, L/T, L/T, 1/T) [m, m, rad, m/s, m/s, rad/s]."""
        v = self.velocity_unit
        return np.array([self.length_unit, self.length_unit, 1.0, v, v, 1.0 / self.time_unit])

    @property
    def input_scale(self) -> np.ndarray:
        """SI per normalized unit of each input: (m g [N] thrust, J/T² [N m] rolling moment)."""
        return np.array([self.weight, self.moment_unit])

    def state_to_si(self, state) -> np.ndarray:
        """Normalized states (x, y, θ, ẋ, ẏ, θ̇) to SI [m, m, rad, m/s, m/s, rad/s].

        Parameters
        ----------
        state : array_like
            States of shape (..., 6).

        Returns
        -------
        ndarray
            The states in SI, of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("state", state, N_STATES) * self.state_scale

    def state_from_si(self, state_si) -> np.ndarray:
        """SI states (X [m], Y [m], θ [rad], Ẋ [m/s], Ẏ [m/s], θ̇ [rad/s]) to normalized ones.

        Parameters
        ----------
        state_si : array_like
            States of shape (..., 6).

        Returns
        -------
        ndarray
            The normalized states (e.g. the x0 of ``pvtol.simulate``), of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("state_si", state_si, N_STATES) / self.state_scale

    def inputs_to_si(self, u) -> np.ndarray:
        """Normalized inputs (u1, u2) to (thrust F2 [N], rolling moment τ = r F1 = J θ̈ [N m]).

        Parameters
        ----------
        u : array_like
            Inputs of shape (..., 2).

        Returns
        -------
        ndarray
            The inputs in SI, of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("u", u, N_INPUTS) * self.input_scale

    def inputs_from_si(self, u_si) -> np.ndarray:
        """SI inputs (thrust F2 [N], rolling moment [N m]) to normalized (u1, u2).

        Parameters
        ----------
        u_si : array_like
            Inputs of shape (..., 2).

        Returns
        -------
        ndarray
            The normalized inputs, of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        return _array("u_si", u_si, N_INPUTS) / self.input_scale

    def forces(self, u) -> np.ndarray:
        """Normalized inputs (u1, u2) to python-control's inputs (F1 lateral [N], F2 thrust [N]).

        Parameters
        ----------
        u : array_like
            Inputs of shape (..., 2).

        Returns
        -------
        ndarray
            (F1, F2), of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite or a last axis of the wrong length.
        """
        u = _array("u", u, N_INPUTS)
        return np.stack([u[..., 1] * (self.moment_unit / self.r), u[..., 0] * self.weight], axis=-1)

    def inputs_from_forces(self, forces) -> np.ndarray:
        """python-control's inputs (F1 lateral [N], F2 thrust [N]) to normalized (u1, u2).

        Parameters
        ----------
        forces : array_like
            (F1, F2) of shape (..., 2).

        Returns
        -------
        ndarray
            (u1, u2), of the same shape.

        Raises
        ------
        PvtolInputError
            For values that are not finite, a last axis of the wrong length, or an F1 other than 0 for an
            aircraft without lateral force (r = inf).
        """
        f = _array("forces", forces, N_INPUTS)
        if self.r == math.inf and np.any(f[..., 0] != 0):
            raise PvtolInputError(
                "forces: this aircraft has no lateral force (r = inf), so F1 must be 0; give the "
                "rolling moment to inputs_from_si instead"
            )
        moment = np.zeros_like(f[..., 0]) if self.r == math.inf else f[..., 0] * self.r
        return np.stack([f[..., 1] / self.weight, moment / self.moment_unit], axis=-1)

    # -- records
    def to_dict(self) -> dict:
        """The SI figures (JSON-ready: r = inf is written as the string "inf")."""
        return {
            "name": self.name,
            "m": self.m,
            "J": self.J,
            "r": self.r if math.isfinite(self.r) else "inf",
            "g": self.g,
            "c": self.c,
            "length_unit": self.length_unit,
        }

    @classmethod
    def from_dict(cls, d) -> Aircraft:
        """The inverse of `to_dict` (validated).

        Parameters
        ----------
        d : dict
            The keys m, J, r (r may be "inf") and optionally g, c, length_unit, name.

        Returns
        -------
        Aircraft
            The aircraft.

        Raises
        ------
        PvtolInputError
            For a d that is not such a dict, or an invalid value.
        """
        if not isinstance(d, dict):
            raise PvtolInputError(f"aircraft must be a dict of m, J, r, g, c, length_unit; got {_show(d)}")
        unknown = sorted(set(map(str, d)) - {"name", "m", "J", "r", "g", "c", "length_unit"})
        if unknown or not {"m", "J", "r"} <= set(d):
            raise PvtolInputError(f"aircraft must have keys m, J, r (and g, c, length_unit, name); got {_show(d)}")
        d = dict(d)
        if isinstance(d["r"], str) and d["r"] == "inf":
            d["r"] = math.inf
        return cls(**d)

    @classmethod
    def from_spec(cls, spec: str) -> Aircraft:
        """The aircraft of a spec: a preset name, or ``"m=4,J=0.0475,r=0.25[,g=9.81][,c=0.05][,L=1]"``.

        Parameters
        ----------
        spec : str
            A preset name or KEY=VALUE pairs in SI units (L: the length unit).

        Returns
        -------
        Aircraft
            The aircraft.

        Raises
        ------
        PvtolInputError
            For an unknown preset, a malformed spec or an invalid value.
        """
        if not isinstance(spec, str):
            raise PvtolInputError(f"aircraft spec must be a string, got {_show(spec)}")
        text = spec.strip()
        if text in PRESETS:
            return cls.preset(text)
        if "=" not in text:
            raise PvtolInputError(
                f"unknown aircraft {_show(spec)}: give a preset ({', '.join(PRESETS)}) or "
                "m=KG,J=KG_M2,r=M[,g=M_S2][,c=N_S_M][,L=M]"
            )
        values = {}
        for part in text.split(","):
            key, sep, value = (s.strip() for s in part.partition("="))
            if not sep or not key:
                raise PvtolInputError(
                    f"aircraft spec {_show(spec)}: {_show(part.strip())} is not KEY=VALUE; "
                    "write e.g. m=4,J=0.0475,r=0.25"
                )
            if key not in SPEC_KEYS:
                raise PvtolInputError(
                    f"aircraft spec: unknown key {_show(key)}; valid: {', '.join(SPEC_KEYS)} "
                    "(m [kg], J [kg m^2], r [m], g [m/s^2], c [N s/m], L [m])"
                )
            if key in values:
                raise PvtolInputError(f"aircraft spec: {key} given twice; give it once")
            try:  # as every number typed on the command line (pi/3 too); inf and nan for the checks below
                special = value.strip().lower().lstrip("+-") in ("inf", "infinity", "nan")
                values[key] = float(value) if special else number_text(value)
            except ValueError:
                raise PvtolInputError(
                    f"aircraft spec: {key} = {_show(value)} is not a number "
                    "(a decimal number, a multiple of pi such as pi/2, or inf)"
                ) from None
        missing = [k for k in ("m", "J", "r") if k not in values]
        if missing:
            raise PvtolInputError(
                f"aircraft spec {_show(spec)} lacks {', '.join(missing)}; m, J and r are needed "
                "(e.g. m=4,J=0.0475,r=0.25)"
            )
        return cls(**{SPEC_KEYS[k]: v for k, v in values.items()})

    @classmethod
    def preset(cls, name: str) -> Aircraft:
        """A named aircraft (see `aircraft_presets`).

        Parameters
        ----------
        name : str
            The preset's name.

        Returns
        -------
        Aircraft
            The aircraft (at L = 1 m).

        Raises
        ------
        PvtolInputError
            For an unknown name (listing the valid ones).
        """
        if not isinstance(name, str) or name not in PRESETS:
            raise PvtolInputError(f"unknown aircraft preset {_show(name)}; valid: {', '.join(PRESETS)}")
        return cls(**PRESETS[name]["figures"], name=name)

    def _describe(self) -> str:
        return self.name or f"m={self.m:g},J={self.J:g},r={self.r:g}"


#: the named aircraft: their figures [SI] and where they come from
PRESETS = {
    "ducted-fan": {
        "figures": {"m": 4.0, "J": 0.0475, "r": 0.25, "g": 9.8, "c": 0.05},
        "source": "python-control examples/pvtol.py: the Caltech ducted fan of Astrom & Murray, Feedback Systems "
        "(c 'estimated' there)",
    },
    "ducted-fan-still": {
        "figures": {"m": 4.0, "J": 0.0475, "r": 0.25, "g": 9.8, "c": 0.0},
        "source": "the ducted fan without drag (python-control's flat-system mappings assume c = 0)",
    },
    "vectored-1kg": {
        "figures": {"m": 1.0, "J": 0.01, "r": 0.1, "g": 9.81, "c": 0.1},
        "source": "illustrative, not a real vehicle: a 1 kg vectored-thrust drone, vanes 10 cm from the centre of "
        "mass; eps = 0.1 at L = 1 m",
    },
    "quadrotor-plane": {
        "figures": {"m": 0.027, "J": 1.4e-5, "r": math.inf, "g": 9.81, "c": 0.0},
        "source": "illustrative: a 27 g quadrotor of the Crazyflie 2.0's size (inertia of the order identified for "
        "it) seen in its plane; its moment is differential thrust, a pure couple (r = inf), so eps = 0",
    },
}


def aircraft_presets() -> dict[str, Aircraft]:
    """Every named aircraft, by name (their sources: ``pvtol.model.aircraft.PRESETS[name]["source"]``).

    Takes nothing and raises nothing.

    Returns
    -------
    dict
        Preset name → `Aircraft` (at L = 1 m).
    """
    return {name: Aircraft.preset(name) for name in PRESETS}


def _positive(name: str, value, what: str) -> float:
    out = finite_float(name, value)
    if out <= 0:
        raise PvtolInputError(f"{label(name)} ({what}) must be > 0, got {out}")
    return out


def _array(name: str, value, last: int | None) -> np.ndarray:
    return finite_array(name, value, last=last, ndim=None)

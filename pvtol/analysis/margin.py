"""Local robustness in ε: for which plant ε is hover still exponentially stable?

A controller designed on its nominal model (the paper's: ε = 0) flies a plant with coupling ε.
Linearized at hover (θ = 0, u = (g, 0)), the closed loop is

    J(ε) = A(ε) + B(ε) K,     K = ∂u/∂state at the controller's hover state,

with (A, B) the plant's analytic Jacobians (`pvtol.model.linearize`) and K the
controller's gain, which does not depend on the plant's ε. Hover is locally exponentially
stable iff J(ε) is Hurwitz. `stability_interval` finds the interval of ε containing 0 over
which it is, three ways that must agree:

1. **Eigenvalues + bisection** (the primary answer): J(ε) is Hurwitz iff max Re λ < 0. From 0
   outward on a doubling grid up to ``eps_far`` until the first non-Hurwitz point, then bisection
   of the bracket to ``tol`` (1e-4).
2. **Routh array** of the characteristic polynomial ``np.poly(J(ε))`` (`routh_array`,
   written out here): all entries of its first column > 0 iff Hurwitz. Checked on the whole
   ε grid and just inside / outside each end.
3. **Hurwitz determinants as polynomials in ε** (decides "unbounded"): at hover θ = 0 the plant's
   A does not depend on ε and B(ε) = B0 + ε B1, so J(ε) = J0 + ε B1 K is *affine* in ε, and every
   coefficient of det(sI − J(ε)) is a polynomial in ε (of degree ≤ rank B1 K = 1 for this plant;
   fitted here of degree ≤ 6 from np.poly at Chebyshev nodes and verified at other points). The
   Hurwitz determinants Δ1 … Δ6 of a monic polynomial are then polynomials in ε too, and J is
   Hurwitz iff all Δk > 0. Between consecutive real roots of the Δk no Δk changes sign, so the
   Hurwitz set is a union of intervals whose ends are among those roots: the interval containing
   0 ends at the nearest real root on each side, and a side is **unbounded** iff no Δk has a real
   root there (its sign is then the sign of its leading term ck ε^dk for every ε beyond — all
   positive, checked). Only then is the end reported as None (null in JSON).

For the paper's law the result is ε ∈ (−∞, 0.8): the x–θ block has characteristic polynomial
s⁴ + 4(1 − ε)s³ + (6 − ε)s² + 4s + 1 (times (s + 1)² of the y loop), whose Δ3 = 16(4 − 5ε)
vanishes at ε = 0.8, where a pair crosses the imaginary axis at ±i√5; for ε → −∞ a pair tends to
±i/√|ε| with real part ≈ −10/ε²: Hurwitz for every ε < 0.8, but with a decay rate that vanishes.
At ε = 0 all six eigenvalues sit at −1 (Jordan chains: numerically they are found only to ~1e-4
there), and (s + 1)⁴ = ε s²(4s + 1) splits the x–θ quadruple like (3|ε|)^(1/4): the decay rate
max Re λ drops from −1 to −0.56 at ε = 0.1 and −0.48 at ε = 0.3, the paper's range.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from .._jit import numpy_version
from .._validate import PvtolInputError, finite_array, finite_float, float_array, label
from ..controllers import make as _make_controller
from ..controllers.paper import PaperController
from ..model import N_INPUTS, N_STATES, Params, linearize

#: defaults: bisection tolerance, how far out the eigenvalue scan goes, the reported grid's size
DEFAULT_TOL = 1e-4
DEFAULT_EPS_FAR = 1e3
DEFAULT_GRID_POINTS = 401
#: bounds of tol: finer cannot be resolved in double precision (the ends sit where eigenvalues
#: cross the axis), coarser says nothing (the paper's law ends at 0.8)
TOL_RANGE = (1e-12, 0.1)
#: largest eps_far: beyond it the decay rate of J(ε) (for the paper's law ≈ −10/ε²) falls below
#: the rounding of its eigenvalues (≈ 1e-16 |ε|), and the scan's answers are noise
MAX_EPS_FAR = 1e5
#: ε at which the decay rate (max Re λ) is reported, where inside the interval
SAMPLE_EPS = (-1000.0, -100.0, -10.0, -1.0, 0.1, 0.2, 0.3, 0.5, 0.7)


# ---------------------------------------------------------------- the gain K


def _complex_step_paper(ctrl: PaperController, ref: np.ndarray, h: float = 1e-30) -> np.ndarray:
    """∂(u1, u2)/∂state of the paper law (or a variant of it) by complex step on its NumPy source
    ``terms_fn.py_func``: exact to rounding (no subtraction)."""
    p = ctrl.params_array()
    K = np.zeros((N_INPUTS, N_STATES))
    for j in range(N_STATES):
        s = ref.astype(complex)
        s[j] += 1j * h
        u = numpy_version(ctrl.terms_fn)(*s, *p)[:2]
        K[:, j] = [np.imag(v) / h for v in u]
    return K


def finite_difference_gain(ctrl, state=None, h: float = 1e-3) -> np.ndarray:
    """∂u/∂state of ``ctrl(state)`` by central differences with one Richardson step (error O(h⁴)).

    Parameters
    ----------
    ctrl : str or Controller
        The controller (a registered name or an instance).
    state : array_like, optional
        The state to linearize at (default: the controller's reference state).
    h : float
        The step.

    Returns
    -------
    numpy.ndarray
        The gain, (2, 6).
    """
    ctrl = _make_controller(ctrl)
    ref = ctrl.reference_state if state is None else np.asarray(state, dtype=float)
    K = np.zeros((N_INPUTS, N_STATES))
    for j in range(N_STATES):
        e = np.zeros(N_STATES)
        e[j] = 1.0

        def d(step, e=e):
            return (ctrl(ref + step * e) - ctrl(ref - step * e)) / (2 * step)

        K[:, j] = (4 * d(h / 2) - d(h)) / 3
    return K


def gain_matrix(controller="paper") -> np.ndarray:
    """K = ∂(u1, u2)/∂(x, y, θ, ẋ, ẏ, θ̇) of a static state feedback at its hover state, (2, 6).

    The paper's law by complex step on its NumPy source (``paper_terms.py_func``), exact to
    rounding; any other controller by Richardson-extrapolated central differences of its
    compiled law (`finite_difference_gain`).

    Parameters
    ----------
    controller : str or Controller
        The controller (a registered name or an instance).

    Returns
    -------
    numpy.ndarray
        K, (2, 6).

    Raises
    ------
    PvtolInputError
        If the controller has internal states (not a static state feedback).
    """
    ctrl = _make_controller(controller)
    if ctrl.n_states:
        raise PvtolInputError(
            f"controller {ctrl.name!r} has {ctrl.n_states} internal state(s); the margin "
            "analysis linearizes static state feedback only"
        )
    if isinstance(ctrl, PaperController):
        return _complex_step_paper(ctrl, ctrl.reference_state)
    return finite_difference_gain(ctrl)


def _nominal_gravity(ctrl) -> float:
    model = getattr(ctrl, "model", None)
    return float(model.gravity) if isinstance(model, Params) else 1.0


def closed_loop_jacobian(eps: float, controller="paper", *, K=None) -> np.ndarray:
    """J(ε) = A(ε) + B(ε) K at hover, for a plant with coupling ε and the controller's gravity.

    Parameters
    ----------
    eps : float
        The plant's coupling ε.
    controller : str or Controller
        The controller (a registered name or an instance).
    K : array_like, optional
        The gain (default: `gain_matrix` of the controller).

    Returns
    -------
    numpy.ndarray
        J(ε), (6, 6).
    """
    ctrl = _make_controller(controller)
    K = gain_matrix(ctrl) if K is None else np.asarray(K, dtype=float)
    A, B = linearize(Params(eps=finite_float("eps", eps), gravity=_nominal_gravity(ctrl)))
    return A + B @ K


# ---------------------------------------------------------------- Routh–Hurwitz


def _coefficients(coeffs) -> np.ndarray:
    """A polynomial's coefficients as a 1-D float array, refused with a PvtolInputError naming coeffs."""
    a = float_array("coeffs", coeffs)
    if a.ndim != 1:
        raise PvtolInputError(f"{label('coeffs')} must be a 1-dimensional array of coefficients, got shape {a.shape}")
    return a


def _square(J) -> np.ndarray:
    """A square float matrix, refused with a PvtolInputError naming J."""
    a = float_array("J", J)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.size == 0:
        raise PvtolInputError(f"{label('J')} must be a square matrix, got shape {a.shape}")
    return a


def routh_array(coeffs) -> np.ndarray:
    """The Routh array of a polynomial with coefficients in descending powers (np.poly's order).

    Row k has ⌈(n + 1 − k)/2⌉ meaningful entries (the rest 0). A zero pivot in the first column
    stops the construction (the polynomial is then not strictly Hurwitz) and the remaining rows
    are NaN.

    Parameters
    ----------
    coeffs : array_like
        The coefficients, highest power first, degree >= 1.

    Returns
    -------
    numpy.ndarray
        The array, (n + 1, n // 2 + 1) for degree n.

    Raises
    ------
    PvtolInputError
        If coeffs is not a 1-D array of numbers, or the polynomial has degree < 1.
    """
    a = _coefficients(coeffs)
    n = a.size - 1
    if n < 1:
        raise PvtolInputError(f"coeffs: need a polynomial of degree >= 1, got {a.size} coefficient(s)")
    width = n // 2 + 1
    R = np.zeros((n + 1, width))
    R[0, : len(a[0::2])] = a[0::2]
    R[1, : len(a[1::2])] = a[1::2]
    for k in range(2, n + 1):
        pivot = R[k - 1, 0]
        if pivot == 0.0:
            R[k:] = np.nan
            break
        for i in range(width - 1):
            R[k, i] = (pivot * R[k - 2, i + 1] - R[k - 2, 0] * R[k - 1, i + 1]) / pivot
    return R


def routh_hurwitz(coeffs) -> bool:
    """True iff every root of the polynomial has a negative real part.

    Routh: the first column of the Routh array is nonzero and of one sign.

    Parameters
    ----------
    coeffs : array_like
        The coefficients, highest power first, degree >= 1.

    Returns
    -------
    bool
        Whether the polynomial is strictly Hurwitz.

    Raises
    ------
    PvtolInputError
        If coeffs is not a 1-D array of numbers of degree >= 1.
    """
    col = routh_array(coeffs)[:, 0]
    if np.any(~np.isfinite(col)) or np.any(col == 0):
        return False
    return bool(np.all(col > 0) or np.all(col < 0))


def spectral_abscissa(J) -> float:
    """max Re λ(J).

    Parameters
    ----------
    J : array_like
        A square matrix.

    Returns
    -------
    float
        The largest real part of its eigenvalues.

    Raises
    ------
    PvtolInputError
        If J is not a square matrix of numbers.
    """
    return float(np.max(np.linalg.eigvals(_square(J)).real))


def is_hurwitz(J) -> bool:
    """Whether every eigenvalue of J has a negative real part.

    Parameters
    ----------
    J : array_like
        A square matrix.

    Returns
    -------
    bool
        ``spectral_abscissa(J) < 0``.

    Raises
    ------
    PvtolInputError
        If J is not a square matrix of numbers.
    """
    return spectral_abscissa(J) < 0


# ---------------------------------------------------------------- Hurwitz determinants in ε


def char_poly_in_eps(J0, J1, *, scale: float = 2.0) -> tuple[np.ndarray, float]:
    """Coefficients of det(sI − J0 − ε J1) as polynomials in ε.

    C[k] are the coefficients (ascending in ε) of the coefficient of s^(n−k) (np.poly's order),
    fitted of degree n from np.poly at 2n + 1 Chebyshev nodes in [−scale, scale]; the residual is
    the largest misfit at other points (relative), a check that the coefficients are polynomials
    of degree ≤ n (they are: J is affine in ε).

    Parameters
    ----------
    J0, J1 : numpy.ndarray
        The family J(ε) = J0 + ε J1, square matrices of one shape (n, n).
    scale : float
        The half-width of the fitting interval in ε.

    Returns
    -------
    tuple of (numpy.ndarray, float)
        (C, residual): C is (n + 1, n + 1), coefficients below 1e-9 of the largest set to 0.
    """
    n = J0.shape[0]
    nodes = scale * np.cos(np.pi * (np.arange(2 * n + 1) + 0.5) / (2 * n + 1))
    vals = np.array([np.poly(J0 + e * J1) for e in nodes])
    C = np.polynomial.polynomial.polyfit(nodes / scale, vals, n).T  # in the scaled variable: well conditioned
    C = C / scale ** np.arange(n + 1)
    check = np.linspace(-1.3 * scale, 1.3 * scale, 7)
    fit = np.array([[np.polynomial.polynomial.polyval(e, c) for c in C] for e in check])
    ref = np.array([np.poly(J0 + e * J1) for e in check])
    residual = float(np.max(np.abs(fit - ref)) / max(1.0, float(np.max(np.abs(ref)))))
    tiny = 1e-9 * max(1.0, float(np.max(np.abs(C))))
    C[np.abs(C) < tiny] = 0.0
    return C, residual


def _poly(c) -> np.polynomial.Polynomial:
    return np.polynomial.Polynomial(np.atleast_1d(c)).trim()


def _det(M) -> np.polynomial.Polynomial:
    """Determinant of a small square matrix of Polynomials (Laplace expansion, memoized)."""
    k = len(M)

    @functools.cache
    def minor(row: int, cols: tuple) -> np.polynomial.Polynomial:
        if row == k:
            return np.polynomial.Polynomial([1.0])
        total = np.polynomial.Polynomial([0.0])
        for pos, c in enumerate(cols):
            entry = M[row][c]
            if not np.any(entry.coef):
                continue
            sign = -1.0 if pos % 2 else 1.0
            total = total + sign * entry * minor(row + 1, cols[:pos] + cols[pos + 1 :])
        return total

    return minor(0, tuple(range(k)))


def hurwitz_determinants(C) -> list[np.polynomial.Polynomial]:
    """Δ1 … Δn of the polynomial a0 s^n + … + an whose coefficients a_k are the Polynomials (in ε) C[k].

    For a0 = 1, Hurwitz ⇔ Δk > 0 for every k. Hurwitz matrix H[i, j] = a_{2j−i+1}.

    Parameters
    ----------
    C : sequence of array_like
        The coefficient polynomials in ε (ascending), highest power of s first
        (`char_poly_in_eps`'s C).

    Returns
    -------
    list of numpy.polynomial.Polynomial
        Δ1 … Δn, coefficients below `TRIM_RELATIVE` of the largest dropped.
    """
    a = [_poly(c) for c in C]
    n = len(a) - 1
    zero = np.polynomial.Polynomial([0.0])
    H = [[a[2 * j - i + 1] if 0 <= 2 * j - i + 1 <= n else zero for j in range(n)] for i in range(n)]
    return [_trim(_det([row[:k] for row in H[:k]])) for k in range(1, n + 1)]


#: coefficients of a Hurwitz determinant below this fraction of its largest are rounding (e.g. a
#: true 0 computed as 1e-11 next to 3e4), and are dropped before its roots are taken
TRIM_RELATIVE = 1e-10


def _trim(p: np.polynomial.Polynomial) -> np.polynomial.Polynomial:
    c = p.coef.copy()
    c[np.abs(c) < TRIM_RELATIVE * max(float(np.max(np.abs(c))), 1e-300)] = 0.0
    return np.polynomial.Polynomial(c).trim()


def _real_roots(p: np.polynomial.Polynomial) -> np.ndarray:
    if p.degree() < 1:
        return np.empty(0)
    r = p.roots()
    return np.sort(r[np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r))].real)


# ---------------------------------------------------------------- the interval


@dataclass(frozen=True)
class MarginResult:
    """The ε interval of local stability of hover and the evidence for it.

    Parameters
    ----------
    controller : dict
        The controller's description (``to_dict``).
    K : numpy.ndarray
        Its gain at hover, (2, 6).
    eps_min, eps_max : float or None
        Ends of the Hurwitz interval containing 0 (None: unbounded on that side, decided by the
        Hurwitz-determinant polynomials, see the module docstring).
    tol : float
        The bisection tolerance on each end.
    eps_far : float
        How far the eigenvalue scan reached on each side.
    grid : numpy.ndarray
        The ε values of the reported eigenvalues.
    eigenvalues : numpy.ndarray
        (len(grid), 6) complex, sorted by real part (descending).
    hurwitz : numpy.ndarray
        (len(grid),) bool, by the eigenvalues.
    routh : numpy.ndarray
        (len(grid),) bool, by the Routh array of np.poly(J).
    char_poly : numpy.ndarray
        (7, deg + 1): the coefficient of s^(6−k) as a polynomial in ε (ascending).
    char_poly_residual : float
        The relative misfit of that fit (`char_poly_in_eps`).
    determinants : list
        Δk as coefficient lists in ε (ascending).
    determinant_roots : list
        The real roots of each Δk.
    exact_min, exact_max : float or None
        The nearest real root of a Δk on each side of 0 (None: none).
    checks : dict
        The cross-checks of the three methods.
    far_field : list
        max Re λ at `SAMPLE_EPS` inside the interval.
    crossing : dict
        The eigenvalues at each finite end.
    """

    controller: dict
    K: np.ndarray
    eps_min: float | None
    eps_max: float | None
    tol: float
    eps_far: float
    grid: np.ndarray  # ε values
    eigenvalues: np.ndarray  # (len(grid), 6) complex, sorted by real part (descending)
    hurwitz: np.ndarray  # (len(grid),) bool, by eigenvalues
    routh: np.ndarray  # (len(grid),) bool, by the Routh array of np.poly(J)
    char_poly: np.ndarray  # (7, deg + 1): coefficient of s^(6−k) as a polynomial in ε (ascending)
    char_poly_residual: float
    determinants: list  # Δk as coefficient lists in ε (ascending)
    determinant_roots: list  # real roots of each Δk
    exact_min: float | None  # the nearest real root of a Δk on each side of 0 (None: none)
    exact_max: float | None
    checks: dict = field(default_factory=dict)
    far_field: list = field(default_factory=list)  # max Re λ at SAMPLE_EPS inside the interval
    crossing: dict = field(default_factory=dict)  # the eigenvalues at each finite end

    @property
    def routh_agrees(self) -> bool:
        return bool(np.array_equal(self.hurwitz, self.routh)) and all(self.checks.get("routh_at_ends", [True]))

    def interval_text(self) -> str:
        lo = "-inf" if self.eps_min is None else f"{self.eps_min:.4f}"
        hi = "+inf" if self.eps_max is None else f"{self.eps_max:.4f}"
        return f"({lo}, {hi})"

    def to_dict(self) -> dict:
        ev = self.eigenvalues
        return {
            # an unbounded end is -inf / inf (the attributes say None)
            "eps_min": -math.inf if self.eps_min is None else self.eps_min,
            "eps_max": math.inf if self.eps_max is None else self.eps_max,
            "interval": self.interval_text(),
            "tol": self.tol,
            "eps_far": self.eps_far,
            "controller": self.controller,
            "K": self.K.tolist(),
            "exact_ends_from_hurwitz_determinants": {
                "eps_min": -math.inf if self.exact_min is None else self.exact_min,
                "eps_max": math.inf if self.exact_max is None else self.exact_max,
            },
            "routh_agrees_with_eigenvalues": self.routh_agrees,
            "checks": self.checks,
            "char_poly_in_eps": {
                "order": "row k: coefficient of s^(6-k), as ascending powers of eps",
                "coefficients": self.char_poly.tolist(),
                "fit_residual": self.char_poly_residual,
            },
            "hurwitz_determinants": {"coefficients": self.determinants, "real_roots": self.determinant_roots},
            "far_field": self.far_field,
            "crossing": self.crossing,
            "grid": {
                "eps": self.grid.tolist(),
                "eigenvalues_real": ev.real.tolist(),
                "eigenvalues_imag": ev.imag.tolist(),
                "hurwitz": self.hurwitz.tolist(),
                "routh_hurwitz": self.routh.tolist(),
            },
        }

    def report(self, *, controller: str | None = None, figures=("margin.png",)):
        """The margin's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Parameters
        ----------
        controller : str, optional
            The controller's name as given (default: the name in ``controller``).
        figures : sequence of str
            File names of figures the results show (margin.png: the eigenvalues).

        Returns
        -------
        Report
        """
        from .. import __version__
        from .report import Report

        name = self.controller.get("name") if controller is None else controller
        settings = [
            f"controller {name} (designed on its nominal model, eps = 0)",
            f"bisection tolerance tol = {self.tol:g} on each end",
            f"eigenvalue scan out to |eps| = {self.eps_far:g}",
            "no simulation: linear algebra only (no horizon, no integration tolerances)",
        ]
        alt = {"margin.png": "eigenvalues"}
        results = self.to_markdown() + "".join(f"\n\n![{alt.get(f, f.rsplit('.', 1)[0])}]({f})" for f in figures)
        return Report(
            f"Margin in eps, controller {name} (pvtol {__version__})",
            settings,
            results,
            dict(REPORT_DEFINITIONS),
            {"eps": "L (the coupling of eq. (1))", "eigenvalues, decay rate": "1/T"},
            source="pvtol.analysis.margin.stability_interval",
        )

    def summary_text(self, controller: str | None = None) -> str:
        """What the command line prints: the interval, its ends and the Routh check, in one line.

        Parameters
        ----------
        controller : str, optional
            The controller's name as given (default: the name in ``controller``).

        Returns
        -------
        str
        """
        name = self.controller.get("name") if controller is None else controller
        return (
            f"{name}: J(eps) Hurwitz for eps in {self.interval_text()} "
            f"(eps_min = {-math.inf if self.eps_min is None else self.eps_min}, "
            f"eps_max = {math.inf if self.eps_max is None else self.eps_max}; Routh check "
            f"{'agrees' if self.routh_agrees else 'DISAGREES'})"
        )

    def arrays(self) -> dict:
        """What margin.npz holds: the scan grid, its eigenvalues and Hurwitz flags, K, the characteristic
        polynomial in eps.

        Returns
        -------
        dict
        """
        return {
            "eps": self.grid,
            "eigenvalues": self.eigenvalues,
            "hurwitz": self.hurwitz,
            "routh_hurwitz": self.routh,
            "K": self.K,
            "char_poly_in_eps": self.char_poly,
        }

    def to_markdown(self) -> str:
        """The interval, each end and the checks, as markdown.

        Returns
        -------
        str
        """
        c = self.checks
        lines = [
            f"Hover is locally exponentially stable (J(ε) Hurwitz) for ε in **{self.interval_text()}** "
            f"(bisection of max Re λ to {self.tol:g}).",
            "",
        ]
        for side, end, exact in (("lower", self.eps_min, self.exact_min), ("upper", self.eps_max, self.exact_max)):
            if end is None:
                lines.append(
                    f"- {side} end: unbounded — Hurwitz at every scanned ε out to {self.eps_far:g} on that "
                    "side, and no Hurwitz determinant Δk(ε) has a real root there (their leading terms are "
                    "all positive), so J stays Hurwitz for every ε beyond."
                )
            else:
                cr = self.crossing.get(side, {})
                lines.append(
                    f"- {side} end: {end:.4f} (root of a Hurwitz determinant: {exact:.8g}); "
                    f"there {cr.get('what', 'eigenvalues cross the imaginary axis')}."
                )
        lines.append(
            f"- Routh array of np.poly(J) agrees with the eigenvalues on all {len(self.grid)} grid points "
            f"and just inside/outside each end: {'yes' if self.routh_agrees else 'NO'}."
        )
        lines.append(
            f"- Characteristic polynomial's coefficients are polynomials in ε of degree "
            f"{c.get('char_poly_degree_in_eps')} (fit residual {self.char_poly_residual:.1e})."
        )
        if self.far_field:
            rates = ", ".join(f"ε = {f['eps']:g}: max Re λ = {f['max_real']:.3g}" for f in self.far_field)
            lines.append(f"- Decay rate: {rates}.")
        return "\n".join(lines)


#: the words of a margin report
REPORT_DEFINITIONS = {
    "J(eps)": "the closed-loop Jacobian at hover, A(eps) + B(eps) K, K the controller's gain on its nominal model",
    "Hurwitz": "every eigenvalue of J(eps) has a negative real part: hover is locally exponentially stable",
    "eps_min, eps_max": "the ends of the interval of eps containing 0 where J(eps) is Hurwitz, by bisection of max "
    "Re(lambda) to tol; -inf / inf: unbounded (no Hurwitz determinant has a real root beyond)",
    "exact ends": "the real roots of the Hurwitz determinants (polynomials in eps) that bound the interval",
    "Routh check": "the Routh array of np.poly(J) agrees with the eigenvalues on every grid point",
    "decay rate": "-max Re(lambda): how fast the slowest mode decays",
}


def _bisect(pred, good: float, bad: float, tol: float) -> tuple[float, float]:
    """Shrink [good, bad] (pred(good) True, pred(bad) False) to width <= tol; returns (good, bad)."""
    while abs(bad - good) > tol:
        mid = 0.5 * (good + bad)
        if mid in (good, bad):  # no float between them
            break
        if pred(mid):
            good = mid
        else:
            bad = mid
    return good, bad


def _scan_side(pred, sign: float, eps_far: float, start: float = 0.01) -> tuple[float, float | None]:
    """From 0 outward (doubling) to eps_far: (last Hurwitz ε, first non-Hurwitz ε or None)."""
    good, e = 0.0, start
    while True:
        e = min(e, eps_far)
        if not pred(sign * e):
            return sign * good if good else 0.0, sign * e
        good = e
        if e >= eps_far:
            return sign * good, None
        e *= 2.0


def _sorted_eigenvalues(J) -> np.ndarray:
    ev = np.linalg.eigvals(J)
    return ev[np.lexsort((-ev.imag, -ev.real))]


def _describe_crossing(J) -> dict:
    ev = np.linalg.eigvals(J)
    i = int(np.argmax(ev.real))
    lam = ev[i]
    if abs(lam.imag) > 1e-6:
        what = f"a complex pair crosses the imaginary axis at ±{abs(lam.imag):.4f}i"
    else:
        what = "a real eigenvalue crosses zero"
    return {"eigenvalue": [float(lam.real), float(abs(lam.imag))], "what": what}


def stability_interval(
    controller="paper", *, tol: float = DEFAULT_TOL, eps_far: float = DEFAULT_EPS_FAR, grid=None
) -> MarginResult:
    """The interval of plant ε, containing 0, over which hover is locally exponentially stable.

    Parameters
    ----------
    controller : str or Controller
        A name or a Controller (static state feedback), flying the plant at its nominal gravity.
    tol : float
        The bisection tolerance on each end.
    eps_far : float
        How far the eigenvalue scan reaches on each side.
    grid : array_like, optional
        ε values for the reported eigenvalues (default 401 points over a span covering the finite
        ends with room, at least [−2, 2]).

    Returns
    -------
    MarginResult
        The interval and its evidence.

    Raises
    ------
    PvtolInputError
        If J(0) itself is not Hurwitz (the controller does not stabilize hover), the controller has
        internal states, or an argument is out of range.
    """
    ctrl = _make_controller(controller)
    K = gain_matrix(ctrl)
    g = _nominal_gravity(ctrl)
    A0, B0 = linearize(Params(eps=0.0, gravity=g))
    _, B1 = linearize(Params(eps=1.0, gravity=g))
    # J(ε) = J0 + ε J1: at hover A does not depend on ε and B is affine in it
    res = affine_interval(
        A0 + B0 @ K, (B1 - B0) @ K, tol=tol, eps_far=eps_far, grid=grid, what=f"controller {ctrl.name!r}"
    )
    return replace(res, controller=ctrl.to_dict(), K=K)


def affine_interval(
    J0, J1, *, tol: float = DEFAULT_TOL, eps_far: float = DEFAULT_EPS_FAR, grid=None, what: str = "J(0)"
) -> MarginResult:
    """The Hurwitz interval containing 0 of any affine family J(ε) = J0 + ε J1.

    The engine of `stability_interval`; see the module docstring for the three methods.

    Parameters
    ----------
    J0, J1 : array_like
        The family, finite square matrices of one shape.
    tol : float
        The bisection tolerance on each end, in `TOL_RANGE`.
    eps_far : float
        How far the eigenvalue scan reaches on each side, at most `MAX_EPS_FAR`.
    grid : array_like, optional
        ε values for the reported eigenvalues, |ε| <= `MAX_EPS_FAR` (default: 401 points over a
        span covering the finite ends with room, at least [−2, 2]).
    what : str
        What J0 stands for, in the message when J(0) is not Hurwitz.

    Returns
    -------
    MarginResult
        The interval and its evidence (controller ``{}`` and K empty: `stability_interval` fills
        them in).

    Raises
    ------
    PvtolInputError
        If J(0) is not Hurwitz or an argument is invalid or out of range.
    """
    tol = finite_float("tol", tol, positive=True)
    if not TOL_RANGE[0] <= tol <= TOL_RANGE[1]:
        raise PvtolInputError(f"{label('tol')} must be in {TOL_RANGE[0]:g} ... {TOL_RANGE[1]:g}, got {tol:g}")
    eps_far = finite_float("eps_far", eps_far, positive=True)
    if eps_far > MAX_EPS_FAR:
        raise PvtolInputError(
            f"{label('eps_far')} must be at most {MAX_EPS_FAR:g}, got {eps_far:g}: beyond it the "
            "eigenvalues of J(eps) are too inexact to tell stable from unstable"
        )
    if grid is not None:
        grid = finite_array("grid", grid, ndim=(1,))
        if grid.size == 0 or np.abs(grid).max() > MAX_EPS_FAR:
            raise PvtolInputError(f"grid must hold 1 or more values of eps with |eps| <= {MAX_EPS_FAR:g}")
    J0, J1 = finite_array("J0", J0, ndim=(2,)), finite_array("J1", J1, ndim=(2,))
    if J0.shape[0] != J0.shape[1] or J1.shape != J0.shape or J0.size == 0:
        raise PvtolInputError(f"J0, J1 must be square matrices of one shape, got {J0.shape} and {J1.shape}")

    def jac(e):
        return J0 + e * J1

    def pred(e):
        return is_hurwitz(jac(e))

    if not pred(0.0):
        raise PvtolInputError(
            f"{what} does not stabilize hover even at eps = 0 "
            f"(max Re lambda = {spectral_abscissa(J0):.4g}); there is no interval to find"
        )
    # -- Hurwitz determinants in ε: exact ends and the "unbounded" decision
    C, residual = char_poly_in_eps(J0, J1)
    dets = hurwitz_determinants(C)
    roots = [_real_roots(d) for d in dets]
    all_roots = np.concatenate(roots) if roots else np.empty(0)
    neg, pos = all_roots[all_roots < 0], all_roots[all_roots > 0]
    exact = {"lower": float(neg.max()) if neg.size else None, "upper": float(pos.min()) if pos.size else None}
    leading = [{"k": k + 1, "degree": int(d.degree()), "leading": float(d.coef[-1])} for k, d in enumerate(dets)]

    # -- eigenvalues: scan out, then bisect; unbounded only if the determinants agree
    ends, brackets, far_signs = {}, {}, {}
    for side, sign in (("lower", -1.0), ("upper", 1.0)):
        reach = eps_far if exact[side] is None else max(eps_far, 2.0 * abs(exact[side]))
        good, bad = _scan_side(pred, sign, reach)
        # sign of each Δk as ε → sign·∞: that of its leading term c ε^d
        far_signs[side] = [bool(np.sign(d.coef[-1]) * sign ** d.degree() > 0) for d in dets]
        if bad is None:
            brackets[side] = None
            if exact[side] is None and all(far_signs[side]):
                ends[side] = None  # no Δk changes sign on this side, and all end up positive
            else:  # cannot happen for a consistent polynomial; report the reach
                ends[side] = sign * reach
        else:
            good, bad = _bisect(pred, good, bad, tol)
            brackets[side] = [good, bad]
            ends[side] = 0.5 * (good + bad)
    eps_min, eps_max = ends["lower"], ends["upper"]
    exact_min, exact_max = exact["lower"], exact["upper"]

    # -- the grid and the Routh cross-check
    if grid is None:
        finite_ends = [abs(e) for e in (eps_min, eps_max) if e is not None]
        span = max([2.0] + [2.5 * e for e in finite_ends])
        grid = np.unique(
            np.concatenate(
                [np.linspace(-span, span, DEFAULT_GRID_POINTS), [0.0], [e for e in (eps_min, eps_max) if e is not None]]
            )
        )
    grid = np.asarray(grid, dtype=float)
    eig = np.array([_sorted_eigenvalues(jac(e)) for e in grid])
    hurwitz = eig.real.max(axis=1) < 0
    routh = np.array([routh_hurwitz(np.poly(jac(e))) for e in grid])
    # at the ends themselves eigenvalues sit on the axis to rounding: compare away from them
    near_end = np.zeros(grid.size, bool)
    for e in (eps_min, eps_max):
        if e is not None:
            near_end |= np.abs(grid - e) <= tol
    routh_masked = np.where(near_end, hurwitz, routh)
    routh_at_ends = []
    for e, inward in ((eps_min, 1.0), (eps_max, -1.0)):
        if e is not None:
            routh_at_ends += [
                routh_hurwitz(np.poly(jac(e + inward * 2 * tol))),
                not routh_hurwitz(np.poly(jac(e - inward * 2 * tol))),
            ]
    checks = {
        "routh_at_ends": routh_at_ends,
        "bisection_brackets": brackets,
        "determinants_positive_as_eps_to_minus_inf": far_signs["lower"],
        "determinants_positive_as_eps_to_plus_inf": far_signs["upper"],
        "bisection_vs_exact": [
            abs(a - b) for a, b in ((eps_min, exact_min), (eps_max, exact_max)) if a is not None and b is not None
        ],
        "char_poly_degree_in_eps": int(max(_poly(c).degree() for c in C)),
        "hurwitz_determinant_leading_terms": leading,
        "grid_points_near_an_end_compared_by_eigenvalues_only": int(near_end.sum()),
    }
    far = []
    for x in SAMPLE_EPS:
        if (eps_min is None or x > eps_min) and (eps_max is None or x < eps_max):
            far.append({"eps": x, "max_real": spectral_abscissa(jac(x))})
    crossing = {}
    for side, e in (("lower", eps_min), ("upper", eps_max)):
        if e is not None:
            crossing[side] = _describe_crossing(jac(e))
    return MarginResult(
        controller={},
        K=np.zeros((0, J0.shape[0])),
        eps_min=eps_min,
        eps_max=eps_max,
        tol=tol,
        eps_far=eps_far,
        grid=grid,
        eigenvalues=eig,
        hurwitz=hurwitz,
        routh=routh_masked,
        char_poly=C,
        char_poly_residual=residual,
        determinants=[d.coef.tolist() for d in dets],
        determinant_roots=[r.tolist() for r in roots],
        exact_min=exact_min,
        exact_max=exact_max,
        checks=checks,
        far_field=far,
        crossing=crossing,
    )


__all__ = [
    "gain_matrix",
    "finite_difference_gain",
    "closed_loop_jacobian",
    "routh_array",
    "routh_hurwitz",
    "spectral_abscissa",
    "is_hurwitz",
    "char_poly_in_eps",
    "hurwitz_determinants",
    "stability_interval",
    "affine_interval",
    "MarginResult",
    "DEFAULT_TOL",
    "DEFAULT_EPS_FAR",
]

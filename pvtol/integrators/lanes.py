"""The lane-batched stepper: trajectories advanced in lockstep lanes (SIMD across trajectories).

The same method, step-size control, statuses, metrics and outputs as `kernel.solve_one`, for
continuous feedback (no hold, noise or delay) and with outputs inside a step served by the
continuous extension (``I_DENSE = 1``; rk4 and any step whose extra stages leave the law's
domain serve them by exact side steps, as solve_one does). Each lane's decisions (accept or
reject, the next step size, termination, metrics, the settling record) are the functions of
`pvtol.integrators.policy` that solve_one calls, called once per lane. ``LANES`` trajectories are in flight
at once in a thread; each lane has its own time, step size, accept/reject, status, counters,
metrics and output cursor, and a lane whose trajectory ends takes the thread's next initial
state, so lanes stay busy; a thread takes the batch's next chunk of initial states when it
has started every trajectory of its last one (kernel._fetch_add, an atomic counter), so
threads stay busy too.

No reference counting. The drivers are compiled with numba's ``_nrt=False``: no view, reshape
or call takes an atomic reference count (with them, numba's NRT_incref/NRT_decref are a large
share of a batch's run time in `perf record`). So nothing here allocates: the scratch is one float64
buffer per thread, handed in by pvtol.simulation.lanes.run (sized by lane_workspace)
and carved into views by _carve_lanes.

Layout. Every per-lane quantity the Runge–Kutta arithmetic touches is stored state-major,
lane-minor: ``K[row, k, lane]``, ``Y[k, lane]``, ``U[i, lane]``, the plant's and the law's
parameters ``PPL[k, lane]``, ``CPL[k, lane]``. The stage combinations run with the lane index
innermost (unit stride: packed loads, multiplies and adds), and the field and the law are
called for each lane on *lane views* (`_lane_view`: a 1-D array whose element k is
``X[k, lane]``, stride ``LANES``, no reference count), so that ``s[2]`` in a law is a load of
``Y[2, lane]``: unit stride across the lane loop. Every lane array has LANES columns, whatever
the number of lanes in use (nl, the first nl columns), so that a view's stride is a
compile-time constant: LLVM then sees the rows of one array as one pointer plus constant
offsets, and its run-time alias checks before a vectorized lane loop are a few per array
rather than one per row and array. With the stride a run-time value (nl), the field's loop
(six rows written, nine read) would need so many checks that LLVM takes its vector body only
for many more lanes than LANES (`packed_instructions` counts what a change leaves packed).

Specialization. `solve_lanes` calls the field and the law as the globals FIELD and LAW,
placeholders here; `specialized` makes a copy of it whose globals are one plant's field
and one controller's law (numba-inlined copies: pvtol.simulation.lanes.inlined, one driver per
built-in controller), so that the calls in the lane loop are direct and inlined, and no
indirect call sits in it. Each copy is a module-level function of its own name, which numba
caches (a function taking a dispatcher as an argument, or a closure over one, is not); the
lane loop's helpers take the field and law as dispatcher arguments and are inlined into it. A
user's own compiled law or a Python law keeps the scalar kernel (kernel.solve_batch_*):
compiling a specialized lane kernel for it would cost more than it saves. A copy may also be
given variants of the field and the law that take the sine and cosine of the angle (the
paper's law: pvtol.simulation.lanes.TRIG_GIVEN); it then computes them once per lane and
evaluation, for both (`_eval_lanes_given`), where each would compute its own.

Same answers. The lane loops do, for each lane, exactly the operations solve_one does, in the
same order (fastmath is off, so LLVM neither contracts a·b + c into an FMA nor reassociates
sums: a packed lane and a scalar one give the same bits). So a trajectory gives the same bits
in any lane, alone or in any batch, and the same bits as the scalar kernel whenever the law
and field themselves compute the same in both (tests/test_lanes.py checks both).

Vectorization is checked on the generated assembly by `packed_instructions` (used by
benchmarks/kernel.py, which prints it, and by tests/test_lanes.py on the lane arithmetic).
`solve_lanes` asks LLVM for 512-bit vectors (`_prefer_wide_vectors`): on many CPUs
with AVX-512 LLVM would otherwise vectorize for 256 bits.
Whether the field and law vectorize depends on them: a scalar library call (libm's sin and
cos) inside them keeps their part of the lane loop scalar; branch-free trigonometry lets it
vectorize.

Rare, costly cases take a per-lane scalar path inside the lane kernel, through the scalar
kernel's own functions (same arithmetic): the automatic initial step, the side steps of a step
whose extension cannot be evaluated, and the check that the law's domain ends within reach when
the step size underflows. Outputs the extension serves are taken in blocks, one per slot of the
lanes, from all lanes' accepted steps (kernel.dense_point for each output), and the law
gives their inputs for the whole block in one lane evaluation. The refinement of the
settling-time crossing runs on the lanes: a lane whose trajectory has ended goes to REFINE and
takes kernel._crossing's probes (exact steps from the crossing step's start) as attempts
alongside the other lanes' steps.
"""

from __future__ import annotations

import types as pytypes

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .. import _trig as trig
from .._jit import jit
from . import kernel as _k
from .kernel import _boundary_within_reach, _initial_step, _limit, _stages, _view, dense_point
from .policy import (
    LEFT_DOMAIN,
    STEP_LIMIT,
    accepted,
    add_effort,
    attempt_error,
    clip_step,
    crossing_bracket,
    crossing_found,
    crossing_hit,
    crossing_tau,
    due,
    error_exponent,
    error_from_sums,
    error_scale,
    given_first_step,
    gives_up,
    input_bounds,
    input_metrics,
    inside,
    next_step,
    refine_crossing,
    settle_update,
    settled,
    settles_in_step,
    settling_time,
    state_metrics,
    step_underflow,
    termination,
    time_tolerance,
)

#: lanes in flight per thread, at most (fewer when the batch has fewer trajectories)
LANES = 32
#: trajectories per chunk of a parallel batch, at most: each thread takes the next chunk when it
#: needs one, so the threads end at most about one trajectory apart
CHUNK = 4 * LANES

# per-lane integer state, rows of LI
(
    L_IDX,
    L_PHASE,
    L_K1V,
    L_FIRST,
    L_J,
    L_NACC,
    L_NREJ,
    L_NEVAL,
    L_REJ,
    L_BELOW,
    L_STAT,
    L_EXTRA,
    L_SIDE,
    L_SIDES,
    L_RIT,
) = range(15)
N_LI = 15
# per-lane float state, rows of LF
(
    F_T,
    F_H,
    F_EFF,
    F_QPREV,
    F_TPREV,
    F_TENTER,
    F_TX,
    F_HX,
    F_TXE,
    F_NORM,
    F_TNEW,
    F_FX,
    F_RLO,
    F_RHI,
    F_FLO,
    F_FHI,
    F_TAU,
) = range(17)
N_LF = 17
# LF's rows after those N_LF, 2 n of them (n: the states): n rows of the plant's reference state
# XREF[i] (the first n_plant used), then n of the largest |state| at the lane's points so far
# (merged into METRICS when the trajectory closes): lane-minor, so that lane loops compute the
# norms and those metrics (`_lf_rows`)
# lane phases (REFINE: the trajectory has ended; its lane takes the exact steps of the settling
# crossing's regula falsi, one probe per attempt of the other lanes)
IDLE, POINT, ATTEMPT, ACCEPTED, REFINE = 0, 1, 2, 3, 4


@intrinsic
def _lane_view(typingctx, arr, lane):
    """Column `lane` of a C-ordered (rows, LANES) float array as a 1-D array of its rows (stride
    one row: LANES elements, a constant, see the module's Layout), with no owner: no reference
    count; the caller keeps `arr` alive. `arr` must have LANES columns (every array
    _carve_lanes makes has). Its data pointer is the array's own pointer advanced by `lane`
    elements (not an integer address turned into a pointer), so that LLVM can follow the
    accesses through it and vectorize."""
    view = types.Array(types.float64, 1, "A")

    def codegen(context, builder, signature, args):
        src = context.make_array(signature.args[0])(context, builder, args[0])
        ary = context.make_array(view)(context, builder)
        data = builder.gep(src.data, [args[1]], inbounds=True)
        rows = builder.extract_value(src.shape, 0)
        item = context.get_constant(types.intp, 8)
        stride = context.get_constant(types.intp, 8 * LANES)
        context.populate_array(
            ary,
            data=data,
            shape=cgutils.pack_array(builder, [rows]),
            strides=cgutils.pack_array(builder, [stride]),
            itemsize=item,
            meminfo=None,
        )
        return ary._getvalue()

    return view(arr, types.intp), codegen


@intrinsic
def _prefer_wide_vectors(typingctx):
    """Mark the calling function ``"prefer-vector-width"="512"`` for LLVM: its loop vectorizer
    may then use 512-bit registers (8 lanes per instruction) where the CPU has them. LLVM's
    default on many x86 CPUs with AVX-512 is 256 bits (their "prefer-256-bit" tuning); a CPU
    without AVX-512 keeps its widest registers, so the attribute is harmless there. Same operations,
    lane by lane, in wider registers: the same bits. llvmlite's attribute set accepts only
    LLVM's named attributes, so this string attribute goes in through the set's own ``add``."""

    def codegen(context, builder, signature, args):
        set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        return context.get_dummy_value()

    return types.none(), codegen


@jit(error_model="numpy", inline="always")
def _limit_lanes(U, lo, hi, kr, nl):
    """kernel._limit, lane by lane, on the first nl lanes of U."""
    nu = U.shape[0]
    for i in range(nu):
        lo_i = lo[i]
        hi_i = hi[i]
        for l in range(nl):
            U[i, l] = min(max(U[i, l], lo_i), hi_i)
    if kr >= 0.0 and nu > 1:
        for l in range(nl):
            bound = kr * max(U[0, l], 0.0)
            U[1, l] = min(max(U[1, l], -bound), bound)


@jit(error_model="numpy", inline="always")
def _eval_lanes(field, law, nl, TS, X, PPL, CPL, U, DS, ST, lo, hi, kr, field_too):
    """Closed-loop derivative of each of the first nl lanes (a run-time count: see solve_lanes)
    at (TS[l], X[:, l]) into DS[:, l]; the applied input into U[:, l]; a status into ST[l] (the
    law's, or the field's). A lane whose law fails gets its field evaluated anyway (its results
    are never used): no branch leaves the lane loop. field_too False: the law and the limits
    only (an output's input; DS: the law's scratch).

    The field's status is or-ed into ST only where it is not 0: a field that always returns 0
    (eq. (1)'s) then leaves ST out of its loop. An ``ST[l] |= field(...)`` loads and stores ST
    between the stores of DS, which LLVM cannot prove apart (both lie in the one scratch
    buffer): it kept the field's loop from vectorizing (`_lane_view`)."""
    # separate loops over the lanes, each without an inner loop: LLVM vectorizes innermost loops only
    for l in range(nl):
        ST[l] = law(TS[l], _lane_view(X, l), _lane_view(CPL, l), _lane_view(U, l), _lane_view(DS, l))
    _limit_lanes(U, lo, hi, kr, nl)
    if field_too:
        for l in range(nl):
            st = field(TS[l], _lane_view(X, l), _lane_view(U, l), _lane_view(PPL, l), _lane_view(DS, l))
            if st != 0:
                ST[l] |= st


@jit(error_model="numpy", inline="always")
def _eval_lanes_given(field, law, row, nl, TS, X, PPL, CPL, U, DS, ST, lo, hi, kr, field_too, SN, CS):
    """`_eval_lanes` for a field and a law that take the sine and cosine of the state's
    X[row] as two more arguments (e.g. pvtol.model.dynamics.field_given and
    pvtol.controllers.paper.paper_law_given): computed once per lane, in a lane loop of their
    own, into SN and CS, where the law and the field would each compute them (the same function
    of the same value: the same bits). The sine and cosine are a large part of the paper's law's
    and field's flops (`python benchmarks/limits.py` counts them)."""
    for l in range(nl):
        sn, cs = trig.sincos(X[row, l])
        SN[l] = sn
        CS[l] = cs
    for l in range(nl):
        ST[l] = law(TS[l], _lane_view(X, l), _lane_view(CPL, l), _lane_view(U, l), _lane_view(DS, l), SN[l], CS[l])
    _limit_lanes(U, lo, hi, kr, nl)
    if field_too:
        for l in range(nl):
            st = field(TS[l], _lane_view(X, l), _lane_view(U, l), _lane_view(PPL, l), _lane_view(DS, l), SN[l], CS[l])
            if st != 0:
                ST[l] |= st


@jit(error_model="numpy", inline="always")
def _sum_rows(coef, i, Kf, ACC):
    """ACC[q] = Σ_{j<i} coef[j]·Kf[j, q], zero coefficients skipped, in the order j = 0, 1, … (as
    the scalar kernel sums each component): unit-stride loops over q, each adding up to four
    coefficients' terms in that order (ACC[q] + a·K[j, q] + a'·K[j', q] + …, one addition at a
    time: the same roundings as one term per loop, with a quarter of the loads and stores of ACC).

    The first loop starts from the literal 0.0 where the others start from ACC[q] (0.0 + x, not
    x: the same bits as a zeroed ACC, -0.0 included), so that ACC is not zeroed first (a call to
    memset per sum)."""
    m = ACC.size
    cnt = 0
    j0 = j1 = j2 = 0
    a0 = a1 = a2 = 0.0
    more = False  # whether ACC holds terms already
    for j in range(i):
        a = coef[j]
        if a == 0.0:
            continue
        if cnt == 0:
            j0, a0, cnt = j, a, 1
        elif cnt == 1:
            j1, a1, cnt = j, a, 2
        elif cnt == 2:
            j2, a2, cnt = j, a, 3
        else:
            for q in range(m):
                ACC[q] = (((ACC[q] if more else 0.0) + a0 * Kf[j0, q]) + a1 * Kf[j1, q]) + a2 * Kf[j2, q] + a * Kf[j, q]
            cnt = 0
            more = True
    if cnt == 0 and not more:
        for q in range(m):
            ACC[q] = 0.0
    elif cnt == 1:
        for q in range(m):
            ACC[q] = (ACC[q] if more else 0.0) + a0 * Kf[j0, q]
    elif cnt == 2:
        for q in range(m):
            ACC[q] = ((ACC[q] if more else 0.0) + a0 * Kf[j0, q]) + a1 * Kf[j1, q]
    elif cnt == 3:
        for q in range(m):
            ACC[q] = (((ACC[q] if more else 0.0) + a0 * Kf[j0, q]) + a1 * Kf[j1, q]) + a2 * Kf[j2, q]


@jit(error_model="numpy", inline="always")
def _add_terms(coef, Kf, ACC):
    """ACC[q] = Σ_j coef[j]·Kf[j, q] over every j (zero coefficients included), in the order
    j = 0, 1, …, one addition at a time, from 0 (what ACC held is ignored: the first loop starts
    from the literal 0.0, as _sum_rows's); up to four terms per unit-stride loop over q."""
    m = ACC.size
    nj = coef.size
    more = False  # whether ACC holds terms already
    if nj == 0:
        for q in range(m):
            ACC[q] = 0.0
    j = 0
    while j + 4 <= nj:
        c0, c1, c2, c3 = coef[j], coef[j + 1], coef[j + 2], coef[j + 3]
        for q in range(m):
            ACC[q] = (
                (((ACC[q] if more else 0.0) + c0 * Kf[j, q]) + c1 * Kf[j + 1, q])
                + c2 * Kf[j + 2, q]
                + c3 * Kf[j + 3, q]
            )
        j += 4
        more = True
    while j < nj:
        c0 = coef[j]
        for q in range(m):
            ACC[q] = (ACC[q] if more else 0.0) + c0 * Kf[j, q]
        j += 1
        more = True


@jit(error_model="numpy", inline="always")
def _combine(coef, i, Kf, Yf, HSX, Of, ACC):
    """OUT[k, l] = Y[k, l] + HS[l]·Σ_{j<i} coef[j]·K[j, k, l], each lane exactly as
    kernel.stage_point / kernel.step_end compute it (zero coefficients skipped, same order),
    over the flattened (states × lanes) arrays Kf (rows × states·lanes), Yf, Of.
    HSX[k·lanes + l] = HS[l]; ACC: scratch of that size."""
    _sum_rows(coef, i, Kf, ACC)
    for q in range(Yf.size):
        Of[q] = Yf[q] + HSX[q] * ACC[q]


@jit(error_model="numpy", inline="always")
def _dense_lanes(W, n_dense, fl, K, Kf, Y, YN, HS, HSX, FL, FLf, ACC):
    """The continuous extension's coefficients of every lane's step, FL[r, k, l] (FLf: FL
    flattened to rows × states·lanes), each lane exactly as kernel.solve_one computes F: rows 0–2
    from the step's ends and slopes (fl: the row of K holding f(t_new, y_new)), rows 3… as
    h·Σ_j W[r, j]·K[j] (zero weights skipped, same order)."""
    n, nl = Y.shape
    for k in range(n):
        for l in range(nl):
            d0 = YN[k, l] - Y[k, l]
            FL[0, k, l] = d0
            FL[1, k, l] = HS[l] * K[0, k, l] - d0
            FL[2, k, l] = d0 - HS[l] * K[fl, k, l] - FL[1, k, l]
    for r in range(3, n_dense):
        _sum_rows(W[r], W.shape[1], Kf, ACC)
        for q in range(ACC.size):
            FLf[r, q] = HSX[q] * ACC[q]


@jit(error_model="numpy", inline="always")
def _output_pending(l, M, t_out, tiny, n_rows, LI, LF):
    """Whether lane l has an output inside the step it has just accepted that the continuous
    extension serves (its extra stages all evaluated: L_EXTRA = 1 + n_rows)."""
    if LI[L_PHASE, l] != ACCEPTED or LI[L_EXTRA, l] != 1 + n_rows:
        return False
    j = LI[L_J, l]
    return j < M and inside(t_out[j], LF[F_TNEW, l], tiny)


@jit(error_model="numpy", inline="always")
def _error_lanes(Kf, e, e3, dual, HS, Y, YN, rtol, atol, ERR, A5, A3, E5, E3, SC):
    """kernel._error_norm for every lane, into ERR (Kf: K flattened as _combine takes it; E5, E3,
    SC: scratch of states × lanes). The same operations as the scalar norm, in the same order per
    lane; each loop writes one array, so that LLVM vectorizes it (one loop writing A5 and A3 and
    reading four arrays stayed scalar: too many runtime alias checks)."""
    n, nl = Y.shape
    m = Y.size
    Yf = Y.reshape(m)
    YNf = YN.reshape(m)
    _add_terms(e, Kf, E5)
    if dual:
        _add_terms(e3, Kf, E3)
    else:
        for q in range(m):
            E3[q] = 0.0
    for q in range(m):
        SC[q] = error_scale(atol, rtol, Yf[q], YNf[q])
    for q in range(m):
        E5[q] = (E5[q] / SC[q]) ** 2
    for q in range(m):
        E3[q] = (E3[q] / SC[q]) ** 2
    for l in range(nl):
        A5[l] = 0.0
        A3[l] = 0.0
    for k in range(n):
        for l in range(nl):
            A5[l] += E5[k * nl + l]
        for l in range(nl):
            A3[l] += E3[k * nl + l]
    for l in range(nl):
        ERR[l] = error_from_sums(A5[l], A3[l], dual, HS[l], n)


@jit(error_model="numpy", inline="always")
def _lane_norm(X, l, XREF, i, n_plant, angle):
    """kernel._plant_norm of lane l of X against XREF[i] (the same arithmetic, no array view:
    X may have any number of columns)."""
    acc = 0.0
    for k in range(n_plant):
        d = X[k, l] - XREF[i, k]
        if k == angle and (d > np.pi or d < -np.pi):
            d = (d + np.pi) % (2.0 * np.pi) - np.pi
        acc += d * d
    return np.sqrt(acc)


@jit(error_model="numpy", inline="always")
def _lf_rows(LF):
    """(first row of the reference state, first row of the largest |state|) in LF."""
    n = (LF.shape[0] - N_LF) // 2
    return N_LF, N_LF + n


@jit(error_model="numpy", inline="always")
def _lane_norms(X, LF, n_plant, angle, NRM, WR, nl):
    """NRM[l] = _lane_norm of lane l of X against the lane's reference (LF's rows), for the first nl lanes,
    in lane loops (the same arithmetic, in the same order); WR[l] = 1 where the angle's difference
    lies outside [-pi, pi]: there the norm wraps it, which these loops do not (the caller
    recomputes those lanes with _lane_norm)."""
    xr0 = _lf_rows(LF)[0]
    for l in range(nl):
        NRM[l] = 0.0
    for k in range(n_plant):
        for l in range(nl):
            d = X[k, l] - LF[xr0 + k, l]
            NRM[l] += d * d
    for l in range(nl):
        NRM[l] = np.sqrt(NRM[l])
    for l in range(nl):
        WR[l] = 0
    if 0 <= angle < n_plant:
        for l in range(nl):
            d = X[angle, l] - LF[xr0 + angle, l]
            WR[l] = 1 if d > np.pi or d < -np.pi else 0


@jit(error_model="numpy")
def _start(l, i, Y0, PP, CP, XREF, fopts, Y, K, PPL, CPL, LI, LF, METRICS, nu, n_plant):
    """Load trajectory i into lane l."""
    n = Y0.shape[1]
    for k in range(n):
        Y[k, l] = Y0[i, k]
    for r in range(K.shape[0]):
        for k in range(n):
            K[r, k, l] = 0.0
    for k in range(PP.shape[1]):
        PPL[k, l] = PP[i, k]
    for k in range(CP.shape[1]):
        CPL[k, l] = CP[i, k]
    for r in range(N_LI):
        LI[r, l] = 0
    LI[L_IDX, l] = i
    LI[L_PHASE, l] = POINT
    LI[L_FIRST, l] = 1
    LF[F_T, l] = 0.0
    LF[F_H, l] = given_first_step(fopts[_k.O_FIRST_STEP])
    LF[F_EFF, l] = 0.0
    LF[F_QPREV, l] = 0.0
    LF[F_TPREV, l] = 0.0
    LF[F_TENTER, l] = np.nan
    LF[F_TX, l] = np.nan
    LF[F_HX, l] = 0.0
    LF[F_TXE, l] = np.nan
    LF[F_NORM, l] = np.inf
    xr0, mx0 = _lf_rows(LF)
    for k in range(n_plant):
        LF[xr0 + k, l] = XREF[i, k]
        LF[mx0 + k, l] = 0.0
    for ii in range(nu):
        METRICS[i, ii] = -np.inf
        METRICS[i, nu + ii] = np.inf
    for k in range(n_plant):
        METRICS[i, 2 * nu + k] = 0.0


@jit(error_model="numpy", inline="always")
def _close(l, t_enter, s, nu, n_plant, LI, LF, METRICS, COUNTS, STATUS):
    """Lane l's trajectory is done: its metrics (t_enter: the settling time, or NaN), counts and
    status (LI[L_STAT]) written; the lane is free."""
    i = LI[L_IDX, l]
    LI[L_NEVAL, l] += LI[L_SIDES, l] * (s - 1)
    mx0 = _lf_rows(LF)[1]
    for k in range(n_plant):  # the points' largest |state| (the output blocks' went to METRICS directly)
        METRICS[i, 2 * nu + k] = max(METRICS[i, 2 * nu + k], LF[mx0 + k, l])
    lay = 2 * nu + n_plant
    METRICS[i, lay] = LF[F_EFF, l]
    METRICS[i, lay + 1] = t_enter
    METRICS[i, lay + 2] = LF[F_NORM, l]
    COUNTS[i, _k.C_ACCEPTED] = LI[L_NACC, l]
    COUNTS[i, _k.C_REJECTED] = LI[L_NREJ, l]
    COUNTS[i, _k.C_EVALS] = LI[L_NEVAL, l]
    STATUS[i] = LI[L_STAT, l]
    LI[L_PHASE, l] = IDLE


@jit(error_model="numpy", inline="always")
def _refine_next(l, LI, LF):
    """The top of kernel._crossing's iteration for lane l: True when the crossing is found
    (τ = the bracket's upper end, in LF[F_TAU]); else the next probe's τ in LF[F_TAU]."""
    lo_t = LF[F_RLO, l]
    hi_t = LF[F_RHI, l]
    if crossing_found(lo_t, hi_t, LF[F_T, l], LI[L_RIT, l]):
        LF[F_TAU, l] = hi_t
        return True
    LI[L_RIT, l] += 1
    LI[L_SIDES, l] += 1
    LF[F_TAU, l] = crossing_tau(lo_t, hi_t, LF[F_FLO, l], LF[F_FHI, l])
    return False


@jit(error_model="numpy")
def _finish(l, status, s, nu, n_plant, settle_tol, angle, XREF, Y, K, LI, LF, YX, K0X, METRICS, COUNTS, STATUS, T_END):
    """Trajectory of lane l ends with status: its end time written; then either its metrics
    (_close; True: the lane is free) or, if its settling crossing lies inside a step, the lane
    set to REFINE on that step (False): kernel._crossing's regula falsi, each probe an attempt
    of the lanes (_refine_probe), the same arithmetic as solve_one's side steps."""
    i = LI[L_IDX, l]
    T_END[i] = LF[F_T, l]
    LI[L_STAT, l] = status
    is_settled = settled(LI[L_BELOW, l] != 0, status)
    if not refine_crossing(is_settled, LF[F_TXE, l], LF[F_TENTER, l]):
        _close(l, settling_time(is_settled, LF[F_TENTER, l]), s, nu, n_plant, LI, LF, METRICS, COUNTS, STATUS)
        return True
    n = Y.shape[0]
    for k in range(n):
        Y[k, l] = YX[l, k]
        K[0, k, l] = K0X[l, k]
    LF[F_T, l] = LF[F_TX, l]
    LF[F_RLO, l] = 0.0
    LF[F_RHI, l] = LF[F_HX, l]
    LF[F_FLO, l] = _lane_norm(Y, l, XREF, i, n_plant, angle) - settle_tol
    LF[F_FHI, l] = LF[F_FX, l]
    LI[L_SIDE, l] = 0
    LI[L_RIT, l] = 0
    LI[L_PHASE, l] = REFINE
    if _refine_next(l, LI, LF):
        _close(l, LF[F_TX, l] + LF[F_TAU, l], s, nu, n_plant, LI, LF, METRICS, COUNTS, STATUS)
        return True
    return False


@jit(error_model="numpy")
def _refine_probe(l, failed, s, nu, n_plant, settle_tol, angle, XREF, YN, LI, LF, METRICS, COUNTS, STATUS):
    """Lane l (REFINE) has taken the probe step of length LF[F_TAU] to YN (failed: a stage left
    the law's domain): the rest of kernel._crossing's iteration. True when the crossing is found
    and the trajectory closed (the lane is free)."""
    tau = LF[F_TAU, l]
    done = failed
    t_cross = LF[F_RHI, l]
    if not failed:
        f = _lane_norm(YN, l, XREF, LI[L_IDX, l], n_plant, angle) - settle_tol
        if crossing_hit(f, settle_tol):
            done = True
            t_cross = tau
        else:
            lo_t, hi_t, f_lo, f_hi, side = crossing_bracket(
                tau, f, LF[F_RLO, l], LF[F_RHI, l], LF[F_FLO, l], LF[F_FHI, l], LI[L_SIDE, l]
            )
            LF[F_RLO, l] = lo_t
            LF[F_RHI, l] = hi_t
            LF[F_FLO, l] = f_lo
            LF[F_FHI, l] = f_hi
            LI[L_SIDE, l] = side
            done = _refine_next(l, LI, LF)
            t_cross = LF[F_TAU, l]
    if done:
        _close(l, LF[F_TX, l] + t_cross, s, nu, n_plant, LI, LF, METRICS, COUNTS, STATUS)
    return done


def lane_workspace(n: int, n_rows: int, nu: int, n_pp: int, n_cp: int, n_dense: int, s: int) -> int:
    """Length of the float64 scratch that solve_lanes carves for LANES lanes (see _carve_lanes):
    n states, n_rows rows of stages, nu inputs, n_pp and n_cp plant and law parameters, n_dense
    rows of the continuous extension, s stages. Its last LANES·(6 + N_LI) entries hold integers."""
    per_lane = n * (n_rows + max(n_dense, 1) + 12) + 2 * nu + n_pp + 2 * n_cp + 8 + N_LF + 6 + N_LI
    return LANES * per_lane + n * (s + 1 + 6) + 2 * nu + n_cp


@jit(error_model="numpy", inline="always")
def _carve_lanes(WF, n, n_rows, nu, n_pp, n_cp, n_dense, s):
    """The lane kernel's scratch arrays, as views of WF, zeroed (its tail seen as int64 for the
    integer arrays), each with LANES lanes however many are in use (see the module's Layout);
    sizes as lane_workspace counts them (the drivers allocate nothing: see the module's
    docstring)."""
    cols = LANES  # every array's lanes, in use or not
    nf = 0
    for i in range(WF.size):
        WF[i] = 0.0  # also integer 0
    K, nf = _view(WF, nf, n_rows * n * cols)
    Y, nf = _view(WF, nf, n * cols)
    YT, nf = _view(WF, nf, n * cols)
    YN, nf = _view(WF, nf, n * cols)
    DS, nf = _view(WF, nf, n * cols)
    U, nf = _view(WF, nf, nu * cols)
    UC, nf = _view(WF, nf, nu * cols)  # the input at each lane's current point
    PPL, nf = _view(WF, nf, n_pp * cols)
    CPL, nf = _view(WF, nf, n_cp * cols)
    OCP, nf = _view(WF, nf, n_cp * cols)  # an output block's law parameters, per slot
    TS, nf = _view(WF, nf, cols)
    HS, nf = _view(WF, nf, cols)
    HSX, nf = _view(WF, nf, n * cols)  # HS[l] at every (state, lane)
    ACC, nf = _view(WF, nf, n * cols)
    ERR, nf = _view(WF, nf, cols)
    A5, nf = _view(WF, nf, cols)
    A3, nf = _view(WF, nf, cols)
    E5, nf = _view(WF, nf, n * cols)
    E3, nf = _view(WF, nf, n * cols)
    LF, nf = _view(WF, nf, (N_LF + 2 * n) * cols)
    NRM, nf = _view(WF, nf, cols)  # the lanes' norms (_lane_norms)
    SN, nf = _view(WF, nf, cols)  # sin and cos of each lane's angle (_eval_lanes_given)
    CS, nf = _view(WF, nf, cols)
    YX, nf = _view(WF, nf, cols * n)  # per lane: start and first stage of the step of the last downward crossing
    K0X, nf = _view(WF, nf, cols * n)
    FL, nf = _view(WF, nf, max(n_dense, 1) * n * cols)  # the continuous extension's coefficients, per lane
    # scratch of the per-lane scalar paths (contiguous, one trajectory)
    Ks, nf = _view(WF, nf, (s + 1) * n)
    y1, nf = _view(WF, nf, n)
    f1, nf = _view(WF, nf, n)
    w1, nf = _view(WF, nf, n)
    w2, nf = _view(WF, nf, n)
    w3, nf = _view(WF, nf, n)
    u1, nf = _view(WF, nf, nu)
    cp1, nf = _view(WF, nf, n_cp)
    z1, nf = _view(WF, nf, nu)  # the held input of the scalar functions: unused (no hold here)
    z2, nf = _view(WF, nf, n)  # the held law-state derivatives: unused
    WI = WF[WF.size - LANES * (6 + N_LI) :].view(np.int64)
    ni = 0
    ST, ni = _view(WI, ni, cols)
    SA, ni = _view(WI, ni, cols)  # status of the attempt (first failing evaluation)
    OI, ni = _view(WI, ni, cols)  # an output block's trajectory and output index, per slot
    OJ, ni = _view(WI, ni, cols)
    LI, ni = _view(WI, ni, N_LI * cols)
    PS, ni = _view(WI, ni, cols)  # a lane's status at its point this round (-1: none, -2: not at a point)
    WR, ni = _view(WI, ni, cols)  # _lane_norms' lanes to recompute
    return (
        K.reshape((n_rows, n, cols)),
        Y.reshape((n, cols)),
        YT.reshape((n, cols)),
        YN.reshape((n, cols)),
        DS.reshape((n, cols)),
        U.reshape((nu, cols)),
        UC.reshape((nu, cols)),
        PPL.reshape((n_pp, cols)),
        CPL.reshape((n_cp, cols)),
        OCP.reshape((n_cp, cols)),
        TS,
        HS,
        HSX,
        ACC,
        ERR,
        A5,
        A3,
        E5,
        E3,
        LF.reshape((N_LF + 2 * n, cols)),
        NRM,
        SN,
        CS,
        YX.reshape((cols, n)),
        K0X.reshape((cols, n)),
        FL.reshape((max(n_dense, 1), n, cols)),
        Ks.reshape((s + 1, n)),
        y1,
        f1,
        w1,
        w2,
        w3,
        u1,
        cp1,
        z1,
        z2,
        ST,
        SA,
        OI,
        OJ,
        LI.reshape((N_LI, cols)),
        PS,
        WR,
    )


@jit(error_model="numpy", inline="always")
def _refill(l, nxt, cend, size, NEXT, Y0, PP, CP, XREF, fopts, Y, K, PPL, CPL, LI, LF, METRICS, nu, n_plant):
    """Lane l takes trajectory nxt, the next of this thread's chunk (trajectories nxt … cend − 1),
    or, the chunk used up, the first of the next chunk of `size` not yet taken by a thread (NEXT:
    the batch's shared chunk counter), if any is left: (nxt, cend) after it."""
    N = Y0.shape[0]
    if nxt >= cend and nxt < N:
        nxt = _k._fetch_add(NEXT) * size
        cend = min(N, nxt + size)
    if nxt < cend:
        _start(l, nxt, Y0, PP, CP, XREF, fopts, Y, K, PPL, CPL, LI, LF, METRICS, nu, n_plant)
        return nxt + 1, cend
    return nxt, cend


@jit(error_model="numpy", inline="always")
def _end(
    l,
    status,
    nxt,
    cend,
    size,
    NEXT,
    s,
    nu,
    n_plant,
    settle_tol,
    angle,
    XREF,
    Y0,
    PP,
    CP,
    fopts,
    Y,
    K,
    PPL,
    CPL,
    LI,
    LF,
    YX,
    K0X,
    METRICS,
    COUNTS,
    STATUS,
    T_END,
):
    """Lane l's trajectory ends with status (_finish); if that leaves the lane free, it takes the
    thread's next trajectory (_refill): (nxt, cend) after it."""
    if _finish(
        l, status, s, nu, n_plant, settle_tol, angle, XREF, Y, K, LI, LF, YX, K0X, METRICS, COUNTS, STATUS, T_END
    ):
        return _refill(l, nxt, cend, size, NEXT, Y0, PP, CP, XREF, fopts, Y, K, PPL, CPL, LI, LF, METRICS, nu, n_plant)
    return nxt, cend


#: the plant's field and the controller's law of solve_lanes: placeholders, replaced in each
#: per-controller copy (specialized)
FIELD = LAW = None
#: TRIG_ROW >= 0: the copy evaluates FIELD_GIVEN and LAW_GIVEN instead, which take the sine and
#: cosine of state TRIG_ROW from the lane loop (_eval_lanes_given); placeholders too (-1: none)
FIELD_GIVEN = LAW_GIVEN = None
TRIG_ROW = -1


def solve_lanes(
    field_addr,
    law_addr,
    A,
    b,
    c,
    e,
    e3,
    W,
    fopts,
    iopts,
    Y0,
    t_out,
    PP,
    CP,
    lo,
    hi,
    XREF,
    UREF,
    Y_OUT,
    U_OUT,
    METRICS,
    COUNTS,
    STATUS,
    T_END,
    WF,
    size,
    NEXT,
):
    """The lane kernel (its compiled copies: `specialized`); its decisions are
    pvtol.integrators.policy's, per lane.

    Trajectories in chunks of `size`, taken in turn by LANES lanes (a lane whose trajectory ends
    takes the next one, across chunks); each thread running a batch takes the next chunk nobody
    has taken when its lanes have used up the last, so that the threads finish together however
    unequal the trajectories. The globals FIELD and LAW (compiled functions, inline copies) are
    called directly in the lane loops; the rare scalar paths call the field and the law through
    their compiled C wrappers at field_addr, law_addr (as the scalar kernel does).

    Parameters
    ----------
    field_addr, law_addr : int
        The addresses of the field's and the law's compiled C wrappers.
    A, b, c, e, e3, W, fopts, iopts : arrays
        The method and the options, as kernel.solve_one takes them; the options must not ask
        for hold, noise or delay (pvtol.simulation.core sends those to the scalar kernel).
    Y0 : array (N, n)
        The initial states.
    t_out : array (M,)
        The output times.
    PP, CP, XREF, UREF : arrays (N, ·)
        Per trajectory: the plant's and the law's parameters, the reference state and input.
    lo, hi : arrays (nu,)
        The input box.
    Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END : arrays
        Written, per trajectory, as kernel.solve_batch_* writes them.
    WF : array
        Scratch of lane_workspace's size, one per thread.
    size : int
        Trajectories per chunk.
    NEXT : array (1,) of int64
        The batch's chunk counter, shared by the threads, zero at the start.
    """
    _prefer_wide_vectors()  # 512-bit lane loops where the CPU has them
    field_f = _k._as_field(field_addr)
    law_f = _k._as_law(law_addr)
    t_final = fopts[_k.O_T_FINAL]
    rtol = fopts[_k.O_RTOL]
    atol = fopts[_k.O_ATOL]
    dt = fopts[_k.O_DT]
    conv_tol = fopts[_k.O_CONV_TOL]
    div_bound = fopts[_k.O_DIV_BOUND]
    settle_tol = fopts[_k.O_SETTLE_TOL]
    kr = fopts[_k.O_U2_PER_U1]
    err_order = iopts[_k.I_ERR_ORDER]
    adaptive = iopts[_k.I_ADAPTIVE] != 0
    fsal = iopts[_k.I_FSAL] != 0
    max_steps = iopts[_k.I_MAX_STEPS]
    n_plant = iopts[_k.I_N_PLANT]
    dual = iopts[_k.I_DUAL_ERR] != 0
    angle = iopts[_k.I_ANGLE]
    n_rows = A.shape[0]
    n_dense = W.shape[0]
    dense = iopts[_k.I_DENSE] != 0 and n_dense > 0 and adaptive
    n = Y0.shape[1]
    nu = lo.size
    s = b.size
    M = t_out.size
    tiny = time_tolerance(t_final)
    expo = error_exponent(err_order, adaptive)
    last = s - 1 if fsal else s  # the row of K holding f(t_new, y_new)

    # this thread's trajectories: chunks taken from NEXT as its lanes need them
    N = Y0.shape[0]
    nxt = cend = 0
    # lanes in use, the first nl of the arrays' LANES: a run-time count (so that LLVM vectorizes
    # the lane loops, with a scalar remainder, instead of judging a known short trip count not
    # worth it); one for one trajectory
    nl = max(1, min(LANES, N))
    (
        K,
        Y,
        YT,
        YN,
        DS,
        U,
        UC,
        PPL,
        CPL,
        OCP,
        TS,
        HS,
        HSX,
        ACC,
        ERR,
        A5,
        A3,
        E5,
        E3,
        LF,
        NRM,
        SN,
        CS,
        YX,
        K0X,
        FL,
        Ks,
        y1,
        f1,
        w1,
        w2,
        w3,
        u1,
        cp1,
        z1,
        z2,
        ST,
        SA,
        OI,
        OJ,
        LI,
        PS,
        WR,
    ) = _carve_lanes(WF, n, n_rows, nu, PP.shape[1], CP.shape[1], n_dense, s)
    mx0 = _lf_rows(LF)[1]
    # the same memory flattened (states × LANES), as _combine and _error_lanes take it (their
    # loops run over every lane, in use or not: zeros where not)
    Kf = K.reshape((n_rows, n * LANES))
    Yf = Y.reshape(n * LANES)
    YTf = YT.reshape(n * LANES)
    YNf = YN.reshape(n * LANES)
    FLf = FL.reshape((FL.shape[0], n * LANES))
    lay_sabs = 2 * nu

    for l in range(nl):
        nxt, cend = _refill(
            l, nxt, cend, size, NEXT, Y0, PP, CP, XREF, fopts, Y, K, PPL, CPL, LI, LF, METRICS, nu, n_plant
        )

    while True:
        # One round. Row 0: f(t, y) at the points of the lanes that need it (a trajectory just
        # started, or rk4's every point), then every lane at a point processed (outputs, metrics,
        # termination, the step to come). Rows 1…: one attempt of every lane in ATTEMPT or
        # REFINE, then, when a lane needs them, the continuous extension's extra stages. Rows
        # n_rows…: output blocks, each up to one output per lane's slot, taken in turn from
        # the accepted lanes' outputs inside their steps that the continuous extension serves
        # (the state from the extension, the input from the law alone, evaluated for the whole
        # block at once), until none is left. Last, the accepted steps finished. Every
        # evaluation goes through the one _eval_lanes call below: each call site is a copy of
        # the inlined law and field, compiled anew (each site lengthens the driver's first
        # compile). A lane started while the points
        # are processed waits for the next round.
        need_k0 = False
        for l in range(nl):
            if LI[L_PHASE, l] == POINT and LI[L_K1V, l] == 0:
                need_k0 = True
        any_busy = False
        any_extra = False
        oc = 0  # the lane whose outputs fill the next output block
        nslot = 0  # the outputs in it
        for r in range(n_rows + M + 1):  # at most M output blocks, and the one that finds none
            if r > s and not any_extra:
                break
            evaluate = True
            CPX = CPL
            if r >= n_rows:  # an output block
                if r == n_rows:  # the continuous extension's coefficients, every lane at once
                    _dense_lanes(W, n_dense, s - 1 if fsal else s, K, Kf, Y, YN, HS, HSX, FL, FLf, ACC)
                nslot = 0
                while oc < nl and nslot < nl:
                    if not _output_pending(oc, M, t_out, tiny, n_rows, LI, LF):
                        oc += 1
                        continue
                    j = LI[L_J, oc]
                    TS[nslot] = t_out[j]
                    # the output's state into slot nslot of YT, from lane oc's coefficients
                    dense_point(
                        FL[:, :, oc],
                        n_dense,
                        (t_out[j] - LF[F_T, oc]) / HS[oc],
                        _lane_view(Y, oc),
                        _lane_view(YT, nslot),
                    )
                    for k in range(CPL.shape[0]):
                        OCP[k, nslot] = CPL[k, oc]
                    OI[nslot] = LI[L_IDX, oc]
                    OJ[nslot] = j
                    LI[L_J, oc] = j + 1
                    nslot += 1
                if nslot == 0:
                    break
                X = YT
                D = DS
                CPX = OCP
            elif r == 0:
                evaluate = need_k0
                for l in range(nl):
                    TS[l] = LF[F_T, l]
                X = Y
                D = DS
            elif r == s:
                _combine(b, s, Kf, Yf, HSX, YNf, ACC)
                evaluate = adaptive and not fsal  # f(t_new, y_new), the next step's first stage
                for l in range(nl):
                    TS[l] = LF[F_TNEW, l]
                X = YN
                D = K[s]
            else:
                _combine(A[r], r, Kf, Yf, HSX, YTf, ACC)
                cr = c[r]
                for l in range(nl):
                    TS[l] = LF[F_T, l] + cr * HS[l]
                X = YT
                D = K[r]
            if evaluate:
                if TRIG_ROW >= 0:  # a constant of each compiled copy: numba compiles one of the two calls
                    _eval_lanes_given(
                        FIELD_GIVEN, LAW_GIVEN, TRIG_ROW, nl, TS, X, PPL, CPX, U, D, ST, lo, hi, kr, r < n_rows, SN, CS
                    )
                else:
                    _eval_lanes(FIELD, LAW, nl, TS, X, PPL, CPX, U, D, ST, lo, hi, kr, r < n_rows)
            if r >= n_rows:
                # ---------------- the block's outputs: state, input (where the law holds), metrics
                for q in range(nslot):
                    i = OI[q]
                    j = OJ[q]
                    for k in range(n):
                        Y_OUT[i, j, k] = YT[k, q]
                    state_metrics(_lane_view(YT, q), METRICS[i], lay_sabs, n_plant)
                    if ST[q] == 0:
                        for ii in range(nu):
                            U_OUT[i, j, ii] = U[ii, q]
                        input_bounds(_lane_view(U, q), METRICS[i], nu)
            elif r == 0:
                # ---------------- points: every lane that has arrived at a point (accepted a step, or
                # started). First the first stage of the lanes that started (PS: each lane's status)
                for l in range(nl):
                    PS[l] = -2
                    if LI[L_PHASE, l] != POINT:
                        continue
                    PS[l] = -1
                    if LI[L_K1V, l] == 0:
                        for k in range(n):
                            K[0, k, l] = DS[k, l]
                        LI[L_NEVAL, l] += 1
                        if ST[l] != 0:
                            PS[l] = LEFT_DOMAIN
                        else:
                            for ii in range(nu):
                                UC[ii, l] = U[ii, l]
                # the norms and the largest |state| of the lanes at a point, in lane loops
                _lane_norms(Y, LF, n_plant, angle, NRM, WR, nl)
                for l in range(nl):
                    if WR[l] != 0 and PS[l] == -1:
                        NRM[l] = _lane_norm(Y, l, XREF, LI[L_IDX, l], n_plant, angle)
                for k in range(n_plant):
                    for l in range(nl):
                        m = LF[mx0 + k, l]
                        LF[mx0 + k, l] = max(m, abs(Y[k, l])) if PS[l] == -1 else m
                # then the rest, lane by lane
                for l in range(nl):
                    status = PS[l]
                    if status == -2:
                        continue
                    i = LI[L_IDX, l]
                    t = LF[F_T, l]
                    if status < 0:
                        # outputs at exactly this time
                        j = LI[L_J, l]
                        while j < M and due(t_out[j], t, tiny):
                            for k in range(n):
                                Y_OUT[i, j, k] = Y[k, l]
                            for ii in range(nu):
                                U_OUT[i, j, ii] = UC[ii, l]
                            j += 1
                        LI[L_J, l] = j
                        # metrics at this accepted point
                        norm = NRM[l]
                        LF[F_NORM, l] = norm
                        q = input_metrics(_lane_view(UC, l), UREF[i], METRICS[i], nu)
                        LF[F_EFF, l] = add_effort(LF[F_EFF, l], LF[F_QPREV, l], q, LF[F_TPREV, l], t, False)
                        below, t_enter = settle_update(norm, settle_tol, LI[L_BELOW, l] != 0, LF[F_TENTER, l], t)
                        LI[L_BELOW, l] = 1 if below else 0
                        LF[F_TENTER, l] = t_enter
                        LF[F_QPREV, l] = q
                        LF[F_TPREV, l] = t
                        # termination (RUNNING: none)
                        status = termination(
                            norm, t, LI[L_NACC, l] + LI[L_NREJ, l], conv_tol, div_bound, t_final, tiny, max_steps
                        )
                    if status >= 0:
                        nxt, cend = _end(
                            l,
                            status,
                            nxt,
                            cend,
                            size,
                            NEXT,
                            s,
                            nu,
                            n_plant,
                            settle_tol,
                            angle,
                            XREF,
                            Y0,
                            PP,
                            CP,
                            fopts,
                            Y,
                            K,
                            PPL,
                            CPL,
                            LI,
                            LF,
                            YX,
                            K0X,
                            METRICS,
                            COUNTS,
                            STATUS,
                            T_END,
                        )
                        continue
                    # the step to come
                    if adaptive:
                        if LI[L_FIRST, l] != 0:
                            if LF[F_H, l] <= 0.0:
                                for k in range(n):
                                    y1[k] = Y[k, l]
                                    f1[k] = K[0, k, l]
                                LF[F_H, l] = _initial_step(
                                    field_f,
                                    law_f,
                                    t,
                                    y1,
                                    f1,
                                    PP[i],
                                    CP[i],
                                    u1,
                                    w1,
                                    False,
                                    z1,
                                    z2,
                                    lo,
                                    hi,
                                    kr,
                                    n_plant,
                                    err_order,
                                    rtol,
                                    atol,
                                    t_final - t,
                                    w2,
                                    w3,
                                )
                                LI[L_NEVAL, l] += 1
                            LI[L_FIRST, l] = 0
                    else:
                        LF[F_H, l] = dt
                    LI[L_REJ, l] = 0
                    LI[L_PHASE, l] = ATTEMPT

                for l in range(nl):
                    if LI[L_PHASE, l] == ATTEMPT or LI[L_PHASE, l] == REFINE:
                        any_busy = True
                if not any_busy:
                    break
                # ---------------- one attempt for every lane (idle lanes recompute their last step:
                # unused; a REFINE lane takes its probe step)
                for l in range(nl):
                    t = LF[F_T, l]
                    SA[l] = 0
                    if LI[L_PHASE, l] == REFINE:
                        HS[l] = LF[F_TAU, l]
                        LF[F_TNEW, l] = t + HS[l]
                        continue
                    # no hold or delay here: a step stops only at t_final (solve_one's t_stop)
                    hstep, t_new = clip_step(t, LF[F_H, l], t_final)
                    LF[F_TNEW, l] = t_new
                    HS[l] = hstep
                for k in range(n):
                    for l in range(nl):
                        HSX[k * LANES + l] = HS[l]
            elif r < s:
                for l in range(nl):
                    if SA[l] == 0:
                        SA[l] = ST[l]
            elif r == s:
                if evaluate:  # not part of a REFINE lane's probe
                    for l in range(nl):
                        if SA[l] == 0 and LI[L_PHASE, l] == ATTEMPT:
                            LI[L_NEVAL, l] += 1
                            SA[l] = ST[l]
                if adaptive:
                    _error_lanes(Kf, e, e3, dual, HS, Y, YN, rtol, atol, ERR, A5, A3, E5, E3, ACC)
                # ---------------- accept or reject, per lane; a REFINE lane's probe
                for l in range(nl):
                    if LI[L_PHASE, l] == REFINE:
                        if _refine_probe(
                            l, SA[l] != 0, s, nu, n_plant, settle_tol, angle, XREF, YN, LI, LF, METRICS, COUNTS, STATUS
                        ):
                            nxt, cend = _refill(
                                l,
                                nxt,
                                cend,
                                size,
                                NEXT,
                                Y0,
                                PP,
                                CP,
                                XREF,
                                fopts,
                                Y,
                                K,
                                PPL,
                                CPL,
                                LI,
                                LF,
                                METRICS,
                                nu,
                                n_plant,
                            )
                        continue
                    if LI[L_PHASE, l] != ATTEMPT:
                        continue
                    LI[L_EXTRA, l] = 0
                    LI[L_NEVAL, l] += s - 1
                    t = LF[F_T, l]
                    hstep = HS[l]
                    status = -1
                    taken = True
                    if not adaptive:
                        if SA[l] != 0:
                            status = LEFT_DOMAIN
                            taken = False
                    else:
                        err = attempt_error(SA[l] != 0, ERR[l])
                        h = next_step(hstep, err, expo, LI[L_REJ, l] != 0, SA[l] != 0)
                        LF[F_H, l] = h
                        if not accepted(err):
                            taken = False
                            LI[L_NREJ, l] += 1
                            LI[L_REJ, l] = 1
                            if gives_up(h, t, LI[L_NACC, l] + LI[L_NREJ, l], max_steps):
                                status = STEP_LIMIT
                                if step_underflow(h, t):
                                    i = LI[L_IDX, l]
                                    for k in range(n):
                                        y1[k] = Y[k, l]
                                        f1[k] = K[0, k, l]
                                    if _boundary_within_reach(law_f, t, y1, f1, CP[i], u1, w1, w2):
                                        status = LEFT_DOMAIN
                    if status >= 0:
                        nxt, cend = _end(
                            l,
                            status,
                            nxt,
                            cend,
                            size,
                            NEXT,
                            s,
                            nu,
                            n_plant,
                            settle_tol,
                            angle,
                            XREF,
                            Y0,
                            PP,
                            CP,
                            fopts,
                            Y,
                            K,
                            PPL,
                            CPL,
                            LI,
                            LF,
                            YX,
                            K0X,
                            METRICS,
                            COUNTS,
                            STATUS,
                            T_END,
                        )
                        continue
                    if not taken:
                        continue  # another attempt, with the new step size
                    if adaptive:
                        for ii in range(nu):
                            UC[ii, l] = U[ii, l]
                    j = LI[L_J, l]
                    if dense and j < M and inside(t_out[j], LF[F_TNEW, l], tiny):
                        LI[L_EXTRA, l] = 1
                        any_extra = True
                    LI[L_PHASE, l] = ACCEPTED  # finished below, after the extra stages

                if any_extra:
                    for l in range(nl):
                        SA[l] = 0
                        LI[L_EXTRA, l] *= 1 + n_rows  # 1 + n_rows: no failure; else 1 + the failing row
            else:  # the continuous extension's extra stages (r < n_rows)
                for l in range(nl):
                    if SA[l] == 0 and ST[l] != 0:
                        SA[l] = ST[l]
                        if LI[L_EXTRA, l] != 0:
                            LI[L_EXTRA, l] = 1 + r
        if not any_busy:
            waiting = False  # lanes started in this round's points, not yet evaluated
            for l in range(nl):
                if LI[L_PHASE, l] == POINT:
                    waiting = True
            if not waiting:
                break
            continue

        # ---------------- accepted lanes: outputs inside the step by exact side steps (where the
        # extension could not serve them: the output blocks above served the others), the
        # crossing record, the new point
        _lane_norms(YN, LF, n_plant, angle, NRM, WR, nl)
        for l in range(nl):
            if LI[L_PHASE, l] != ACCEPTED:
                continue
            LI[L_PHASE, l] = POINT
            i = LI[L_IDX, l]
            t = LF[F_T, l]
            hstep = HS[l]
            t_new = LF[F_TNEW, l]
            j = LI[L_J, l]
            extra = LI[L_EXTRA, l]
            if extra != 0:
                first_bad = extra - 1  # n_rows: none
                LI[L_NEVAL, l] += min(first_bad + 1, n_rows) - (s + 1)
            if j < M and inside(t_out[j], t_new, tiny):
                for k in range(n):
                    y1[k] = Y[k, l]
                    Ks[0, k] = K[0, k, l]
                for k in range(cp1.size):  # the law's parameters, contiguous (no view of CP per output)
                    cp1[k] = CP[i, k]
                while j < M and inside(t_out[j], t_new, tiny):
                    for k in range(n):
                        Ks[0, k] = K[0, k, l]
                    LI[L_NEVAL, l] += s - 1
                    if (
                        _stages(
                            field_f,
                            law_f,
                            A,
                            b,
                            c,
                            t,
                            y1,
                            t_out[j] - t,
                            Ks,
                            w1,
                            w2,
                            w3,
                            PP[i],
                            cp1,
                            u1,
                            False,
                            z1,
                            z2,
                            lo,
                            hi,
                            kr,
                            n_plant,
                        )
                        == 0
                    ):
                        for k in range(n):
                            Y_OUT[i, j, k] = w3[k]
                        state_metrics(w3, METRICS[i], lay_sabs, n_plant)
                        if law_f(t_out[j], w3, cp1, u1, w2) == 0:
                            _limit(u1, lo, hi, kr)
                            for ii in range(nu):
                                U_OUT[i, j, ii] = u1[ii]
                            input_bounds(u1, METRICS[i], nu)
                    j += 1
                LI[L_J, l] = j
            # remember the step if ‖state − ref‖ falls below settle_tol inside it
            if LF[F_NORM, l] >= settle_tol:
                norm_new = NRM[l] if WR[l] == 0 else _lane_norm(YN, l, XREF, i, n_plant, angle)
                if settles_in_step(LF[F_NORM, l], norm_new, settle_tol):
                    LF[F_FX, l] = norm_new - settle_tol
                    LF[F_TX, l] = t
                    LF[F_HX, l] = hstep
                    LF[F_TXE, l] = t_new
                    for k in range(n):
                        YX[l, k] = Y[k, l]
                        K0X[l, k] = K[0, k, l]
            for k in range(n):
                Y[k, l] = YN[k, l]
            LF[F_T, l] = t_new
            LI[L_NACC, l] += 1
            if adaptive:
                for k in range(n):
                    K[0, k, l] = K[last, k, l]
                LI[L_K1V, l] = 1
            else:
                LI[L_K1V, l] = 0


_f2 = types.float64[:, ::1]
_f3 = types.float64[:, :, ::1]
_v = types.float64[::1]
#: the signature of every per-controller driver (pvtol.simulation.lanes)
LANES_SIG = types.void(
    types.uintp,
    types.uintp,
    _f2,
    _v,
    _v,
    _v,
    _v,
    _f2,
    _v,
    types.int64[::1],
    _f2,
    _v,
    _f2,
    _f2,
    _v,
    _v,
    _f2,
    _f2,
    _f3,
    _f3,
    _f2,
    types.int64[:, ::1],
    types.int64[::1],
    _v,
    _v,
    types.int64,
    types.int64[::1],
)


def specialized(field, law, name: str, given=None):
    """The lane kernel for one plant field and law: a copy of `solve_lanes` whose globals FIELD
    and LAW are them, compiled with LANES_SIG on first use and cached under `name` (each copy its
    own cache entry).

    A copy rather than a generic function inlined into one driver per law: numba deep-copies an
    inlined function's IR once per block with its whole scope, which adds a large part of the
    driver's first compile.

    Parameters
    ----------
    field, law : compiled functions
        The plant's field and the law, as numba inlines them (pvtol.simulation.lanes.inlined).
    name : str
        The copy's name, unique per field and law.
    given : tuple or None
        (field_given, law_given, row): the same field and law taking the sine and cosine of
        state `row` as two more arguments (inlined compiled functions), which the copy then
        evaluates in their place (`_eval_lanes_given`); field and law still serve the scalar
        paths. None: no such variants.

    Returns
    -------
    numba dispatcher
        The copy, not compiled yet.
    """
    f = solve_lanes
    glob = dict(f.__globals__)  # a copy: this module's own FIELD and LAW stay placeholders
    glob["FIELD"] = field
    glob["LAW"] = law
    if given is not None:
        glob["FIELD_GIVEN"], glob["LAW_GIVEN"], glob["TRIG_ROW"] = given
    copy = pytypes.FunctionType(f.__code__, glob, name, f.__defaults__, f.__closure__)
    copy.__qualname__, copy.__module__, copy.__doc__ = name, f.__module__, f.__doc__
    return jit(LANES_SIG, error_model="numpy", nogil=True, _nrt=False)(copy)


def packed_instructions(dispatcher, signature=None) -> dict[str, int]:
    """Counts of packed double-precision arithmetic in a compiled function's assembly (for
    ``signature``: numba argument types, or a signature; default: the one it was given):
    {"vmulpd", "vaddpd", "vdivpd", "vfmadd", "ymm", "zmm"} (packed multiplies, adds, divides, fused
    multiply-adds; lines naming a 256- or 512-bit register)."""
    sig = signature if signature is not None else dispatcher.pvtol_signature
    args = tuple(getattr(sig, "args", sig))
    lines = dispatcher.inspect_asm(args).splitlines()
    return {
        "vmulpd": sum("vmulpd" in x for x in lines),
        "vaddpd": sum("vaddpd" in x for x in lines),
        "vdivpd": sum("vdivpd" in x for x in lines),
        "vfmadd": sum("vfmadd" in x and "pd" in x for x in lines),
        "ymm": sum("ymm" in x for x in lines),
        "zmm": sum("zmm" in x for x in lines),
    }

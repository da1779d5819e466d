"""The closed loop's per-tick glue, compiled: used by ``cpsim.sim.loop.Simulation``.

The per-tick glue of the loop (log rows, divergence check, policy step, reference acceleration,
damping, clipping, actuator weakness, the actuator map) runs in two compiled calls per tick
(three on a tick with Python hooks) instead of some thirty numpy calls. They do the same
floating-point operations in the same order as the runner's reference path
(``Simulation.use_kernels = False``), so both give bit-identical logs (tests/test_bench_loop.py).
Only one kernel holds the policy step (tick_sense_plan, with or without its sensing part, or its
sensing alone), compiled for the policy's kind and coupling alone, and it calls the step's
compiled stepper and outputs at their addresses rather than compiling them in again.
No ``nogil``: releasing and taking back the GIL costs more than these calls do.

All per-tick values go into one flat log buffer ``L`` made of one C-ordered (n_ticks, width)
block per log key, so that every log array is a contiguous view and nothing is copied at the
end; entry (k, i) of a block at offset o and width w is L[o + k w + i]. ``idx`` holds the block
offsets (I_Q ... I_END), the position in idx of the actuated joint indices (I_ACT), then the
driven joint indices, then the actuated joint indices.
"""

from __future__ import annotations

import sys
from typing import Any

from numba import njit

from cpsim import controller as _ctl
from cpsim.policy import kernels as _pk

I_Q, I_QD, I_Y, I_YD, I_YDD, I_R, I_S, I_FED, I_GOAL, I_TAU, I_SAT, I_CON, I_MOC, I_END, \
    I_ACT = range(15)
N_I = 15
_INF = float("inf")
#: Rows of the runner's work buffer ``RW`` (n_joints wide): actuator strength, goal, gear.
RW_STRENGTH, RW_GOAL, RW_GEAR = range(3)
#: Return codes of the tick kernels: why a tick ended the run (see ``cpsim.sim.loop.CAUSES``).
OK, BAD_STATE, BAD_FED, BAD_PLAN, BAD_TORQUE, MJ_WARNING = range(6)
#: ``sense`` of :func:`tick_sense_plan_kernel`'s kernels: sense only, no policy step.
SENSE_ONLY = 2


@njit(cache=True, inline="always")
def _sense(L, k, qpos, qvel, idx, nd, limit, warnings):
    """Log q, q_dot and fed = q[driven] at row k. MJ_WARNING when a MuJoCo warning counter
    rose during the last physics step, BAD_STATE when q or q_dot is not finite or too large."""
    for i in range(warnings.shape[0]):
        if warnings[i] != 0:
            return MJ_WARNING
    nj = qpos.shape[0]
    oq, oqd, of = idx[I_Q] + k * nj, idx[I_QD] + k * nj, idx[I_FED] + k * nd
    bad = 0
    for i in range(nj):
        x = qpos[i]
        L[oq + i] = x
        v = qvel[i]
        L[oqd + i] = v
        if not (abs(v) < limit and abs(x) < limit):  # NaN fails too
            bad = 1
    if bad:
        return BAD_STATE
    for j in range(nd):
        L[of + j] = qpos[idx[N_I + j]]
    return 0


def _make_tick_sense_plan(kind: int, coupled: int):
    def tick_sense_plan(S, W, CH, Q, P, fs, fo, dt, method, L, k, idx, nd, CB, RW, qpos, qvel,
                        limit, warnings, sense):
        # Sensing (if sense; nothing more if sense is SENSE_ONLY). Then step the policy from
        # the fed row of L (k > 0), log plan, phase and goal, and write the controller's desired
        # vectors and reference acceleration into CB. BAD_FED when fed is not finite, BAD_PLAN
        # when the plan is not finite or its angle beyond ``limit``. (One body, not inlined
        # helpers: numba's inlining copies the callee's IR, and this one holds the step's.)
        if sense:
            r = _sense(L, k, qpos, qvel, idx, nd, limit, warnings)
            if r or sense == SENSE_ONLY:
                return r
        kd = k * nd
        of = idx[I_FED] + kd
        if k > 0:
            if _pk._step_body(kind, S, W, CH, Q, P, dt, L[of:of + nd], coupled, method, 1, fs,
                              fo):
                return BAD_FED
        oy, oyd, oydd = idx[I_Y] + kd, idx[I_YD] + kd, idx[I_YDD] + kd
        o_r, o_s, og = idx[I_R] + kd, idx[I_S] + kd, idx[I_GOAL] + kd
        bad = 0
        for j in range(nd):
            y, yd, ydd = S[_pk.R_OY, j], S[_pk.R_OYD, j], S[_pk.R_OYDD, j]
            if not (abs(y) < limit and abs(yd) < _INF and abs(ydd) < _INF):
                bad = 1
            L[oy + j] = y
            L[oyd + j] = yd
            L[oydd + j] = ydd
            if kind == 0:
                L[o_r + j] = S[_pk.R_RHO, j]
                L[o_s + j] = S[_pk.R_S, j]
            else:
                x = S[_pk.R_RHO, j]
                L[o_r + j] = 1.0 - x
                L[o_s + j] = x
            L[og + j] = RW[RW_GOAL, j]
            i = idx[N_I + j]
            CB[_ctl.R_Y, i] = y
            CB[_ctl.R_YD, i] = yd
            CB[_ctl.R_YDD, i] = ydd
        if bad:  # the row is logged, so the log shows the bad plan
            return BAD_PLAN
        nj = CB.shape[1]
        oq, oqd = idx[I_Q] + k * nj, idx[I_QD] + k * nj
        for i in range(nj):
            CB[_ctl.R_A, i] = (CB[_ctl.R_YDD, i]
                               + CB[_ctl.R_KD, i] * (CB[_ctl.R_YD, i] - L[oqd + i])
                               + CB[_ctl.R_KP, i] * (CB[_ctl.R_Y, i] - L[oq + i]))
        return OK

    # the step's error model (its divisions as numpy's), and no reference counting: the tick
    # allocates nothing, and counting would cost every view of the inlined step
    name = f"tick_sense_plan_{_pk.KIND_NAMES[kind]}_{'coupled' if coupled else 'free'}"
    return _pk._variant(tick_sense_plan, name, **_pk._NO_RC)


#: Sensing (if ``sense``), policy and reference acceleration in one call, for each (kind,
#: coupled): ``tick_sense_plan(S, W, CH, Q, P, fs, fo, dt, method, L, k, idx, nd, CB, RW, qpos,
#: qvel, limit, warnings, sense)``, a return code (OK, ...). fs, fo: the addresses of the step's
#: compiled parts (``cpsim.policy.kernels.step_addresses``), called there rather than compiled
#: into each kernel again. A tick with Python hooks between sensing
#: and the policy calls it twice: with sense = SENSE_ONLY, then with sense = 0 (the policy
#: part alone). One kernel for all three, as every kernel compiled costs a first run a
#: fraction of a second, and one that embeds the policy step seconds. One variant per kind and
#: coupling, each compiled on its first call: a run compiles the one it uses.
_TICK_SENSE_PLAN = {(k, c): _make_tick_sense_plan(k, c)
                    for k in range(len(_pk.KIND_NAMES)) for c in (0, 1)}


def tick_sense_plan_kernel(kind: int, coupled) -> Any:
    """The compiled sensing-and-policy tick of one policy kind and coupling (see above)."""
    return _TICK_SENSE_PLAN[int(kind), 1 if coupled else 0]


@njit(cache=True)
def tick_act(L, k, idx, CB, sat, SL, tau_raw, RW, ctrl, mocap):
    """Damping, clipping (as ``ComputedTorqueController.compute``), weakness, the log of tau,
    saturation (row k of the bool log SL: a byte a joint, not a float in L) and mocap
    positions, and ctrl = tau[act_joint] / gear. BAD_TORQUE (and nothing written to ctrl)
    when the inverse dynamics gave a torque that is not finite."""
    nj = tau_raw.shape[0]
    oqd, ot = idx[I_QD] + k * nj, idx[I_TAU] + k * nj
    for i in range(nj):
        if not abs(tau_raw[i]) < _INF:
            return BAD_TORQUE
    for i in range(nj):
        t = tau_raw[i] + CB[_ctl.R_DAMP, i] * L[oqd + i]
        tau_raw[i] = t
        lim = CB[_ctl.R_LIM, i]
        if t > lim:
            t = lim
            sat[i] = True
        elif t < -lim:
            t = -lim
            sat[i] = True
        else:
            sat[i] = False
        CB[_ctl.R_TAU, i] = t
        L[ot + i] = t * RW[RW_STRENGTH, i]
        SL[k, i] = sat[i]
    a0 = idx[I_ACT]
    for c in range(ctrl.shape[0]):
        ctrl[c] = L[ot + idx[a0 + c]] / RW[RW_GEAR, c]
    om = idx[I_MOC] + k * 3 * mocap.shape[0]
    for b in range(mocap.shape[0]):
        for x in range(3):
            L[om + 3 * b + x] = mocap[b, x]
    return OK



def _tie_cache_to_sources(dispatchers: tuple, modules: tuple) -> None:
    """Make the on-disk numba cache of ``dispatchers`` stale when any of ``modules`` changes.

    Numba keys a cached function on its own file only, but the tick kernels compile in the
    policy step (cpsim.policy.kernels) and the controller's row layout (cpsim.controller):
    without this an edit there would leave a stale compiled copy in use. The index stamp is a
    private attribute of numba's cache; if it moves, caching still works, with that caveat.
    """
    import os

    try:
        stamp = tuple((os.stat(m.__file__).st_mtime, os.stat(m.__file__).st_size)
                      for m in modules)
        for disp in dispatchers:
            disp._cache._cache_file._source_stamp = stamp
    except (AttributeError, OSError, TypeError):  # pragma: no cover - numba internals moved
        pass


_tie_cache_to_sources((tick_act, *_TICK_SENSE_PLAN.values()),
                      (sys.modules[__name__], _pk, _ctl))

"""Size limits of inputs, checked before anything is allocated (one source for every door).

Each limit follows from the scenario schema where it can, so a file cannot ask more of a
command than the longest or largest scenario could: a fit's rollout needs no more samples than
the longest run has physics steps, and a policy no more basis functions than a scenario allows.
"""

from __future__ import annotations

from cpsim.errors import InputError
from cpsim.scenario.load import PHYSICS_DT_S
from cpsim.scenario.schema import POLICY, RUN

#: Most basis functions per DOF: the scenario schema's maximum of ``policy.n_basis``.
MAX_BASIS = int(POLICY["n_basis"].max)
#: Most DOF of a policy: a run drives at most every joint of one robot (the shipped robots
#: have 29 and 30; a robot folder of a larger one would raise this).
MAX_DOF = 64
#: Longest run [s]: the scenario schema's maximum of ``run.duration_s``.
MAX_DURATION_S = float(RUN["duration_s"].max)
#: Most samples of a trajectory (a log, a fit's rollout, a demo): the longest run in physics
#: steps (600 s at 1 ms = 600 000), plus its first sample.
MAX_SAMPLES = round(MAX_DURATION_S / PHYSICS_DT_S) + 1
#: Most runs of one sweep: 10^5 runs plan in about 10 s and take about a day on 2 cores.
MAX_RUNS = 100_000


def check_count(what: str, n: float, limit: int, hint: str = "") -> None:
    """Refuse ``n`` (a count an input implies) above ``limit``, naming the limit."""
    if not n <= limit:  # also catches NaN
        n_text = f"{n:.3g}" if isinstance(n, float) else str(n)
        raise InputError(f"{what}: {n_text}; allowed: at most {limit}" + (f" ({hint})" if hint
                                                                           else ""))

"""``CABLERS_ISA`` picks the instruction set of the wide kernels (Monte Carlo, the moment
right-hand side, the steppers' stage sums); every one gives bitwise the same results, so a run
with the baseline and one with the detected set must agree to the last bit."""

from __future__ import annotations

import os
import subprocess
import sys

# In a fresh interpreter each (the instruction set is chosen once per process): the hash of
# the bytes of a deterministic solve, moment solves with both steppers (the fixed-size state of
# N = 1 and N = 2, a heap state at N = 5) and a short Monte Carlo run.
SCRIPT = """
import hashlib, numpy as np, cablers
h = hashlib.sha256()
def add(*arrays):
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
p = cablers.Params.paper()
d = cablers.solve_deterministic(p, t_eval_s=np.linspace(0.0, 80.0, 33))
add(d.t_s, d.state)
for n, method in [(1, "RK45"), (2, "DOP853"), (5, "RK45")]:
    q = cablers.Params.paper().replace(mode_count=n, duration_s=20.0)
    m = cablers.solve_moments(q, t_eval_s=np.linspace(0.0, 20.0, 11), method=method)
    add(m.t_s, m.mean, m.cov)
mc = cablers.monte_carlo(p.replace(duration_s=10.0), 64, 7, np.linspace(0.0, 10.0, 11))
add(mc.mean, mc.cov)
print(cablers.instruction_set(), h.hexdigest())
"""


def _run(isa: str | None) -> tuple[str, str]:
    env = dict(os.environ)
    env.pop("CABLERS_ISA", None)
    if isa is not None:
        env["CABLERS_ISA"] = isa
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        check=False,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    chosen, digest = proc.stdout.split()
    return chosen, digest


def test_every_instruction_set_gives_the_same_bits() -> None:
    detected, bits = _run(None)
    assert detected in {"baseline", "avx2", "avx512"}
    assert len(bits) == 64
    assert _run("baseline") == ("baseline", bits)
    # A set this machine has is taken (any case, blanks ignored), one it lacks keeps the
    # detected set (each set includes the narrower ones): the same bits in every case.
    order = ["baseline", "avx2", "avx512"]
    for name in [" AVX2 ", "avx512"]:
        wanted = name.strip().lower()
        supported = order.index(wanted) <= order.index(detected)
        assert _run(name) == (wanted if supported else detected, bits), name
    assert _run("not-an-isa") == (detected, bits)

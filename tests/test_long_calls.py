"""Long and large calls: sizes are checked before anything is allocated,
every call that can run for seconds stops on Ctrl-C with a KeyboardInterrupt, no wait for an
apex is unbounded, and a forked child can use the thread pools.

Each case runs in a child process with a timeout, so that a regression (an abort, a hang, an
allocation of gigabytes) fails the test instead of taking the test run with it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A child that gets SIGINT (Python's own handler) from a timer thread once the call has started,
# and reports how the call ended and how long after the signal.
INTERRUPT = """
import signal, threading, time, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
sent = []
def fire():
    sent.append(time.perf_counter())
    signal.raise_signal(signal.SIGINT)
threading.Timer({after}, fire).start()
try:
    {call}
    print("FINISHED")
except KeyboardInterrupt:
    print(f"INTERRUPTED {{time.perf_counter() - sent[0]:.3f}}")
except BaseException as e:
    print(f"OTHER {{type(e).__module__}}.{{type(e).__name__}}: {{str(e)[:200]}}")
"""


def run_child(code: str, timeout: float = 120.0, memory_gb: float | None = None) -> subprocess.CompletedProcess[str]:
    """Runs `code` in a fresh interpreter (hexrun importable); with `memory_gb`, its address
    space is limited to that, so a runaway allocation fails there instead of here."""

    def limit() -> None:
        if memory_gb is not None:
            import resource

            n = int(memory_gb * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (n, n))

    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    try:
        return subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=ROOT,
            preexec_fn=limit,
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the child did not finish within {timeout} s: {e.stdout!r} {e.stderr!r}")


# ---- 1. frames that do not fit -------------------------------------------------------------------


def test_frames_that_do_not_fit_are_a_memory_error_not_an_abort() -> None:
    # One step of 10 time units at 10,000 frames per unit: 100,001 frames of 4096x4096 (5 TB).
    r = run_child(
        """
        import gymnasium as gym, numpy as np, hexrun_gym
        env = gym.make("HexRun-v2", decision="fixed", control_dt=10.0, render_mode="rgb_array_list",
                       render_fps=10000, width=4096, height=4096)
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, np.float32))
        try:
            env.render()
        except MemoryError as e:
            print("MEMORY", e)
        # The env goes on: the next render holds only what came after.
        env.step(np.zeros(env.action_space.shape, np.float32))
        env.unwrapped.close()
        print("DONE")
        """,
        memory_gb=8,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "MEMORY 100001 frames of 4096x4096" in r.stdout and "DONE" in r.stdout, r.stdout


# ---- 2, 3. Ctrl-C during long calls ----------------------------------------------------------------

LONG_CALLS = {
    # 4096 orbit searches: a minute of work on two cores.
    "orbit_sweep": "from hexrun_gym import _hexrun; n = 4096; "
    "_hexrun.orbit_sweep([0.5 + 1e-4 * k for k in range(n)], [0.55] * n, [0.0] * n)",
    "study_chunk": "from hexrun_gym import _hexrun, ModelParams; "
    "_hexrun.study_chunk([ModelParams.paper().replace(frequency=0.5 + 1e-4 * k) for k in range(4096)], "
    "[{'xd': 0.5}] * 4096, max_strides=60)",
    # 200 x 200 cells x 100 strides, the call's size limit: minutes of work.
    "region_of_attraction": "from hexrun_gym import _hexrun; o = _hexrun.PaperOrbit(); "
    "o.region_of_attraction([0.2 + 0.004 * k for k in range(200)], [0.3 * k / 200 for k in range(200)], "
    "max_strides=100, tol=1e-12)",
    # 10,000 members x 10,000 RK4 steps: the batch's size limit.
    "vector_step": "import numpy as np, gymnasium as gym, hexrun_gym; "
    "v = gym.make_vec('HexRun-v2', 10000, decision='fixed', control_dt=10.0, h=0.001); v.reset(seed=0); "
    "v.step(np.zeros(v.action_space.shape, np.float32))",
}


@pytest.mark.parametrize("name", sorted(LONG_CALLS))
def test_ctrl_c_stops_long_native_calls_with_a_keyboard_interrupt(name: str) -> None:
    r = run_child(INTERRUPT.format(after=1.0, call=LONG_CALLS[name]), timeout=240)
    out = r.stdout.strip().splitlines()
    assert r.returncode == 0 and out, (r.stdout, r.stderr[-2000:])
    assert out[-1].startswith("INTERRUPTED"), (out, r.stderr[-2000:])
    # Promptly: a generous bound, far below the call's own length (a minute or more).
    assert float(out[-1].split()[1]) < 15.0, out


def test_no_apex_waits_are_bounded_at_low_frequencies() -> None:
    # A damped body at rest has no apex: at f = 1e-4 the old wait (five half strides, 25,000 time
    # units) made construction take ~30 s and the search 33-52 s; the wait is now bounded
    # (MAX_APEX_WAIT time units), so both end in well under a second. The child has minutes.
    r = run_child(
        """
        import time, gymnasium as gym, hexrun_gym
        from hexrun_gym import ModelParams, find_fixed_point
        t = time.perf_counter()
        env = gym.make("HexRun-v2", params={"frequency": 1e-4, "d_l": 2.0}, actions=["phi0"])
        env.reset(seed=0)
        try:
            find_fixed_point(ModelParams.paper().replace(frequency=1e-4, d_l=2.0))
        except ValueError as e:
            print("NO ORBIT", e)
        print(f"ELAPSED {time.perf_counter() - t:.2f}")
        """,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    # Generous: a tenth of what one unbounded call took.
    assert float(r.stdout.split("ELAPSED")[1]) < 10.0, r.stdout


# ---- 4. fork -------------------------------------------------------------------------------------

FORK = """
import multiprocessing as mp, numpy as np
import gymnasium as gym, hexrun_gym
from hexrun_gym import _hexrun

def batch():
    v = gym.make_vec("HexRun-v2", 64, decision="half_stride")
    v.reset(seed=0)
    for _ in range(3):
        out = v.step(np.zeros(v.action_space.shape, np.float32))
    return float(out[1].sum())

def sweep():
    return bool(_hexrun.orbit_sweep([0.5, 0.6], [0.55, 0.55], [0.0, 0.0])["ok"].all())

if __name__ == "__main__":
    want = (batch(), sweep())  # the pools exist in the parent now
    with mp.get_context("fork").Pool(1) as pool:
        got = (pool.apply_async(batch).get(timeout=60), pool.apply_async(sweep).get(timeout=60))
    print("SAME" if got == want else f"DIFFERENT {got} {want}")
"""


def test_a_forked_child_steps_batches_and_sweeps(tmp_path: Path) -> None:
    script = tmp_path / "fork_child.py"
    script.write_text(FORK)
    r = run_child(f"import runpy; runpy.run_path({str(script)!r}, run_name='__main__')", timeout=180)
    assert r.returncode == 0 and r.stdout.strip() == "SAME", (r.stdout, r.stderr[-2000:])


# ---- 5. CLI sizes ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--grid", "frequency=0.1:1:500000000", "--out", "{tmp}/s"],
        ["render", "--frames", "1000000", "--out", "{tmp}/x.png"],
        ["render", "--time", "1e6", "--fps", "1000", "--out", "{tmp}/x.gif"],
    ],
)
def test_cli_sizes_are_checked_before_allocating(argv: list[str], tmp_path: Path) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    r = run_child(f"from hexrun_gym.cli import main; raise SystemExit(main({argv!r}))", timeout=120, memory_gb=2)
    assert r.returncode == 2, (r.returncode, r.stdout[-1000:], r.stderr[-2000:])
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and "at most" in err, err

#!/usr/bin/env python3
"""plant-sim against JSBSim's rigid-body launcher script J2461, per step at 1 ms, side by side.

Each side flies 150 s and 10 s of its ascent; the difference over the 140,000 steps between is
the cost of a step with the set-up (reading the vehicle, building its model and tables; JSBSim's
parsing of the aircraft) cancelled. plant-sim: `plant-sim run` of Kestrel-2 with its baseline
controller, no wind, no sensor noise, as a process (what a campaign pays). JSBSim: the Python
package's FGFDMExec stepped by `run()` from Python (the package's own `jsbsim` command steps the
same way); the cost of the Python call itself is measured on an empty call and reported, so the
comparison can be read with or without it. Best of REPEATS for each figure.
Usage: compare.py PLANT_SIM VEHICLE [REPEATS]
"""
import subprocess
import sys
import time

import jsbsim

STEP_S = 0.001
LONG_S, SHORT_S = 150.0, 10.0


def jsbsim_seconds(duration_s):
    start = time.perf_counter()
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_script("scripts/J2461.xml", delta_t=STEP_S)
    fdm.run_ic()
    steps = round(duration_s / STEP_S)
    run = fdm.run
    for _ in range(steps):
        run()
    return time.perf_counter() - start


def python_call_seconds(calls):
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    f = fdm.get_sim_time
    start = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - start) / calls


def plant_sim_seconds(binary, vehicle, duration_s):
    start = time.perf_counter()
    subprocess.run(
        [binary, "run", vehicle, "--duration", str(duration_s), "--no-noise"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def main():
    binary, vehicle = sys.argv[1], sys.argv[2]
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    steps = round((LONG_S - SHORT_S) / STEP_S)
    best = lambda f, d: min(f(d) for _ in range(repeats))
    j_long, j_short = best(jsbsim_seconds, LONG_S), best(jsbsim_seconds, SHORT_S)
    p_long = best(lambda d: plant_sim_seconds(binary, vehicle, d), LONG_S)
    p_short = best(lambda d: plant_sim_seconds(binary, vehicle, d), SHORT_S)
    call = min(python_call_seconds(200_000) for _ in range(repeats))
    j_step = (j_long - j_short) / steps
    p_step = (p_long - p_short) / steps
    print(f"JSBSim {jsbsim.__version__} J2461 at 1 ms: {j_step * 1e6:.2f} us per step "
          f"({(j_step - call) * 1e6:.2f} us without the Python call of {call * 1e6:.2f} us); "
          f"set-up and 10 s {j_short:.3f} s")
    print(f"plant-sim Kestrel-2 at 1 ms (flexible, baseline controller): {p_step * 1e6:.2f} us per step; "
          f"set-up and 10 s {p_short:.3f} s")
    print(f"plant-sim is {j_step / p_step:.2f} times cheaper per step "
          f"({(j_step - call) / p_step:.2f} without JSBSim's Python call)")


if __name__ == "__main__":
    main()

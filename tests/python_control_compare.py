#!/usr/bin/env python3
"""`gen lti freqresp` against python-control's `frequency_response`, whole process, side by side.

The model is the one of `cargo bench -p gen --bench lti` (gen/benches/lti.rs): 400 states, a
rigid pair and 199 lightly damped modes mixed by a fixed similarity so that A is dense like a
linearized plant, 2 inputs, 3 outputs; 1000 log-spaced frequencies from 0.1 to 1000 rad/s. Each
side is a fresh process that reads the model from its JSON file, evaluates the response at every
frequency and writes it as JSON: `gen lti freqresp MODEL --omega 0.1:1000:1000 --json`, and
`python -c` importing numpy and control, building the `StateSpace` and calling
`frequency_response` (the time of the import alone is measured too and reported). The two
responses are compared (largest difference relative to the largest |G|). Best of REPEATS.
Usage: python_control_compare.py GEN WORKDIR [REPEATS]
"""
import json
import os
import subprocess
import sys
import time

import numpy as np

N, INPUTS, OUTPUTS = 400, 2, 3
OMEGA = np.logspace(-1, 3, 1000)


def model():
    """gen/benches/lti.rs's `flexible_model(400, 2, 3)`, term by term."""
    a = np.zeros((N, N))
    a[0, 1], a[1, 0] = 1.0, 0.8
    k, mode = 2, 0
    while k + 1 < N:
        w = 5.0 + 7.3 * mode
        a[k, k + 1] = 1.0
        a[k + 1, k] = -w * w
        a[k + 1, k + 1] = -2.0 * 0.005 * w
        k += 2
        mode += 1
    i, j = np.indices((N, N))
    t = np.where(i == j, 1.0, 0.01 * (((i * 31 + j * 17) % 13) - 6.0) / 6.0)
    t_inv = np.linalg.inv(t)
    bi, bj = np.indices((N, INPUTS))
    b = (((bi + 3 * bj) % 7) - 3.0) / 3.0
    ci, cj = np.indices((OUTPUTS, N))
    c = (((2 * ci + cj) % 5) - 2.0) / 2.0
    return t @ a @ t_inv, t @ b, c @ t_inv, np.zeros((OUTPUTS, INPUTS))


PYTHON_SIDE = """
import json, sys
import numpy as np
import control
m = json.load(open(sys.argv[1]))
sys_ = control.ss(np.array(m["A"]), np.array(m["B"]), np.array(m["C"]), np.array(m["D"]))
omega = np.logspace(-1, 3, 1000)
r = sys_.frequency_response(omega)
g = r.complex
json.dump({"re": g.real.tolist(), "im": g.imag.tolist()}, open(sys.argv[2], "w"))
"""


def seconds(args, **kw):
    start = time.perf_counter()
    subprocess.run(args, check=True, **kw)
    return time.perf_counter() - start


def main():
    gen, work = sys.argv[1], sys.argv[2]
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    os.makedirs(work, exist_ok=True)
    a, b, c, d = model()
    path = os.path.join(work, "model.json")
    names = lambda p, n: [f"{p}{k}" for k in range(n)]
    with open(path, "w") as f:
        json.dump({"A": a.tolist(), "B": b.tolist(), "C": c.tolist(), "D": d.tolist(), "dt": None,
                   "states": names("x", N), "inputs": names("u", INPUTS), "outputs": names("y", OUTPUTS)}, f)
    gen_out, py_out = os.path.join(work, "gen.json"), os.path.join(work, "python.json")
    py = sys.executable
    gen_args = [gen, "lti", "freqresp", path, "--omega", "0.1:1000:1000", "--json"]
    def gen_seconds():
        with open(gen_out, "w") as out:
            return seconds(gen_args, stdout=out)

    t_gen = min(gen_seconds() for _ in range(repeats))
    t_py = min(seconds([py, "-c", PYTHON_SIDE, path, py_out]) for _ in range(repeats))
    t_import = min(seconds([py, "-c", "import numpy, control"]) for _ in range(repeats))
    # The same response: gen's channels are (output, input) pairs, outputs outer.
    ours = json.load(open(gen_out))["response"]
    theirs = json.load(open(py_out))
    g_py = np.array(theirs["re"]) + 1j * np.array(theirs["im"])
    g_gen = np.array([np.array(ch["re"]) + 1j * np.array(ch["im"]) for ch in ours]).reshape(OUTPUTS, INPUTS, -1)
    diff = np.abs(g_gen - g_py).max() / np.abs(g_py).max()
    import control
    print(f"python-control {control.__version__}, numpy {np.__version__}; best of {repeats}")
    print(f"gen lti freqresp (whole process)      {1e3 * t_gen:8.1f} ms")
    print(f"python-control (whole process)        {1e3 * t_py:8.1f} ms (of which importing numpy and control {1e3 * t_import:.1f} ms)")
    print(f"ratio                                 {t_py / t_gen:8.2f} (without python's imports {(t_py - t_import) / t_gen:.2f})")
    print(f"largest difference / largest |G|      {diff:.2e}")
    if not diff < 1e-6:
        sys.exit("the two responses differ")


main()

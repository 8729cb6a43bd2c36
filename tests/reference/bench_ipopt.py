#!/usr/bin/env python3
"""IPOPT timing of the arm pointing DOC, for `rioc bench doc`.

Same stdin request as arm_doc_ipopt.py (``config``, ``cases``, ``repeat``, ``tol``, ``jit``);
the default ``repeat`` here is 20. Each case is solved ``repeat`` times from the spec's default
initial guess; the symbolic construction is excluded from the timing. Output on stdout::

    {"casadi_version": ..., "ipopt_options": {...}, "repeat": R,
     "cases": [{"nodes", "status", "success", "iterations", "objective",
                "solve_time_s" (median), "solve_time_min_s", "solve_time_max_s",
                "iter_time_s" (median / iterations), "build_time_s"}]}
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import arm_doc_ipopt  # noqa: E402

DEFAULT_REPEAT = 20
KEPT = ("nodes", "status", "success", "iterations", "objective", "solve_time_s", "iter_time_s",
        "build_time_s")


def run(request):
    if not isinstance(request, dict):
        raise arm_doc_ipopt.InputError("request: expected a JSON object")
    for field in ("trajectory", "multipliers"):
        if field in request:
            raise arm_doc_ipopt.InputError(f"request: field {field} is not used by bench_ipopt")
    request = dict(request)
    request.setdefault("repeat", DEFAULT_REPEAT)
    request["trajectory"] = False
    request["multipliers"] = False
    full = arm_doc_ipopt.run(request)
    cases = []
    for entry in full["cases"]:
        case = {key: entry[key] for key in KEPT}
        case["solve_time_min_s"] = min(entry["solve_times_s"])
        case["solve_time_max_s"] = max(entry["solve_times_s"])
        cases.append(case)
    return {
        "casadi_version": full["casadi_version"],
        "ipopt_options": full["ipopt_options"],
        "repeat": request["repeat"],
        "cases": cases,
    }


if __name__ == "__main__":
    sys.exit(arm_doc_ipopt.main(run_fn=run, name="bench_ipopt"))
